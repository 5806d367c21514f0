# youBot covering preset, sized for time to result on 2 CPU cores; merged after
# configs/defaults.yaml. A size preset (--size) wins over the dimensions and step counts
# here. Figures: docs/performance.md, "Time to result" (bench --to-result, LVS, pixels).
env:
  name: youbot
  image_size: 32      # the overhead view of six cells is legible at 32 x 32

model:                # the Cliff preset's cheap, fast-learning model (configs/world/cliff.yaml)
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
  steps: 60000        # budget
  batch: 8
  length: 16
  train_ratio: 128    # 1 update per env step after prefill
  eval_every: 2000    # an evaluation of 20 episodes of up to 200 steps
