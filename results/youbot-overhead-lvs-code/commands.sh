# LVS on youBot from the default overhead camera with the world preset
# (configs/world/youbot.yaml: revisits by the exact latent code match, lvs.revisit=code, 0),
# 32 x 32 pixels plus the cells-covered channel, gamma = 1, seed 0, 16,000 env steps, then a
# final evaluation of 100 greedy episodes; one thread, beside another run (AMD EPYC, 2 cores,
# fp32). Its final checkpoint is scored in results/revisit-detection-late.
dreamer-lvs compare --env youbot --methods lvs --seeds 1 --steps 16000 --jobs 1 --threads 1 --out DIR
dreamer-lvs report DIR
