#!/usr/bin/env bash
# The live view's cost to the loop (issue #17): Bbot at 1 kHz in real time, 10 s, with no live
# view, with --live and one reading client, and with --live and one stalled client (subscribes,
# never reads); then lockstep cycles/s without and with a reading client. Prints the summary's
# period error / cycles and live lines. Clients: tests/live/foxglove_client.py (websockets).
#
#   scripts/bench_live.sh            # after: cargo build --release --bin upright
set -euo pipefail
cd "$(dirname "$0")/.."
bin=target/release/upright
python="$(tests/live/run.sh)"
logs="$(mktemp -d)"
trap 'rm -rf "$logs"' EXIT

# run NAME CLIENT(none|read|stall) ARGS...: one run, its figures
run() {
    local name=$1 client=$2
    shift 2
    if [[ $client == none ]]; then
        "$bin" run --robot robots/bbot.toml --log "$logs" "$@" >"$logs/$name.out" 2>/dev/null
    else
        "$bin" run --robot robots/bbot.toml --log "$logs" --live 127.0.0.1:0 --live-wait 1 \
            "$@" >"$logs/$name.out" 2>"$logs/$name.err" &
        local pid=$!
        until grep -q "live view on" "$logs/$name.err" 2>/dev/null; do sleep 0.05; done
        local port
        port="$(grep -o 'ws://127.0.0.1:[0-9]*' "$logs/$name.err" | cut -d: -f3)"
        "$python" tests/live/foxglove_client.py "$client" "$port" >/dev/null &
        local cpid=$!
        wait "$pid"
        kill "$cpid" 2>/dev/null || true
        wait "$cpid" 2>/dev/null || true
    fi
    echo "== $name"
    grep -E "cycles  |compute per|period error|live  " "$logs/$name.out"
}

run "real time, no live view" none --pace realtime
run "real time, live view, reading client" read --pace realtime
run "real time, live view, stalled client" stall --pace realtime
run "lockstep, no live view" none
run "lockstep, live view, no client" none --live 127.0.0.1:0
run "lockstep, live view, reading client" read --live-backlog 10000
run "lockstep, live view, stalled client" stall
