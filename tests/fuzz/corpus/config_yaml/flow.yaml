safety: {mode: check}
executive: {max_decisions: 3, guard_padding: 0.1, fallback_provider: none}
sim: {scene: "builtin:2", up: z, scale: 1.0}
