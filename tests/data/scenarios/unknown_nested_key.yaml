name: unknown_nested_key
track: {stock: test_field}
autonomy:
  rate_hz: 50.0
  pure_pursuit:
    lookahead_min_m: 3.0
    lookahead_gian_s: 0.3
