# large: DreamerV3 (2023) "medium" dimensions (GPU), with its learning rates, batch and
# train ratio.
model: {deter: 1024, hidden: 1024, stoch: 32, classes: 32, units: 640, mlp_layers: 3,
        cnn_depth: 48, lr: 1.0e-4}
behavior: {actor_lr: 3.0e-5, critic_lr: 3.0e-5}
train: {size: large, batch: 16, length: 64, train_ratio: 512}
