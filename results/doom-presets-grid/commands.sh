# Table IV's ViZDoom column with the world preset (configs/world/doom.yaml: 5,000 prefill
# steps with each random action held 16 steps on average), 64 x 64 pixels, gamma = 1,
# 20,000 env steps, then a final evaluation of 100 greedy episodes per run: Dreamer and TA
# seed 0, LVS seeds 0-2; one run per core (AMD EPYC, 2 cores, fp32, one thread per run).
C="dreamer-lvs compare --env doom --steps 20000 --threads 1 --out DIR"
$C --seeds 1 --jobs 2 --methods lvs dreamer
$C --seeds 1 --jobs 1 --methods ta
$C --seeds 3 --jobs 1 --methods lvs
dreamer-lvs report DIR
