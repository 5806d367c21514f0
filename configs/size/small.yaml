# small: the CPU default (between sheeprl's XS and DreamerV3's small).
model: {deter: 256, hidden: 256, stoch: 16, classes: 16, units: 256, mlp_layers: 1, cnn_depth: 16}
train: {size: small}
