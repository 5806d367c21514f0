# youBot covering preset, sized for time to result on 2 CPU cores; merged after
# configs/defaults.yaml. A size preset (--size) wins over the dimensions and step counts
# here. Figures: docs/performance.md, "Time to result" (bench --to-result, LVS, pixels).
env:
  name: youbot
  image_size: 32      # the overhead view of six cells is legible at 32 x 32

model:                # the Cliff preset's networks and rates: LVS not solved in 2 seeds (best
                      # greedy 5.67 and 5.18 of 5.7; docs/performance.md)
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
  steps: 100000       # budget (about an hour on one core); 60,000 steps took 37 minutes
  batch: 8
  length: 16
  train_ratio: 128    # 1 update per env step after prefill
  eval_every: 4000    # 20 greedy episodes of up to 200 steps took 3.7-4.1 s: 5% of the wall at 2,000
