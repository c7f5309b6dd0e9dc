#!/usr/bin/env bash
# upright's simulation against MuJoCo on the same URDF files, in one run: the median time per
# 1 ms step of the `physics` criterion bench (crates/sim/benches/physics.rs: one control period,
# physics plus sensors and effects) beside MuJoCo's mj_step on the same scenes
# (crates/sim/benches/mujoco_step.py). The machine is shared and noisy: compare figures from one
# run. Sets up the MuJoCo venv (crates/sim/tests/mujoco/run.sh) if it is missing.
#
#   scripts/bench_sim_vs_mujoco.sh
set -euo pipefail
cd "$(dirname "$0")/.."

python="$(crates/sim/tests/mujoco/run.sh)"
echo "load average at the start: $(cut -d' ' -f1-3 /proc/loadavg)"

cargo bench -p upright-sim --bench physics
mujoco="$("$python" crates/sim/benches/mujoco_step.py robots)"
echo "load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)"

# `median_us full_id` lines of the criterion run, and `name value` lines of MuJoCo's.
upright_median() { scripts/criterion_medians.py "physics/$1" | awk '{print $1}'; }
mujoco_figure() { awk -v k="$1" '$1 == k {print $2}' <<<"$mujoco"; }

printf '\n%s\n\n' "$(head -1 <<<"$mujoco")"
echo "| robot | upright (criterion median) | MuJoCo mj_step, nstep batches | MuJoCo mj_step, one call per step from Python |"
echo "|---|---:|---:|---:|"
for robot in bbot doggo reaction_wheel cartpole; do
    printf '| %s | %s µs | %s µs | %s µs |\n' "$robot" "$(upright_median "${robot}_step_1ms")" \
        "$(mujoco_figure "$robot.mj_step_nstep")" "$(mujoco_figure "$robot.mj_step_python")"
done
