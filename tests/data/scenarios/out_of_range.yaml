name: out_of_range
track: {stock: test_field}
sensor:
  range_m: 20.0
  miss_probability: 1.5
