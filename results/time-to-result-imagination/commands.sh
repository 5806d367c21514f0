# LVS through imagination against LVS from replay on Cliff-Walking pixels (world preset),
# 3 seeds each, one core per seed (--jobs 1 --threads 1), AMD EPYC, 2 cores. The two
# benchmarks ran one after the other on one core while the other core ran a compare.
B="dreamer-lvs bench --to-result --env cliff --method lvs --seeds 3 --limit 600 --jobs 1 --threads 1 --set record.every=0"
# lvs.horizon=10 and lvs.starts=32 are the defaults of the world preset
$B --set lvs.source=imagination --set lvs.horizon=10 --set lvs.starts=32 --set model.prior_heads=1 --out cliff-lvs-imagination.json
$B --out cliff-lvs-replay.json
$B --set lvs.source=imagination --set lvs.horizon=10 --set lvs.starts=32 --out cliff-lvs-imagination-no-prior-heads.json
# Gathering, seeds 0 and 1, one call each, merged into gathering-lvs-imagination.json;
# replay: ../time-to-result-cpu/gathering-lvs.json
G="dreamer-lvs bench --to-result --env gathering --method lvs --seeds 1 --limit 900 --jobs 1 --threads 1 --set record.every=0"
$G --first-seed 0 --set lvs.source=imagination --set model.prior_heads=1 --out gathering-imagination-0.json
$G --first-seed 1 --set lvs.source=imagination --set model.prior_heads=1 --out gathering-imagination-1.json
# Seeds 3-5, the two benchmarks side by side (one core each, nothing else running)
$B --first-seed 3 --set lvs.source=imagination --set model.prior_heads=1 --out cliff-lvs-imagination-seeds-3-5.json
$B --first-seed 3 --out cliff-lvs-replay-seeds-3-5.json
