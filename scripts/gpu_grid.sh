#!/usr/bin/env bash
# Table IV's pixel columns on one NVIDIA H100 or H200 and 16 cores, in at most 9 minutes:
# `compare` of Dreamer, TA, LVS and LVS revisit=off on ViZDoom, Jaco and youBot with the
# world presets, SEEDS seeds each (default 1: 12 runs), all as parallel processes on the one
# GPU (one CPU thread each). At the deadline the runs get SIGINT: each checkpoints and
# stops, so the same command on the same OUT_DIR resumes them. Then `report` writes
# report.md, report.json and the figures of whatever has run (finished runs with their
# final evaluation of 100 greedy episodes; the others by their last evaluations).
# Usage, from the repository root:  bash scripts/gpu_grid.sh OUT_DIR
# Python: $PYTHON (default python3) with torch for CUDA and the project's dependencies;
# wheels in .whl/ (scripts/gpu_wheels.sh) are installed first where there is no network:
# about 130 MB with vizdoom (39 MB) and dm-control (56 MB), so a tool that carries at most
# 64 MiB to the GPU machine needs them there already, or WORLDS without doom and jaco.
# A dry run of the plumbing where there is no GPU:
#   DEVICE=cpu SEEDS=1 STEPS=1200 LIMIT=75 JOBS=2 WORLDS="jaco youbot" \
#       bash scripts/gpu_grid.sh /tmp/gpu-grid
set -uo pipefail
out=${1:?usage: bash scripts/gpu_grid.sh OUT_DIR}
mkdir -p "$out"
. "$(dirname "$0")/gpu_env.sh" gpu-grid
device=${DEVICE:-cuda}
seeds=${SEEDS:-1}
limit=${LIMIT:-420}  # seconds of training before the SIGINT; the report and copy follow
jobs=${JOBS:-12}
read -r -a worlds <<< "${WORLDS:-doom jaco youbot}"
steps=()
[ -n "${STEPS:-}" ] && steps=(--steps "$STEPS")  # default: each world preset's budget
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv; nproc; } \
    > "$out/machine.txt" 2>&1
start=$(date +%s)
timeout -s INT -k 60 "$limit" "$py" -m dreamer_lvs.cli compare \
    --env "${worlds[@]}" --methods dreamer ta lvs lvs-off --seeds "$seeds" "${steps[@]}" \
    --jobs "$jobs" --threads 1 --device "$device" --progress-every 60 --out "$out/grid" \
    > "$out/compare.log" 2>&1
echo "compare rc $? after $(($(date +%s) - start)) s" >> "$out/compare.log"
"$py" -m dreamer_lvs.cli report "$out/grid" > "$out/report.log" 2>&1
cp "$out/grid/report.md" "$out/grid/report.json" "$out" 2>/dev/null
echo "done after $(($(date +%s) - start)) s" >> "$out/compare.log"
