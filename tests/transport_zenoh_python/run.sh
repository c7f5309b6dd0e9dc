#!/usr/bin/env bash
# Creates the virtual environment with the official Zenoh Python API (PyPI: eclipse-zenoh, the
# same release as the Rust `zenoh` crate upright links) that the Rust test
# `transport_zenoh_python` uses as an independent telemetry subscriber
# (tests/transport_zenoh_python/subscribe.py). Idempotent; prints the venv's python.
#
# The venv is $UPRIGHT_ZENOH_VENV (default target/venv-zenoh); the Rust side looks there too.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="${UPRIGHT_ZENOH_VENV:-$here/../../target/venv-zenoh}"

if ! "$venv/bin/python" -c "import zenoh" 2>/dev/null; then
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "eclipse-zenoh==1.10.2"
fi
"$venv/bin/python" -c "import zenoh" >&2
echo "$venv/bin/python"
