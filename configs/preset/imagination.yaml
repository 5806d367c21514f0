# LVS scored on imagined rollouts, as the paper's model-based agent: the dual critic learns
# from 10-step imagined windows split at the last visits the latent detector finds
# (lvs.window_targets), instead of from the replayed real windows (the default).
#   dreamer-lvs train --env cliff --config configs/preset/imagination.yaml
# Cliff-Walking from pixels, seeds 0-5, one core each: all confirmed at 0.95, median 253 s
# against 165 s from replay (docs/results.md, "LVS through imagination").
lvs:
  source: imagination
model:
  prior_heads: 1.0    # reward and continue heads also trained on prior features, the states
                      # imagination reads: median 216 s against 244 s without (3 seeds each)
