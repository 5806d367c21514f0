# Gathering preset, sized for time to result on 2 CPU cores; merged after
# configs/defaults.yaml. A size preset (--size) wins over the dimensions and step counts
# here. Figures: docs/performance.md, "Time to result" (bench --to-result, LVS, pixels).
env:
  name: gathering
  image_size: 32       # a 9 x 7 grid is legible at 32 x 32

tabular:
  episodes: 10000      # training episodes per seed

model:                 # the Cliff preset's networks and rates: LVS solved 3/3 seeds in 173-462 s
                       # (median 388 s, 6,000-13,000 env steps; docs/performance.md)
  deter: 64
  hidden: 64
  units: 64
  stoch: 8
  classes: 8
  cnn_depth: 8
  lr: 1.0e-3

behavior:
  actor_lr: 1.0e-4
  critic_lr: 1.0e-3

train:
  steps: 40000         # budget (the Table IV runs' LVS budget)
  batch: 8
  length: 16
  train_ratio: 128     # 1 update per env step after prefill
  eval_every: 1000     # 20 greedy episodes with the trap analysis: 1.3-2.1% of the wall
  recent: 0.5          # half of each batch from the newest 2,000 steps (docs/results.md,
  recent_steps: 2000   # "Gathering: recency")

lvs:
  revisit: code        # precision 1.000, recall 0.965 after 4,000 steps (docs/results.md,
  threshold: 0.0      # "Revisit detection on the five worlds")
  starts: 32          # imagination (lvs.source=imagination) from 32 of the 128 states:
                      # 42.8 ms CPU per update against 66.6 with all 128 (35.2 from replay)
  tie: 0.05            # actions within 0.05 of the best Q share the greedy probability, so
                       # a flat region is random-walked, not looped; 5 seeds at 40k with the
                       # small size: 2.862 +- 0.234, CV 0.082 (2.800 +- 0.400, CV 0.143 without)
