# Gathering world preset; merged after configs/defaults.yaml.
env:
  name: gathering

tabular:
  episodes: 10000      # training episodes per seed
