# Cliff world preset; merged after configs/defaults.yaml, before the size preset.
env:
  name: cliff
  image_size: 32      # a 10 x 8 grid is legible at 32 x 32 (3 px per cell); 4x cheaper CNN

tabular:
  episodes: 3000      # training episodes per seed

train:
  steps: 10000        # Dreamer: environment steps (about an hour at the small size on 2 cores)
  eval_every: 1000
