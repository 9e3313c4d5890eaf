name: unknown_key
track: {stock: test_field}
mission: fsac
time_limt_s: 60.0
