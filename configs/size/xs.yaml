# xs: exactly the dimensions of sheeprl 0.8.4's DreamerV3-XS preset (for like-for-like speed):
# dense units 256 with 1 MLP layer, CNN channel multiplier 24, recurrent state 256,
# hidden 256, stochastic 32 x 32, 255 bins; batch 16 x 64; DreamerV3's learning rates and
# train ratio.
model: {deter: 256, hidden: 256, stoch: 32, classes: 32, units: 256, mlp_layers: 1, cnn_depth: 24,
        bins: 255, lr: 1.0e-4}
behavior: {actor_lr: 3.0e-5, critic_lr: 3.0e-5}
train: {size: xs, batch: 16, length: 64, train_ratio: 512}
env: {image_size: 64}   # the speed comparison is at 64 x 64 pixels
