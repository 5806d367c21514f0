# Table IV's Jaco column with the world preset (configs/world/jaco.yaml) and the default
# continuous control (grip-target moves reached through the joints with contacts), 64 x 64
# pixels, gamma = 1, 5,000 env steps, then a final evaluation of 100 greedy episodes per
# run; one run at a time beside another comparison (AMD EPYC, 2 cores, fp32, one thread).
C="dreamer-lvs compare --env jaco --steps 5000 --jobs 1 --threads 1 --out DIR"
$C --methods lvs dreamer ta lvs-off --seeds 1
$C --methods lvs dreamer ta --seeds 2
dreamer-lvs report DIR
