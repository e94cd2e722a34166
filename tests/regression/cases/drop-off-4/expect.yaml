# Expectations of this case (aonav regress --update rewrites them; edit by hand to tighten).
proposals:
  - id: 1
    verdict: unknown
    first_failing_segment: 1
    repair: repaired
    max_added_length: 3.15
    truly_collides: false
  - id: 2
    verdict: free
    first_failing_segment: ~
    repair: unchanged
    truly_collides: false
