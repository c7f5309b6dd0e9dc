#!/usr/bin/env bash
# Builds the `upright` wheel, installs it into a private virtualenv and runs the Python tests.
#
# Needs only cargo and python3 (with venv/ensurepip). Everything else (maturin, numpy, scipy,
# python-control, mpmath, pytest, the official mcap reader with zstandard, pandas, osqp, gymnasium, mypy, ray) is pip-installed into the virtualenv, which is created once
# and then reused: $PYBIND_VENV, default <repo>/target/pybind-venv (gitignored).
# The Rust build uses its own target dir, $PYBIND_TARGET_DIR (default <repo>/target/pybind), so
# it does not rebuild pyo3 back and forth with plain `cargo test` (maturin builds pyo3 as an
# extension module, cargo as an embedding).
#
# Usage: crates/pybind/test.sh [pytest args...]       e.g.  crates/pybind/test.sh -k golden
# Env:   PYBIND_PROFILE=release|debug (default release: the wheel the benchmark measures)
# Exits non-zero on any failure, including pytest collecting no tests (its exit code 5).
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/../.." && pwd)"
VENV="${PYBIND_VENV:-$REPO/target/pybind-venv}"
TARGET_DIR="${PYBIND_TARGET_DIR:-$REPO/target/pybind}"
PROFILE="${PYBIND_PROFILE:-release}"
WHEELS="$TARGET_DIR/wheels"
REQUIREMENTS=("maturin>=1.9.4,<2" "numpy>=1.21" "scipy>=1.10" "control>=0.10" "mpmath>=1.3" "pytest>=7" "mcap>=1.1" "zstandard>=0.21" "pandas>=1.5" "osqp>=0.6.3" "gymnasium>=1.0" "mypy>=1.18" "ray>=2.9")

step() { printf '\n==> %s\n' "$*"; }

command -v cargo >/dev/null || { echo "cargo not found: install Rust (https://rustup.rs)" >&2; exit 1; }
command -v python3 >/dev/null || { echo "python3 not found" >&2; exit 1; }

if [ ! -x "$VENV/bin/python" ]; then
    step "creating virtualenv $VENV"
    python3 -m venv "$VENV" || {
        echo "python3 -m venv failed: install the venv module (Debian: apt-get install python3-venv)" >&2
        exit 1
    }
fi
PY="$VENV/bin/python"

# Install the tools once; reinstall only when the requirement list changes.
STAMP="$VENV/.upright-requirements"
WANT="$(printf '%s\n' "${REQUIREMENTS[@]}")"
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$WANT" ]; then
    step "installing build and test requirements into $VENV"
    "$PY" -m pip install --quiet --upgrade pip
    "$PY" -m pip install --quiet "${REQUIREMENTS[@]}"
    printf '%s' "$WANT" >"$STAMP"
fi

step "building the wheel ($PROFILE)"
rm -rf "$WHEELS"
BUILD_FLAGS=()
[ "$PROFILE" = release ] && BUILD_FLAGS+=(--release)
# maturin must see the virtualenv's interpreter; the wheel is abi3 (CPython >= 3.9).
CARGO_TARGET_DIR="$TARGET_DIR" VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH" \
    "$VENV/bin/maturin" build "${BUILD_FLAGS[@]+"${BUILD_FLAGS[@]}"}" \
    --manifest-path "$HERE/Cargo.toml" --interpreter "$PY" --out "$WHEELS"

step "installing the wheel"
shopt -s nullglob
built=("$WHEELS"/upright-*.whl)
shopt -u nullglob
[ "${#built[@]}" -eq 1 ] || { echo "expected one wheel in $WHEELS, found ${#built[@]}" >&2; exit 1; }
"$PY" -m pip install --quiet --force-reinstall --no-deps "${built[0]}"

step "pytest crates/pybind/tests"
# UPRIGHT_WHEEL: the wheel file itself, whose METADATA tests/test_metadata.py reads.
# Run from outside the source tree so that `import upright` is the installed wheel.
set +e
(cd "$TARGET_DIR" && UPRIGHT_WHEEL="${built[0]}" "$PY" -m pytest "$HERE/tests" -q -p no:cacheprovider "$@")
status=$?
set -e
if [ "$status" -eq 5 ]; then
    echo "pytest collected no tests: failing" >&2
    exit 1
fi
exit "$status"
