#!/usr/bin/env bash
# Every benchmark recorded in BENCHMARKS.md, in one run, each log kept under target/bench-logs/.
# The machine is shared and noisy: read medians and ratios, and compare figures from one run.
#
#   scripts/bench.sh            # all of them
#   scripts/bench.sh core sim   # a subset: core, python, sim, mujoco (sim beside MuJoCo),
#                               # dynamixel, odrive, sysid, transport, realtime (three 60 s
#                               # runs at 1 kHz)
set -euo pipefail
cd "$(dirname "$0")/.."
logs=target/bench-logs
mkdir -p "$logs"
which=("$@")
[ ${#which[@]} -eq 0 ] && which=(core python sim mujoco dynamixel odrive sysid transport realtime)

run() { # name, command...
    local name=$1; shift
    printf '\n==> %s: %s\n' "$name" "$*"
    "$@" 2>&1 | tee "$logs/$name.log"
}

for w in "${which[@]}"; do
    case $w in
        core) run core cargo bench -p upright-core --bench core ;;
        python)
            crates/pybind/test.sh -q >/dev/null # builds and installs the release wheel
            run python target/pybind-venv/bin/python crates/pybind/bench_dlqr.py ;;
        sim) run sim cargo bench -p upright-sim --bench physics ;;
        mujoco) run mujoco scripts/bench_sim_vs_mujoco.sh ;;
        dynamixel)
            UPRIGHT_DXL_PYTHON="$(UPRIGHT_DXL_VENV=$PWD/target/venv-dxl crates/drivers/tests/python/run.sh)" \
                run dynamixel cargo bench -p upright-drivers --bench dynamixel_cycle ;;
        odrive)
            UPRIGHT_ODRIVE_VENV=$PWD/target/venv-odrive crates/drivers/tests/python_odrive/run.sh --setup
            UPRIGHT_ODRIVE_PYTHON=$PWD/target/venv-odrive/bin/python \
                run odrive cargo bench -p upright-drivers --bench odrive_cycle ;;
        sysid) run sysid cargo bench -p upright-sysid --bench identify ;;
        transport) run transport cargo bench --bench transport_roundtrip ;;
        realtime)
            cargo build --release --quiet --bin upright
            run realtime-normal target/release/upright run --robot robots/bbot.toml \
                --pace realtime --duration 60 --log "$logs/runs"
            run realtime-awake target/release/upright run --robot robots/bbot.toml \
                --pace realtime --duration 60 --cpus-awake --log "$logs/runs"
            run realtime-fifo target/release/upright run --robot robots/bbot.toml \
                --pace realtime --duration 60 --rt --cpu 1 --log "$logs/runs" ;;
        *) echo "unknown benchmark set: $w" >&2; exit 2 ;;
    esac
done
