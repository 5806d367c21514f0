# Table IV's ViZDoom column with the world preset (configs/world/doom.yaml: 5,000 prefill
# steps with each random action held 16 steps on average), 64 x 64 pixels, gamma = 1,
# seed 0, 20,000 env steps, then a final evaluation of 100 greedy episodes per run; one run
# per core (AMD EPYC, 2 cores, fp32, one thread per run).
C="dreamer-lvs compare --env doom --seeds 1 --steps 20000 --jobs 2 --threads 1 --out DIR"
$C --methods lvs dreamer
$C --methods ta --jobs 1
dreamer-lvs report DIR
