name: wrong_type_int
track: {stock: test_field}
criteria:
  max_doo: 1.5
