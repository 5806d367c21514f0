# Table IV's Gathering row with the world preset (configs/world/gathering.yaml), 32 x 32
# pixels, gamma = 1, 5 independent seeds, 15,000 env steps, then a final evaluation of 100
# greedy episodes per run (train.final_episodes); two runs side by side, one thread each
# (AMD EPYC, 2 cores). lvs-off is LVS with lvs.revisit=off and otherwise identical settings.
dreamer-lvs compare --env gathering --methods lvs lvs-off dreamer ta --seeds 5 --steps 15000 --jobs 2 --threads 1 --set record.every=0 --out DIR
dreamer-lvs report DIR
