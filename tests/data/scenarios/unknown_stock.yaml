name: unknown_stock
track: {stock: test_feild}
