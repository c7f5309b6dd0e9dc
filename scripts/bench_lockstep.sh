#!/usr/bin/env bash
# Lockstep cycles per second of `upright run` for every robot, end to end (the release CLI: the
# simulation, the controller, the safety layer and the MCAP log), in one process and over
# iceoryx2 shared memory (two processes), in one run so the figures compare. Each robot runs
# 10 s of simulated time at its own loop rate, three times per transport; the table gives the
# median and the range.
#
#   scripts/bench_lockstep.sh [REPEATS]
set -euo pipefail
cd "$(dirname "$0")/.."
repeats="${1:-3}"
cargo build --release --quiet
exe=target/release/upright
logs="$(mktemp -d)"
trap 'rm -rf "$logs"' EXIT
echo "load average at the start: $(cut -d' ' -f1-3 /proc/loadavg)"

# Cycles per second from a run's summary (one process: "(N cycles/s, lockstep)"; the hardware
# node of a two-process run: "(N cycles/s)").
rate() { grep -oE '\(([0-9]+) cycles/s' | grep -oE '[0-9]+' | head -1; }
stats() { sort -n | awk '{a[NR]=$1} END {printf "%d (%d–%d)", a[int((NR+1)/2)], a[1], a[NR]}'; }

echo "| robot | loop rate | one process, cycles/s | shared memory, cycles/s |"
echo "|---|---:|---:|---:|"
for robot in bbot doggo reaction_wheel cartpole; do
    file="robots/$robot.toml"
    hz="$(awk -F'= *' '/^rate_hz/ {print $2+0; exit}' "$file")"
    inproc="$(for _ in $(seq "$repeats"); do "$exe" run --robot "$file" --log "$logs" | rate; done | stats)"
    shm="$(for _ in $(seq "$repeats"); do "$exe" run --robot "$file" --transport shm --log "$logs" | rate; done | stats)"
    echo "| $robot | $hz Hz | $inproc | $shm |"
done
echo "load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
