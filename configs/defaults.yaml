# Every config key with its default, generated from the dataclasses of
# dreamer_lvs/config.py (defaults_yaml); edit those, not this file. Later presets
# (configs/world/*.yaml, configs/size/*.yaml) and overrides (--set a.b=value) win.

seed: 0                     # Base random seed (tabular: the first seed of the range).
logdir: logs                # Folder under which run folders are created.

env:  # The environment.
  name: cliff               # World short name (e.g. cliff, gathering) or Gymnasium id.
  obs: vector               # Observation kind: "vector" or "pixels".
  image_size: 64            # Side length in pixels of pixel observations.
  layout: null              # ASCII map text, or a path to a file holding one; null = the world's default.
  slip_prob: 0.4            # Probability of a random move inside slip cells.
  horizon: null             # Episode step limit; null = the world's registered default.
  camera: null              # youBot's camera: overhead (the whole room from above) or onboard (the robot's own forward view, the paper's); null = the world's default (overhead).
  control: null             # Jaco's arm control: continuous (each action displaces the grip target, reached through the joints with contacts, the paper's) or lattice (the hand placed on 0.1 m cells by inverse kinematics); null = the world's default (continuous).

tabular:  # The tabular Monte Carlo agent.
  lr: 0.05                  # Constant step size of the Monte Carlo update.
  epsilon: 0.3              # Probability of a uniformly random action.
  episodes: 3000            # Training episodes per seed.
  eval_every: 50            # Training episodes between greedy evaluations.
  eval_episodes: 10         # Greedy episodes per evaluation.
  final_window: 100         # Final performance = mean return of the last N greedy evaluation episodes.

model:  # The world model.
  deter: 256                # RSSM deterministic (GRU) state size.
  hidden: 256               # Width of the RSSM input and output blocks.
  stoch: 16                 # Number of categorical latent groups.
  classes: 16               # Classes per latent group.
  units: 256                # Width of MLP layers (encoder, decoder, heads, actor, critic).
  mlp_layers: 1             # Hidden layers of every MLP and head.
  cnn_depth: 16             # Channels of the first CNN stage (doubling per stage).
  bins: 255                 # Two-hot bins of the reward head and critic (symlog -20..20).
  unimix: 0.01              # Uniform mixture of latent and discrete action distributions.
  free_nats: 1.0            # Free bits applied to the dynamics and representation KL.
  dyn_scale: 0.5            # Weight of the dynamics KL loss.
  rep_scale: 0.1            # Weight of the representation KL loss.
  prior_heads: 0.0          # Weight of the reward and continue losses on prior features, the states imagination sees; 0 = DreamerV3's (posterior features only).
  lr: 0.0001                # World-model Adam learning rate.
  eps: 1.0e-08              # World-model Adam epsilon.
  clip: 1000.0              # World-model gradient norm clip.

behavior:  # Actor-critic learning in imagination.
  horizon: 15               # Imagination horizon H.
  discount: 1.0             # Discount gamma (1.0: the paper's undiscounted objective).
  lam: 0.95                 # Lambda of the lambda-returns.
  entropy: 0.0003           # Actor entropy bonus.
  slowreg: 1.0              # Weight of the slow-critic regulariser.
  slow_fraction: 0.02       # EMA fraction of the slow critic per update.
  retnorm_decay: 0.99       # EMA decay of the return percentiles.
  cont_mode: false          # Imagine with the mode of the continue head (DreamerV3) instead of its probability.
  actor_lr: 3.0e-05         # Actor Adam learning rate.
  critic_lr: 3.0e-05        # Critic Adam learning rate.
  eps: 1.0e-05              # Actor and critic Adam epsilon.
  clip: 100.0               # Actor and critic gradient norm clip.

