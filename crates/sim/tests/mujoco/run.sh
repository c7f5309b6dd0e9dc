#!/usr/bin/env bash
# Creates the virtual environment with MuJoCo (PyPI mujoco) that the Rust test
# `mujoco_comparison` and scripts/bench_sim_vs_mujoco.sh use as an independent physics engine
# on the same URDF files. Idempotent.
#
#   crates/sim/tests/mujoco/run.sh          # set up the venv, print its python
#   crates/sim/tests/mujoco/run.sh --test   # and run the Rust test that compares with it
#
# The venv is $UPRIGHT_MUJOCO_VENV (default target/venv-mujoco); the Rust side looks there too.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$here/../../../.."
venv="${UPRIGHT_MUJOCO_VENV:-$root/target/venv-mujoco}"

if ! "$venv/bin/python" -c "import mujoco, numpy" 2>/dev/null; then
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "mujoco==3.3.7"
fi
"$venv/bin/python" -c "import mujoco, numpy" >&2
echo "$(cd "$venv" && pwd)/bin/python"

if [[ "${1:-}" == "--test" ]]; then
    cd "$root"
    UPRIGHT_MUJOCO_PYTHON="$venv/bin/python" cargo test -p upright-sim \
        --test mujoco_comparison -- --nocapture
fi
