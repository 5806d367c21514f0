# xs: exactly the dimensions of sheeprl 0.8.4's DreamerV3-XS preset (for like-for-like speed):
# dense units 256 with 1 MLP layer, CNN channel multiplier 24, recurrent state 256,
# hidden 256, stochastic 32 x 32, 255 bins; batch 16 x 64.
model: {deter: 256, hidden: 256, stoch: 32, classes: 32, units: 256, mlp_layers: 1, cnn_depth: 24,
        bins: 255}
train: {size: xs, batch: 16, length: 64}
env: {image_size: 64}   # the speed comparison is at 64 x 64 pixels
