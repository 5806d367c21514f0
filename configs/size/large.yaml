# large: DreamerV3 (2023) "medium" dimensions (GPU).
model: {deter: 1024, hidden: 1024, stoch: 32, classes: 32, units: 640, mlp_layers: 3,
        cnn_depth: 48}
train: {size: large}
