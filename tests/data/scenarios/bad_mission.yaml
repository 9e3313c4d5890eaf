name: bad_mission
track: {stock: test_field}
mission: endurance
