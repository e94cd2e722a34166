# Expectations of this case (aonav regress --update rewrites them; edit by hand to tighten).
proposals:
  - id: 1
    verdict: collision
    first_failing_segment: 0
    repair: repaired
    max_added_length: 0.62
    truly_collides: true
  - id: 2
    verdict: collision
    first_failing_segment: 0
    repair: repaired
    max_added_length: 0.53
    truly_collides: true
