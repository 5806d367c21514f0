"""dreamer-lvs: Dreamer with last-visit sampling for undiscounted RL."""

__version__ = "0.2.0"
