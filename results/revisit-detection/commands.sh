# Latent revisit detectors against the oracle keys, on LVS pixel runs with the world presets
# (one thread each, AMD EPYC, 2 cores).
for w in jaco:2500 youbot:4000 doom:3000 gathering:4000; do
  env=${w%%:*}; steps=${w##*:}
  dreamer-lvs train --env $env --method lvs --steps $steps --set train.eval_every=$steps \
      --set record.every=0 --set train.threads=1 --logdir det/$env --quiet
  python scripts/revisit_detector.py det/$env/${env}__lvs__0__*/ --sampled 10 --greedy 5 --json
done
# Cliff: the LVS runs of the Cliff grid (results/grid-presets), seeds 0 and 3
python scripts/revisit_detector.py DIR/cliff/lvs/gamma1/seed0 --sampled 30 --greedy 5 --json
