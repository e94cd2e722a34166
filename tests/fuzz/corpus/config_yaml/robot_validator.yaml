robot:
  radius: 0.2
  padding: 0.05
validator:
  unknown: occupied
repair:
  time_budget: 0.1
  on_failure: reject
