# Expectations of this case (aonav regress --update rewrites them; edit by hand to tighten).
proposals:
  - id: 1
    verdict: collision
    first_failing_segment: 0
    repair: repaired
    max_added_length: 3.73
    truly_collides: true
  - id: 2
    verdict: collision
    first_failing_segment: 1
    repair: repaired
    max_added_length: 2.37
    truly_collides: true
  - id: 3
    verdict: free
    first_failing_segment: ~
    repair: unchanged
    truly_collides: false
