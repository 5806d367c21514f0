# Cliff-Walking preset, sized for time to result on 2 CPU cores; merged after
# configs/defaults.yaml. A size preset (--size) wins over the dimensions and step counts
# here. Figures: docs/performance.md, "Time to result" (bench --to-result, LVS, pixels).
env:
  name: cliff
  image_size: 32      # a 10 x 8 grid is legible at 32 x 32 (3 px per cell); 4x cheaper CNN

tabular:
  episodes: 3000      # training episodes per seed

model:
  deter: 64           # 64 wide: 0.033 CPU s per LVS update, 12x less than the small size's 0.396
  hidden: 64
  units: 64
  stoch: 8            # 8 x 8 latents; 32-wide nets with them did not solve in 10,000 steps
  classes: 8
  cnn_depth: 8        # 8-16-32 channels at 32 px
  lr: 1.0e-3          # 1e-3 solved seed 11 at 4,000 steps (3,001 updates); 6e-4: 6,000; 3e-4: 7,500

behavior:
  actor_lr: 1.0e-4    # unread by lvs (acts greedy on Q); dreamer and ta
  critic_lr: 1.0e-3   # with model.lr, the lever on updates to solve (see model.lr)

train:
  steps: 20000        # budget; LVS solved seeds 0-2 at 3,500-4,500 steps in 95-123 s
  batch: 8            # B 8 x T 16 = 128 frames per update: cheap updates, many of them
  length: 16
  train_ratio: 128    # 1 update per env step after prefill
  eval_every: 500     # 20 greedy episodes: 1.3-2.2% of the wall for LVS, 2.7-3.9% for TA

lvs:
  revisit: code        # latent revisit detector (docs/results.md, "Revisit detection on the
  threshold: 0.0      # five worlds"): precision 0.99-1.00, recall 0.69-0.83 after 8,000 steps
  starts: 32          # imagination (lvs.source=imagination) from 32 of the 128 states:
                      # 42.8 ms CPU per update against 66.6 with all 128 (35.2 from replay)
