name: two_track_sources
track:
  stock: test_field
  file: foo.yaml
