# Expectations of this case (aonav regress --update rewrites them; edit by hand to tighten).
proposals:
  - id: 1
    verdict: unsupported
    first_failing_segment: 0
    repair: repaired
    max_added_length: 3.67
    truly_collides: true
  - id: 2
    verdict: free
    first_failing_segment: ~
    repair: unchanged
    truly_collides: false