lvs:  # Last-visit sampling in imagination.
  revisit: code             # Same-state test: code (latent argmax codes), distance (latent total variation), embed (cosine distance of the encoder's embeddings of the observations; needs lvs.source=replay), oracle (the world's info['revisit_key']; needs lvs.source=replay) or off (no revisits: a plain Q critic).
  source: replay            # Where the critic's targets come from: replay (replayed real windows, the paper's Algorithm 1 with bootstraps at window ends) or imagination (imagined windows).
  threshold: 0.0            # code: largest fraction of differing latent groups; distance: largest mean total-variation distance; embed: largest cosine distance; still the same state.
  horizon: 10               # Imagination horizon of LVS (the paper's model-based agent: 10); 0 = behavior.horizon.
  starts: 512               # Imagination start states per update, drawn from the B * T posterior states (0 = all); 512 of 1024 keeps an LVS update's cost close to Dreamer's.
  bootstrap_revisit: true   # Count the bootstrap state s_H in revisit detection (a return to s_t at s_H).
  lv_margin: 0              # Do not train Q_lv from last visits in the final N steps of a window (0: train all).
  lv_prior: 0.1             # Weight of a pull of Q_lv towards 0 at revisit samples: a prior for actions that are never a last visit (e.g. into a wall); 0 = the paper's masked estimator.
  prior_at: revisit         # Where lvs.lv_prior pulls Q_lv to 0: revisit (every revisit sample) or self_loop (only where s_{t+1} is s_t, e.g. a wall bump: the one action that can never be a last visit, leaving the other revisit samples unbiased).
  act: q                    # Acting policy: q (greedy on Q_rv + Q_lv, as the paper's Q-based agents act; no actor is trained) or actor (Dreamer's actor, trained on Q in imagination); lvs.explore is mixed into either.
  tie: 0.0                  # With lvs.act=q, actions whose Q_rv + Q_lv lies within this of the largest share the greedy probability of the behaviour policy (the tabular agents break exact ties at random; a network's values where it has learned nothing differ by noise, and their argmax walks one fixed loop); 0 = argmax. Evaluation stays argmax.
  explore: 0.3              # Probability of a uniformly random action in the behaviour policy, in imagination and when acting in training (the paper's exploration rate); 0 = the acting policy alone.
  explore_final: 0.3        # Exploration rate reached at env step lvs.explore_steps, linearly from lvs.explore (and kept after it); with lvs.explore_steps 0 the rate stays lvs.explore.
  explore_steps: 0          # Env steps of the linear decay from lvs.explore to lvs.explore_final (0: none).

train:  # The Dreamer training loop.
  method: dreamer           # Method: dreamer (vanilla), ta (time-awareness: elapsed time observed, timeouts terminal) or lvs (last-visit sampling).
  size: world               # Size preset applied (configs/size/*.yaml), for the record; world = the world preset's own dimensions.
  steps: 40000              # Environment steps to train for.
  prefill: 1000             # Uniformly random environment steps before training starts.
  prefill_hold: 1.0         # Mean number of steps a random prefill action is held (geometric, drawn anew at every episode start): 1 = a new uniform action every step, DreamerV3's prefill.
  batch: 16                 # Sequences per batch B.
  length: 64                # Sequence length T.
  train_ratio: 512.0        # Replayed steps per environment step; updates per step = ratio / (B * T).
  capacity: 1000000         # Replay capacity in steps.
  recent: 0.0               # Fraction of each batch drawn from the newest train.recent_steps steps (the rest uniformly from the replay); 0 = uniform replay, DreamerV3's 2023 default.
  recent_steps: 2000        # Size in env steps of the recent window of train.recent.
  chunk: 1024               # Steps per replay chunk file.
  log_every: 500            # Environment steps between metric records.
  eval_every: 2000          # Environment steps between greedy evaluations.
  eval_episodes: 10         # Greedy episodes per evaluation.
  final_window: 100         # Final performance = mean return of the last N greedy evaluation episodes.
  final_episodes: 100       # Greedy episodes of the final evaluation, run once training reaches train.steps (0 = none): the last greedy episodes, so final performance is the final policy's.
  solve_at: null            # Stop once solved: when a greedy evaluation's mean return reaches this, a train.confirm_episodes greedy evaluation on episodes of its own confirms it, and training stops at the first confirmation; null = train all train.steps.
  confirm_episodes: 100     # Greedy episodes of a confirmation (train.solve_at).
  checkpoint_every: 500     # Updates between checkpoints (and one at exit).
  device: auto              # auto (CUDA when present), cpu, cuda or cuda:N.
  precision: auto           # auto (bf16 on CUDA, fp32 on CPU), fp32 or bf16 (autocast).
  threads: 0                # torch CPU threads; 0 = all cores.
  compile: false            # torch.compile the world model and behaviour networks.

record:  # Rerun recordings of evaluations.
  every: 1                  # Record every N-th evaluation into RUN_DIR/recordings/ (0 = off; 1 = every one).
  episodes: 1               # Greedy evaluation episodes per recording (the first N).
  jpeg_quality: 85          # JPEG quality of the recorded frames; 0 = lossless PNG.
