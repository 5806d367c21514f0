# Table IV's ViZDoom column with the world preset (configs/world/doom.yaml: 5,000 prefill
# steps with each random action held 16 steps on average), 64 x 64 pixels, gamma = 1,
# 20,000 env steps, then a final evaluation of 100 greedy episodes per run: Dreamer, TA,
# LVS and LVS revisit=off (a plain Q critic) seeds 0-2, LVS with the preset's latent
# detector of that time (lvs.revisit=distance, 0.1); one run per core (AMD EPYC, 2 cores,
# fp32, one thread per run).
C="dreamer-lvs compare --env doom --steps 20000 --threads 1 --out DIR"
$C --seeds 1 --jobs 2 --methods lvs dreamer
$C --seeds 1 --jobs 1 --methods ta
$C --seeds 3 --jobs 1 --methods lvs
for m in dreamer ta; do   # two chains side by side: seed 1, then seed 2
  $C --first-seed 1 --seeds 1 --jobs 1 --methods $m && $C --first-seed 2 --seeds 1 --jobs 1 --methods $m &
done; wait
for s in 0 1 2; do   # two at a time, beside other runs
  $C --first-seed $s --seeds 1 --jobs 1 --methods lvs-off
done
dreamer-lvs report DIR
