# Jaco grasping preset, sized for time to result on 2 CPU cores; merged after
# configs/defaults.yaml. A size preset (--size) wins over the dimensions and step counts
# here. Figures: docs/performance.md, "Time to result" (bench --to-result, LVS, pixels).
env:
  name: jaco
  image_size: 64      # the cube and grip at 64 x 64 (at 32 the cube is 2 px)

model:                # the Cliff preset's networks and rates: LVS solved 3/3 seeds of the
                      # lattice variant (env.control=lattice) in 85-90 s (2,000 env steps;
                      # docs/performance.md)
  deter: 64
  hidden: 64
  units: 64
  stoch: 8
  classes: 8
  cnn_depth: 8        # 8-16-32-64 channels at 64 px
  lr: 1.0e-3

behavior:
  actor_lr: 1.0e-4
  critic_lr: 1.0e-3

train:
  steps: 40000        # budget
  batch: 8
  length: 16
  train_ratio: 128    # 1 update per env step after prefill
  eval_every: 1000    # 20 greedy episodes of up to 100 steps: 0.7% of the wall

lvs:
  revisit: code        # lattice: precision 1.000, recall 1.000 (48 true pairs) after 2,500 steps
  threshold: 0.0
  starts: 32          # imagination (lvs.source=imagination) from 32 of the 128 states:
                      # 42.8 ms CPU per update against 66.6 with all 128 (35.2 from replay)
