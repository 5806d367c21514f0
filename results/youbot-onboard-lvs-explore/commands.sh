# LVS on youBot from the onboard camera with its exploration schedule fitted to the
# 8,000-step budget: 0.3 -> 0.05 over the first 4,000 env steps (the world preset decays it
# over 30,000, so it is still about 0.24 at 8,000). Seeds 0-2, otherwise as
# youbot-onboard-grid (AMD EPYC, 2 cores, fp32, one thread per run, two side by side).
dreamer-lvs compare --env youbot --methods lvs --seeds 3 --steps 8000 --jobs 1 --threads 1 \
    --set env.camera=onboard --set lvs.explore_steps=4000 --out DIR
dreamer-lvs report DIR
