# Table IV's Jaco column with the world preset (configs/world/jaco.yaml) and the default
# continuous control (grip-target moves reached through the joints with contacts), 64 x 64
# pixels, gamma = 1, 5,000 env steps, then a final evaluation of 100 greedy episodes per
# run; seeds 0-2; one run per core, two side by side (AMD EPYC, 2 cores, fp32, one thread
# per run; LVS revisit=off seeds 1-2 on an AMD EPYC with AVX2 only).
C="dreamer-lvs compare --env jaco --steps 5000 --threads 1 --out DIR"
$C --methods lvs dreamer ta lvs-off --seeds 1 --jobs 1
$C --methods lvs dreamer ta --seeds 2 --jobs 1
$C --methods lvs dreamer ta --seeds 3 --jobs 2
for s in 1 2; do $C --methods lvs-off --first-seed $s --seeds 1 --jobs 1 & done; wait   # side by side, each into its own DIR, then merged
dreamer-lvs report DIR
