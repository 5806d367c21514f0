# Defaults for every config key; must match the dataclass defaults in dreamer_lvs/config.py.
# Later presets (configs/world/*.yaml) and command-line overrides (a.b=value) win over these.

seed: 0               # base random seed
logdir: logs          # folder under which run folders are created

env:
  name: cliff         # world short name (cliff, gathering) or Gymnasium id
  obs: vector         # observation kind: vector or pixels
  image_size: 64      # side length in pixels of pixel observations
  layout: null        # ASCII map text, or a path to a file holding one; null = the world's default
  slip_prob: 0.4      # probability of a random move inside slip cells
  horizon: null       # episode step limit; null = the world's registered default

tabular:
  lr: 0.05            # constant step size of the Monte Carlo update
  epsilon: 0.3        # probability of a uniformly random action
  episodes: 3000      # training episodes per seed
  eval_every: 50      # training episodes between greedy evaluations
  eval_episodes: 10   # greedy episodes per evaluation
  final_window: 100   # final performance = mean return of the last N greedy evaluation episodes
