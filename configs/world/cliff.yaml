# Cliff world preset; merged after configs/defaults.yaml.
env:
  name: cliff

tabular:
  episodes: 3000      # training episodes per seed
