# tiny: for tests; a whole training call runs in seconds on a CPU.
model: {deter: 32, hidden: 32, stoch: 4, classes: 4, units: 32, mlp_layers: 1, cnn_depth: 4}
behavior: {horizon: 5}
train: {size: tiny, batch: 4, length: 8, steps: 300, prefill: 100, train_ratio: 32,
        log_every: 100, eval_every: 150, eval_episodes: 2, final_episodes: 4, checkpoint_every: 20,
        chunk: 64}
