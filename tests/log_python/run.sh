#!/usr/bin/env bash
# Creates the virtual environment with the official MCAP reader and its protobuf decoder (PyPI:
# mcap, mcap-protobuf-support, protobuf, zstandard) that the Rust test `log_python` uses to read
# upright's protobuf logs independently (tests/log_python/decode_log.py). Idempotent; prints the
# venv's python.
#
# The venv is $UPRIGHT_LOG_VENV (default target/venv-log); the Rust side looks there too.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="${UPRIGHT_LOG_VENV:-$here/../../target/venv-log}"
check="import mcap.reader, mcap_protobuf.decoder, google.protobuf, zstandard"

if ! "$venv/bin/python" -c "$check" 2>/dev/null; then
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
        "mcap==1.6.0" "mcap-protobuf-support==0.6.0" "protobuf==7.37.1" "zstandard==0.26.0"
fi
"$venv/bin/python" -c "$check" >&2
echo "$venv/bin/python"
