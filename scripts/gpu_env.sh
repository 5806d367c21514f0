# Sourced by scripts/gpu_check.sh and scripts/gpu_grid.sh with their name as $1: sets $py
# ($PYTHON, default python3), the headless environment, a HOME of their own, and installs
# the wheels in .whl/ (scripts/gpu_wheels.sh), where there are any, into a folder on
# PYTHONPATH ahead of the checkout.
py=${PYTHON:-python3}
export PYTHONUNBUFFERED=1 MUJOCO_GL=egl MPLBACKEND=Agg HOME="${TMPDIR:-/tmp}/$1-home"
mkdir -p "$HOME"
site="${TMPDIR:-/tmp}/$1-site"
if compgen -G ".whl/*.whl" > /dev/null; then
    "$py" -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade \
        --target "$site" .whl/*.whl
    export PYTHONPATH="$site:$PWD"
else
    export PYTHONPATH="$PWD"
fi
