# small: the CPU default, between sheeprl's XS and DreamerV3's small. Learning rates are
# raised over DreamerV3's (1e-4 model, 3e-5 actor and critic) and the train ratio halved
# (512 -> 256) so that a grid world is learned within about an hour on 2 CPU cores; the
# other sizes keep DreamerV3's values. See "Deviations" in the README.
model: {deter: 256, hidden: 256, stoch: 16, classes: 16, units: 256, mlp_layers: 1, cnn_depth: 16,
        lr: 3.0e-4}
behavior: {actor_lr: 1.0e-4, critic_lr: 1.0e-4}
train: {size: small, train_ratio: 256}
