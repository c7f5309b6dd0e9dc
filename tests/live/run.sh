#!/usr/bin/env bash
# Creates the virtual environment with the `websockets` package (PyPI) that the Rust test
# `live_view` uses for its independent Foxglove WebSocket client (tests/live/foxglove_client.py).
# Idempotent; prints the venv's python.
#
# The venv is $UPRIGHT_LIVE_VENV (default target/venv-live); the Rust side looks there too.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="${UPRIGHT_LIVE_VENV:-$here/../../target/venv-live}"

if ! "$venv/bin/python" -c "import websockets" 2>/dev/null; then
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "websockets==15.0.1"
fi
"$venv/bin/python" -c "import websockets" >&2
echo "$venv/bin/python"
