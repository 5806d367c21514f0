# medium: DreamerV3 (2023) "small" dimensions (GPU or a patient CPU).
model: {deter: 512, hidden: 512, stoch: 32, classes: 32, units: 512, mlp_layers: 2, cnn_depth: 32}
train: {size: medium}
