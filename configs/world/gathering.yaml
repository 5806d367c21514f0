# Gathering world preset; merged after configs/defaults.yaml, before the size preset.
env:
  name: gathering
  image_size: 32       # a 9 x 7 grid is legible at 32 x 32

tabular:
  episodes: 10000      # training episodes per seed

train:
  steps: 25000         # Dreamer: environment steps (at 20,000 the last 100 greedy episodes still
                       # span 11k-20k, before LVS learns the detour: docs/results.md, "Gathering: four seeds")
  eval_every: 1000
  recent: 0.5          # half of each batch from the newest 2,000 steps (docs/results.md: "Gathering: ... recency")
  recent_steps: 2000

lvs:
  tie: 0.05            # actions within 0.05 of the best Q share the greedy probability, so
                       # a flat region is random-walked, not looped (README, "Near ties"); 5 seeds
                       # at 40k: 2.862 +- 0.234, CV 0.082 (2.800 +- 0.400, CV 0.143 without)
