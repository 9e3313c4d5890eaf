name: wrong_type
track: {stock: test_field}
vehicle:
  mass_kg: heavy
