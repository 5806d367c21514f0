# DreamerV3's discounted objective (gamma = 1 - 1/333); the project default is gamma = 1.
behavior: {discount: 0.997}
