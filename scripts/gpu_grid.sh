#!/usr/bin/env bash
# Table IV's pixel columns on one NVIDIA H100 or H200 and 16 cores, in at most 9 minutes:
# the CPU grid of docs/results.md on the GPU, one `compare` per world, all at once:
#   doom    Dreamer, TA, LVS, LVS revisit=off, 20,000 env steps (world preset)
#   jaco    the same four, 5,000 env steps (continuous control)
#   youbot  the same four, 8,000 env steps, env.camera=onboard (the paper's camera)
#   doom-oracle  LVS with the simulator's positions as revisit key (lvs.revisit=oracle),
#           20,000 env steps
# SEEDS seeds each (default 1: 13 runs), every run its own process on the one GPU (one
# CPU thread each). At the deadline the runs get SIGINT: each checkpoints and stops, so
# the same command on the same OUT_DIR resumes them. Then `report` writes report.md,
# report.json and the figures of each folder from whatever has run (finished runs with
# their final evaluation of 100 greedy episodes; the others by their last evaluations).
# Usage, from the repository root:  bash scripts/gpu_grid.sh OUT_DIR
# Python: $PYTHON (default python3) with torch for CUDA and the project's dependencies;
# wheels in .whl/ (scripts/gpu_wheels.sh) are installed first where there is no network:
# about 130 MB with vizdoom (39 MB) and dm-control (56 MB), so a tool that carries at most
# 64 MiB to the GPU machine needs them there already, or WORLDS without doom and jaco.
# STEPS overrides every world's budget; WORLDS picks from "doom jaco youbot doom-oracle".
# A dry run of the plumbing where there is no GPU:
#   DEVICE=cpu SEEDS=1 STEPS=3000 LIMIT=60 WORLDS="youbot" \
#       bash scripts/gpu_grid.sh /tmp/gpu-grid
set -uo pipefail
out=${1:?usage: bash scripts/gpu_grid.sh OUT_DIR}
mkdir -p "$out"
. "$(dirname "$0")/gpu_env.sh" gpu-grid
device=${DEVICE:-cuda}
seeds=${SEEDS:-1}
limit=${LIMIT:-420}  # seconds of training before the SIGINT; the report and copy follow
read -r -a worlds <<< "${WORLDS:-doom jaco youbot doom-oracle}"
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv; nproc; } \
    > "$out/machine.txt" 2>&1
four="--methods dreamer ta lvs lvs-off"
declare -A args=(  # one compare's arguments per world, split on spaces
    [doom]="--env doom $four --steps ${STEPS:-20000}"
    [jaco]="--env jaco $four --steps ${STEPS:-5000}"
    [youbot]="--env youbot $four --steps ${STEPS:-8000} --set env.camera=onboard"
    [doom-oracle]="--env doom --methods lvs --steps ${STEPS:-20000} --set lvs.revisit=oracle"
)
for w in "${worlds[@]}"; do
    [ -n "${args[$w]:-}" ] || { echo "gpu_grid.sh: unknown world '$w'" >&2; exit 2; }
done
start=$(date +%s)
for w in "${worlds[@]}"; do
    read -r -a a <<< "${args[$w]}"
    (
        timeout -s INT -k 60 "$limit" "$py" -m dreamer_lvs.cli compare "${a[@]}" \
            --seeds "$seeds" --jobs "$((4 * seeds))" --threads 1 --device "$device" \
            --progress-every 60 --out "$out/$w" > "$out/$w.log" 2>&1
        echo "compare rc $? after $(($(date +%s) - start)) s" >> "$out/$w.log"
    ) &
done
wait
for w in "${worlds[@]}"; do
    "$py" -m dreamer_lvs.cli report "$out/$w" > "$out/$w.report.log" 2>&1
    cp "$out/$w/report.md" "$out/report-$w.md" 2>/dev/null
    cp "$out/$w/report.json" "$out/report-$w.json" 2>/dev/null
done
echo "done after $(($(date +%s) - start)) s" > "$out/done.txt"
