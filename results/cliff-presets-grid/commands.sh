# Table IV's Cliff-Walking row with the world preset (configs/world/cliff.yaml), 32 x 32
# pixels, gamma = 1, 5 independent seeds, 8,000 env steps, then a final evaluation of 100
# greedy episodes per run (train.final_episodes); one run per core (AMD EPYC, 2 cores).
# lvs-off is LVS with lvs.revisit=off and otherwise identical settings.
C="dreamer-lvs compare --env cliff --seeds 5 --steps 8000 --jobs 1 --threads 1 --set record.every=0 --out DIR"
$C --methods dreamer ta
$C --methods lvs
$C --methods lvs-off
# Run again, the same command gives finished runs without a final evaluation theirs (and
# nothing else); the table is the final evaluations'.
$C --methods dreamer ta lvs lvs-off
dreamer-lvs report DIR
