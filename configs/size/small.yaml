# small: between sheeprl's XS and DreamerV3's small; the size of the runs in docs/results.md.
# Learning rates are raised over DreamerV3's (1e-4 model, 3e-5 actor and critic) and the
# train ratio halved (512 -> 256), so that a grid world is learned within about an hour on 2
# CPU cores. Every key a world preset sizes is set here, so --size small is the same run on
# every world.
model: {deter: 256, hidden: 256, stoch: 16, classes: 16, units: 256, mlp_layers: 1, cnn_depth: 16,
        lr: 3.0e-4}
behavior: {actor_lr: 1.0e-4, critic_lr: 1.0e-4}
train: {size: small, batch: 16, length: 64, train_ratio: 256}
