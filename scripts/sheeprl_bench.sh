#!/usr/bin/env bash
# sheeprl 0.8.4 DreamerV3-XS seconds per update on this machine, for `bench --size xs`.
# A scratch venv (never a dependency of the project): VENV (default /tmp/sheeprl-venv).
# Method: two runs on sheeprl's discrete dummy env (64 x 64 pixels, batch 16 x 64, fp32,
# replay_ratio 1, learning_starts 1024) that differ only in total_steps (1030 and 1040);
# the difference of their wall times over 10 is the time of one update, start-up and
# prefill cancelling out.
# Usage: bash scripts/sheeprl_bench.sh [THREADS]   (prints one JSON line)
set -euo pipefail
venv=${VENV:-/tmp/sheeprl-venv}
threads=${1:-2}
if [ ! -x "$venv/bin/sheeprl" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q torch==2.13.0   # the CPU build on this disk, before sheeprl
    "$venv/bin/pip" install -q sheeprl==0.8.4
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
run() {
    local steps=$1 start end
    start=$(date +%s.%N)
    (cd "$work" && OMP_NUM_THREADS=$threads "$venv/bin/sheeprl" exp=dreamer_v3 env=dummy \
        algo=dreamer_v3_XS fabric.accelerator=cpu fabric.devices=1 env.num_envs=1 \
        env.screen_size=64 env.capture_video=False algo.total_steps="$steps" \
        algo.learning_starts=1024 algo.replay_ratio=1 algo.per_rank_batch_size=16 \
        algo.per_rank_sequence_length=64 'algo.cnn_keys.encoder=[rgb]' \
        'algo.cnn_keys.decoder=[rgb]' 'algo.mlp_keys.encoder=[]' 'algo.mlp_keys.decoder=[]' \
        checkpoint.every=100000 checkpoint.save_last=False buffer.checkpoint=False \
        metric.log_level=0 algo.run_test=False > "$work/log-$steps.txt" 2>&1)
    end=$(date +%s.%N)
    echo "$end - $start" | bc -l
}
t1030=$(run 1030)
t1040=$(run 1040)
python3 -c "import json; a, b = $t1030, $t1040; print(json.dumps({'sheeprl': '0.8.4', 'preset': 'dreamer_v3_XS', 'threads': $threads, 'wall_1030_s': a, 'wall_1040_s': b, 's_per_update': (b - a) / 10}))"
