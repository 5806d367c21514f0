# youBot covering preset, sized for time to result on 2 CPU cores; merged after
# configs/defaults.yaml. A size preset (--size) wins over the dimensions and step counts
# here. Figures: docs/performance.md, "Time to result" (bench --to-result, LVS, pixels).
env:
  name: youbot
  image_size: 32      # the overhead view of six cells is legible at 32 x 32

model:                # the Cliff preset's networks and rates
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

lvs:
  revisit: code        # precision 0.433, recall 0.970 after 4,000 steps; no setting reached a
  threshold: 0.0      # precision of 0.55 (docs/results.md, "Revisit detection")
                      # From the onboard camera (env.camera=onboard) set lvs.revisit=embed and
                      # lvs.threshold=0.003: on the final 8,000-step checkpoints code 0 found
                      # 22-49% of the revisits and embed 0.003 98-100%; LVS 5.69 -> 6.00
                      # (docs/results.md, "youBot from the onboard camera"). Overhead, embed
                      # 0.001 at 16,000 steps: 4.71 +- 0.19 (seeds 0-1) against code 0's 4.42
                      # (seed 0), not separated ("youBot from the overhead camera")
  starts: 32          # imagination (lvs.source=imagination) from 32 of the 128 states:
                      # 42.8 ms CPU per update against 66.6 with all 128 (35.2 from replay)
  explore_final: 0.05 # exploration 0.3 -> 0.05 over the first 30,000 env steps: 3/3 seeds
  explore_steps: 30000 # solved in 528-947 s (median 817); at a constant 0.3 seeds 0-1 were not
                       # solved in 30 and 37 minutes (greedy episodes circled after five cells)
