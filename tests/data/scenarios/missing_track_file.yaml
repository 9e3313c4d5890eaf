name: missing_track_file
mission: autocross
track:
  file: no_such_track.yaml
