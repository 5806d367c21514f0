# Table IV's youBot column seen from the robot's onboard camera (the paper's variant,
# env.camera=onboard; the world preset configs/world/youbot.yaml otherwise), 32 x 32 pixels
# plus the cells-covered channel, gamma = 1, seeds 0-2 (Dreamer, TA, LVS and LVS
# revisit=off, a plain Q critic), 8,000 env steps, then a final
# evaluation of 100 greedy episodes per run; one run at a time per core, two side by side
# (AMD EPYC, 2 cores, fp32, one thread per run).
dreamer-lvs compare --env youbot --methods lvs dreamer ta --seeds 3 --steps 8000 --jobs 1 \
    --threads 1 --set env.camera=onboard --out DIR
dreamer-lvs compare --env youbot --methods lvs-off --seeds 3 --steps 8000 --jobs 1 \
    --threads 1 --set env.camera=onboard --out DIR
dreamer-lvs report DIR
