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

model:
  deter: 256              # RSSM deterministic (GRU) state size.
  hidden: 256             # Width of the RSSM input and output blocks.
  stoch: 16               # Number of categorical latent groups.
  classes: 16             # Classes per latent group.
  units: 256              # Width of MLP layers (encoder, decoder, heads, actor, critic).
  mlp_layers: 1           # Hidden layers of every MLP and head.
  cnn_depth: 16           # Channels of the first CNN stage (doubling per stage).
  bins: 255               # Two-hot bins of the reward head and critic (symlog -20..20).
  unimix: 0.01            # Uniform mixture of latent and discrete action distributions.
  free_nats: 1.0          # Free bits applied to the dynamics and representation KL.
  dyn_scale: 0.5          # Weight of the dynamics KL loss.
  rep_scale: 0.1          # Weight of the representation KL loss.
  prior_heads: 0.0        # Weight of the reward and continue losses on prior features (imagination's states); 0 = DreamerV3's.
  lr: 0.0001              # World-model Adam learning rate.
  eps: 1.0e-8             # World-model Adam epsilon.
  clip: 1000.0            # World-model gradient norm clip.

behavior:
  horizon: 15             # Imagination horizon H.
  discount: 1.0           # Discount gamma (1.0: the paper's undiscounted objective).
  lam: 0.95               # Lambda of the lambda-returns.
  entropy: 0.0003         # Actor entropy bonus.
  slowreg: 1.0            # Weight of the slow-critic regulariser.
  slow_fraction: 0.02     # EMA fraction of the slow critic per update.
  retnorm_decay: 0.99     # EMA decay of the return percentiles.
  cont_mode: false        # Imagine with the mode of the continue head (DreamerV3) instead of its probability.
  actor_lr: 3.0e-5        # Actor Adam learning rate.
  critic_lr: 3.0e-5       # Critic Adam learning rate.
  eps: 1.0e-5             # Actor and critic Adam epsilon.
  clip: 100.0             # Actor and critic gradient norm clip.

lvs:
  revisit: code           # Same-state test: code (latent codes), distance (latent TV), oracle (needs source replay), off.
  source: replay          # Critic targets from replayed real windows, or from imagined windows (imagination).
  threshold: 0.0          # code: largest fraction of differing groups; distance: largest mean TV distance.
  horizon: 0              # Imagination horizon of LVS; 0 = behavior.horizon.
  starts: 512             # Imagination start states per update (of B * T = 1024); 0 = all.
  bootstrap_revisit: true # Count the bootstrap state s_H in revisit detection.
  lv_margin: 0            # Do not train Q_lv from last visits in the final N steps of a window.
  lv_prior: 0.1           # Pull of Q_lv towards 0 at revisit samples (never-last-visit actions); 0 = the paper's.
  prior_at: revisit       # Where that pull applies: revisit (every revisit sample) or self_loop (s_{t+1} is s_t).
  act: q                  # Acting policy: q (greedy on Q_rv + Q_lv; no actor trained) or actor (trained on Q).
  tie: 0.0                # lvs.act=q: actions within this of the best Q share the greedy probability; 0 = argmax.
  explore: 0.3            # Uniform-random action probability when imagining and acting in training.
  explore_final: 0.3      # Rate reached at explore_steps, linearly from explore (then kept).
  explore_steps: 0        # Env steps of that decay; 0 = a constant explore.

train:
  method: dreamer         # Method: dreamer (vanilla), ta (time-awareness) or lvs (last-visit sampling).
  size: world             # Size preset applied (configs/size/*.yaml), for the record; world = the world preset's.
  steps: 40000            # Environment steps to train for.
  prefill: 1000           # Uniformly random environment steps before training starts.
  batch: 16               # Sequences per batch B.
  length: 64              # Sequence length T.
  train_ratio: 512.0      # Replayed steps per environment step; updates per step = ratio / (B * T).
  capacity: 1000000       # Replay capacity in steps.
  recent: 0.0             # Fraction of each batch from the newest recent_steps steps; 0 = uniform (DreamerV3 2023).
  recent_steps: 2000      # Size in env steps of that recent window.
  chunk: 1024             # Steps per replay chunk file.
  log_every: 500          # Environment steps between metric records.
  eval_every: 2000        # Environment steps between greedy evaluations.
  eval_episodes: 10       # Greedy episodes per evaluation.
  final_window: 100       # Final performance = mean return of the last N greedy evaluation episodes.
  solve_at: null          # Stop once a greedy evaluation reaches this and a confirmation confirms it; null = all steps.
  confirm_episodes: 100   # Greedy episodes of that confirmation.
  checkpoint_every: 500   # Updates between checkpoints (and one at exit).
  device: auto            # auto (CUDA when present), cpu, cuda or cuda:N.
  precision: auto         # auto (bf16 on CUDA, fp32 on CPU), fp32 or bf16 (autocast).
  threads: 0              # torch CPU threads; 0 = all cores.
  compile: false          # torch.compile the world model and behaviour networks.

record:
  every: 1                # Record every N-th evaluation into RUN_DIR/recordings/ (0 = off; 1 = every one).
  episodes: 1             # Greedy evaluation episodes per recording (the first N).
  jpeg_quality: 85        # JPEG quality of the recorded frames; 0 = lossless PNG.
