# AO-Planner's zero-shot R2R-CE protocol as closely as its text (and ../shared/REFERENCE.md) allows.
# Use: aonav run --config config/presets/ao-planner.yaml --episodes val_unseen.json.gz --set sim.scene=...
# Every key overrides config/default.yaml (documented there); every deviation is named in
# config/presets/README.md.
sim:
  view_size: 512             # 512 x 512 RGB-D views, HFOV 90 deg (aonav's fixed HFOV), camera at 1.25 m
  camera_height: 1.25
  allow_sliding: true        # VLN-CE: sliding along walls on
  max_steps: 500             # VLN-CE's cap on low-level actions
affordance:
  segmenter: http            # an open-set detector prompted "ground" feeding SAM: run one behind this URL
  prompt: ground             # (protocol: llm/README.md); without one: --set affordance.segmenter=geometric
markers:
  spacing_at_512: 50         # a 50 px grid on the 512 image, rows and columns 1..9
  count: 9
  max_markers: 40            # a view with more markers is skipped ("facing a wall")
proposer:
  max_waypoints: 3           # up to 3 waypoints (one path each) per view
control:
  mode: etpnav               # ETPNav's rotate-then-forward: 15 deg turns, floor(d / 0.25) forwards, no re-aiming
llm:
  protocol: ao-planner       # the PathAgent request as AO-Planner's release sends it: labelled images with
                             # "detail": "low", the last New Planning as Previous Planning, ids global per episode
  low:                       # Gemini 1.5 Pro per view: {"Waypoints": [...], "Paths": [[...], ...]} in a fenced block
    provider: gemini
    base_url: https://generativelanguage.googleapis.com/v1beta
    model: gemini-1.5-pro
    api_key_env: GEMINI_API_KEY
    temperature: 0.0
  high:                      # GPT-4o PathAgent: {"Thought", "New Planning", "Action"}
    provider: openai
    base_url: https://api.openai.com/v1
    model: gpt-4o
    api_key_env: OPENAI_API_KEY
    temperature: 0.0
  cassette:
    mode: replay_or_record   # every answer kept: a rerun of finished decisions costs nothing
safety:
  mode: "off"                # AO-Planner executes its raw paths (compare --arms sets each arm)
executive:
  max_decisions: 5           # the release run's cap on high-level decisions
  fallback_provider: none    # no offline stand-in: a failed call counts as AO-Planner's own failure rule
