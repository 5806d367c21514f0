#!/usr/bin/env bash
# Fetch, into .whl/, the wheels that scripts/gpu_check.sh and scripts/gpu_grid.sh need on a
# GPU machine with no network whose Python (3.12) already holds torch, numpy, scipy, einops,
# opencv, pyyaml, tqdm, tensorboard, requests and pytest: the worlds' gymnasium, mujoco,
# vizdoom and dm-control (the Jaco model), and their needs.
# Usage (from the repository root, on a machine with network): bash scripts/gpu_wheels.sh
set -euo pipefail
grep -qx '/.whl/' .git/info/exclude 2>/dev/null || echo '/.whl/' >> .git/info/exclude
platforms=()
for n in 17 27 28 31 34 35; do platforms+=(--platform "manylinux_2_${n}_x86_64"); done
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 \
    --implementation cp "${platforms[@]}" --platform manylinux2014_x86_64 -d .whl \
    "gymnasium==1.4.0" "farama-notifications==0.0.6" "mujoco==4.2.0" "mujoco-core==4.2.0" \
    "glfw==2.11.1" "pyopengl==4.0.0" "vizdoom==1.3.2" "pygame-ce==2.5.8" \
    "dm-control==1.0.54" "dm-env==2.0" "dm-tree==0.1.10" "labmaze==1.0.6" "lxml==6.2.1" \
    "absl-py==2.5.1" "protobuf==7.37.1" "pyparsing==3.3.4" "attrs==26.1.0" "wrapt==2.5.2"
ls -l .whl
