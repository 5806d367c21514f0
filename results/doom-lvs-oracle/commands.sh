# LVS on ViZDoom with the paper's revisit detection, the simulator's position (20 map units)
# and heading (20 degrees) as the same-state key (lvs.revisit=oracle), instead of the
# preset's latent detector; world preset otherwise, seed 1, 20,000 env steps, then the
# final evaluation of 100 greedy episodes (AMD EPYC, 2 cores, fp32, one thread, beside
# another run).
dreamer-lvs compare --env doom --methods lvs --first-seed 1 --seeds 1 --steps 20000 --jobs 1 \
    --threads 1 --set lvs.revisit=oracle --out DIR
dreamer-lvs report DIR
