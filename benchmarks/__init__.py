"""Benchmarks: Dreamer update and loop speed (dreamer_bench), world speed and checks."""
