#!/usr/bin/env bash
# The GPU check, for one NVIDIA H100 or H200 and 16 cores, in at most 9 minutes:
#   1. the tests that exercise CUDA (pytest -m cuda);
#   2. `bench` for every size, fp32 and bf16;
#   3. the time-to-result benchmark for cliff and youbot with LVS, four seeds each, all
#      eight as parallel processes on the one GPU (two CPU threads each).
# Every step writes JSON (or a log) into OUT_DIR, eight files in all; a step that fails does
# not stop the next.
# Usage, from the repository root:  bash scripts/gpu_check.sh OUT_DIR
# Python: $PYTHON (default python3) with torch for CUDA and the project's dependencies;
# wheels in .whl/ (scripts/gpu_wheels.sh) are installed first where there is no network.
set -uo pipefail
out=${1:?usage: bash scripts/gpu_check.sh OUT_DIR}
mkdir -p "$out"
. "$(dirname "$0")/gpu_env.sh" gpu-check
cli=("$py" -m dreamer_lvs.cli)
# A dry run of the plumbing where there is no GPU:
#   DEVICE=cpu SIZES=tiny SEEDS=1 LIMIT=20 bash scripts/gpu_check.sh /tmp/gpu-check
device=${DEVICE:-cuda}
sizes=${SIZES:-tiny small xs medium large}
seeds=${SEEDS:-4}
limit=${LIMIT:-210}
start=$(date +%s)
step() { echo "== $1 ($(($(date +%s) - start)) s)" | tee -a "$out/steps.log"; }

step "machine"
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv; nproc;
  "$py" -c "import torch; print(torch.__version__, torch.cuda.get_device_name(0))"; } \
    > "$out/machine.txt" 2>&1

step "tests -m cuda"
timeout 100 "$py" -m pytest -q -m cuda tests/test_device.py > "$out/tests.log" 2>&1
echo "rc $?" >> "$out/tests.log"

for precision in fp32 bf16; do
    step "bench $precision"
    timeout 90 "${cli[@]}" bench --size $sizes --device "$device" \
        --updates 8 --set train.precision="$precision" --json \
        > "$out/bench-$precision.json" 2>> "$out/steps.log"
done

step "time to result: cliff and youbot, LVS, $seeds seeds each, in parallel"
for world in cliff youbot; do
    timeout 230 "${cli[@]}" bench --to-result --env "$world" --method lvs --seeds "$seeds" \
        --jobs "$seeds" --threads 2 --limit "$limit" --set train.device="$device" --out "$out/to-result-$world.json" \
        >> "$out/to-result.log" 2>&1 &
done
wait
step "done"
