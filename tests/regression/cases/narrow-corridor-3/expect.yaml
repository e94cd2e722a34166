# Expectations of this case (aonav regress --update rewrites them; edit by hand to tighten).
proposals:
  - id: 1
    verdict: unknown
    first_failing_segment: 1
    repair: failed
    max_added_length: 0.1
    truly_collides: false
  - id: 2
    verdict: collision
    first_failing_segment: 0
    repair: failed
    max_added_length: 0.1
    truly_collides: true
