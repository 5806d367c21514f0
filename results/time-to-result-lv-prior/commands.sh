# lvs.lv_prior on Cliff-Walking pixels (world preset, critic targets from replay), seeds 0-1,
# one core per seed, AMD EPYC, 2 cores (the other core ran a compare). The default
# (lv_prior 0.1 at every revisit sample) is ../time-to-result-imagination/cliff-lvs-replay.json.
B="dreamer-lvs bench --to-result --env cliff --method lvs --seeds 2 --limit 400 --jobs 1 --threads 1 --set record.every=0"
$B --set lvs.lv_prior=0 --out cliff-lv-prior-0.json
$B --set lvs.lv_prior=0.01 --out cliff-lv-prior-0.01.json
$B --set lvs.prior_at=self_loop --out cliff-prior-at-self-loop.json
