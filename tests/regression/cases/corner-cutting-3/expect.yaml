# Expectations of this case (aonav regress --update rewrites them; edit by hand to tighten).
proposals:
  - id: 1
    verdict: collision
    first_failing_segment: 0
    repair: repaired
    max_added_length: 3.06
    truly_collides: true
  - id: 2
    verdict: unknown
    first_failing_segment: 1
    repair: repaired
    max_added_length: 1.8
    truly_collides: false
