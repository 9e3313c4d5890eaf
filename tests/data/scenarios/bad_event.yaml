name: bad_event
track: {stock: test_field}
events:
  - {t_s: 8.0, kind: res_stop}
  - {t_s: 9.0, kind: explode}
