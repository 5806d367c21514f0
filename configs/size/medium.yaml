# medium: DreamerV3 (2023) "small" dimensions (GPU or a patient CPU), with its learning
# rates, batch and train ratio.
model: {deter: 512, hidden: 512, stoch: 32, classes: 32, units: 512, mlp_layers: 2, cnn_depth: 32,
        lr: 1.0e-4}
behavior: {actor_lr: 3.0e-5, critic_lr: 3.0e-5}
train: {size: medium, batch: 16, length: 64, train_ratio: 512}
