#!/usr/bin/env bash
# Lockstep cycles per second of the simulated Bbot split over two processes, over iceoryx2
# shared memory and over Zenoh (TCP on the loopback interface), in one run so the figures
# compare: `upright run --transport shm|zenoh`, 10 s of simulated time at 1 kHz (10,000
# cycles: simulation, controller, safety layer, MCAP log and, over Zenoh, the telemetry at its
# default decimation), the transports alternated REPEATS times; the table gives the median and
# the range.
#
#   scripts/bench_zenoh.sh [REPEATS]
set -euo pipefail
cd "$(dirname "$0")/.."
repeats="${1:-5}"
cargo build --release --quiet --bin upright
exe="${CARGO_TARGET_DIR:-target}/release/upright"
logs="$(mktemp -d)"
trap 'rm -rf "$logs"' EXIT
echo "load average at the start: $(cut -d' ' -f1-3 /proc/loadavg)"

# The hardware node's summary: "(N cycles/s)".
rate() { grep -oE '\(([0-9]+) cycles/s' | grep -oE '[0-9]+' | head -1; }
stats() { sort -n | awk '{a[NR]=$1} END {printf "%d (%d–%d)", a[int((NR+1)/2)], a[1], a[NR]}'; }

shm=() zenoh=()
for _ in $(seq "$repeats"); do
    shm+=("$("$exe" run --robot robots/bbot.toml --transport shm --duration 10 --log "$logs" | rate)")
    zenoh+=("$("$exe" run --robot robots/bbot.toml --transport zenoh --duration 10 --log "$logs" | rate)")
done
echo "| Bbot, lockstep, 10,000 cycles | cycles/s, median (range of $repeats) |"
echo "|---|---:|"
echo "| iceoryx2 shared memory | $(printf '%s\n' "${shm[@]}" | stats) |"
echo "| Zenoh, TCP on 127.0.0.1 | $(printf '%s\n' "${zenoh[@]}" | stats) |"
echo "load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
