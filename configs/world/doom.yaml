# ViZDoom navigation preset, sized for time to result on 2 CPU cores; merged after
# configs/defaults.yaml. A size preset (--size) wins over the dimensions and step counts
# here. Figures: docs/performance.md, "Time to result" (bench --to-result, LVS, pixels).
env:
  name: doom
  image_size: 64      # the first-person view: the corridor and the target pad are legible at 64

model:                # the Cliff preset's networks and rates: LVS not solved in 900 s (11,582
                      # env steps, no training episode reached the target; docs/performance.md)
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
  steps: 20000        # budget: LVS solved at 10,000-16,000 steps with this prefill
  prefill: 5000       # with 1,000 no training episode ever reached the target (0 of 47)
  prefill_hold: 16    # random prefill actions held 16 steps on average: 16 of 100 such
                      # episodes reach the target, 0 of 100 with a new action every step
  batch: 8
  length: 16
  train_ratio: 128    # 1 update per env step after prefill
  eval_every: 2000    # 20 greedy episodes of up to 300 steps: 3.1% of the wall

lvs:
  revisit: embed       # the encoder's embeddings of the frames: LVS 1.00 on seeds 0-2 at 20,000
  threshold: 0.01     # steps; with the latent's distance 0.1 (precision 0.976, recall 0.857
                      # after 3,000 steps) 1.00, 0.00, 0.00, its recall on the cycles of the
                      # final greedy policies 0.21 and 0.41 (docs/results.md, "ViZDoom")
  starts: 32          # imagination (lvs.source=imagination) from 32 of the 128 states:
                      # 42.8 ms CPU per update against 66.6 with all 128 (35.2 from replay)
