# Time to result on the CPU: the commands behind the JSON files of this folder.
# Each seed has one core (--jobs 1 --threads 1, two such benchmarks side by side on 2 cores).
# Where a world's seeds ran as two commands, their JSON files are merged into {world}-{method}.json.
B="dreamer-lvs bench --to-result --jobs 1 --threads 1"

# LVS with the world presets (configs/world/*.yaml)
$B --env cliff --method lvs --seeds 3 --limit 600 --out cliff-lvs.json
$B --env gathering --method lvs --seeds 1 --limit 1500 --set record.every=0 --out gathering-lvs-0.json
$B --env gathering --method lvs --seeds 2 --first-seed 1 --limit 1500 --out gathering-lvs-12.json
$B --env youbot --method lvs --seeds 1 --limit 1800 --set record.every=0 --set train.eval_every=2000 --set train.steps=60000 --set lvs.explore_final=0.3 --out youbot-lvs-constant-explore-0.json
$B --env youbot --method lvs --seeds 1 --first-seed 1 --limit 3600 --set train.eval_every=2000 --set train.steps=60000 --set lvs.explore_final=0.3 --out youbot-lvs-constant-explore-1.json
# youBot with its preset (exploration 0.3 -> 0.05 over 30,000 env steps)
$B --env youbot --method lvs --seeds 1 --limit 1500 --out youbot-lvs-0.json
dreamer-lvs bench --to-result --jobs 2 --threads 1 --env youbot --method lvs --seeds 2 --first-seed 1 --limit 1200 --out youbot-lvs-12.json
# youBot seen from its own onboard camera, the paper's variant (env.camera=onboard)
$B --env youbot --method lvs --seeds 1 --limit 1800 --set env.camera=onboard --out youbot-onboard-lvs.json
$B --env doom --method lvs --seeds 1 --limit 900 --out doom-lvs.json
$B --env jaco --method lvs --seeds 1 --limit 900 --out jaco-lvs-0.json
$B --env jaco --method lvs --seeds 2 --first-seed 1 --limit 900 --out jaco-lvs-12.json

# Dreamer and TA with the same presets, limited to 3x LVS's median time on the world
$B --env cliff --method dreamer --seeds 3 --limit 360 --out cliff-dreamer.json
$B --env cliff --method ta --seeds 3 --limit 360 --out cliff-ta.json
$B --env gathering --method dreamer --seeds 1 --limit 1164 --out gathering-dreamer.json
$B --env gathering --method ta --seeds 1 --limit 1164 --out gathering-ta.json

# How the Cliff preset was chosen (cliff-lvs-preset-sweep.json: each row's --set list is in
# its "overrides"), seed 11, then seeds 12-13 for the chosen rates:
S="--set train.steps=10000 --set train.batch=8 --set train.length=16 --set train.eval_every=500 --set record.every=0"
S="$S --set behavior.actor_lr=1e-4 --set train.train_ratio=128 --set model.stoch=8 --set model.classes=8 --set model.cnn_depth=8"
W64="--set model.deter=64 --set model.hidden=64 --set model.units=64"
W32="--set model.deter=32 --set model.hidden=32 --set model.units=32"
$B --env cliff --seeds 1 --first-seed 11 --limit 600 $S $W64 --set model.lr=3e-4 --set behavior.critic_lr=1e-4
$B --env cliff --seeds 1 --first-seed 11 --limit 600 $S $W64 --set model.lr=6e-4 --set behavior.critic_lr=3e-4
$B --env cliff --seeds 1 --first-seed 11 --limit 600 $S $W32 --set model.lr=3e-4 --set behavior.critic_lr=1e-4
$B --env cliff --seeds 1 --first-seed 11 --limit 600 $S $W64 --set model.lr=1e-3 --set behavior.critic_lr=1e-3
$B --env cliff --seeds 2 --first-seed 12 --jobs 2 --limit 600 $S $W64 --set model.lr=1e-3 --set behavior.critic_lr=1e-3
