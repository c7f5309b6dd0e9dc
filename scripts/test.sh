#!/usr/bin/env bash
# Every test in the project, as CI runs it: formatting, lints, the Rust test suites (with the
# official Python DynamixelSDK and odrive 0.4.12 clients as peers, and MuJoCo as an independent
# physics engine on the same URDF files), the Python wheel tests, and the
# proof that upright-core builds with neither std nor alloc. Needs only cargo and python3 (rustfmt and
# clippy ship with the toolchain); tests read measured data and golden values from ../shared.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

command -v cargo >/dev/null || { echo "cargo not found: install Rust (https://rustup.rs)" >&2; exit 1; }
[ -d ../shared ] || echo "warning: ../shared not found: tests that need golden values or measured data will fail and say so" >&2

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy (all targets, warnings are errors)"
cargo clippy --workspace --all-targets -- -D warnings

step "no Rust identifier names a robot (robots are data: robots/*.toml)"
# Issue #12: the core, drivers, log, robot and sysid crates name none; the runtime, the
# simulation and the wheel may not gain any while their remaining ones become data.
python3 scripts/robot_names.py --self-test
python3 scripts/robot_names.py

step "the wheel's dependencies: never the runtime (upright), iceoryx2, clap or serialport"
# crates/pybind links core, sim, sysid and log only; the runtime would bring its transport, CLI
# and serial ports into every `pip install` (issue #16).
forbidden="$(cargo tree -p upright-pybind -e normal --prefix none --format '{p}' |
    awk '$1 == "upright" || $1 == "clap" || $1 == "serialport" || $1 ~ /^iceoryx2/ { print $1 }' |
    sort -u)"
if [ -n "$forbidden" ]; then
    echo "upright-pybind must not depend on:" $forbidden >&2
    for crate in upright clap serialport iceoryx2; do
        if grep -qx "$crate" <<<"$forbidden"; then
            cargo tree -p upright-pybind -e normal --invert "$crate" >&2 || true
        fi
    done
    exit 1
fi

step "cargo package: each library crate packages and builds from its package alone"
# The library crates are the publishable packages under crates/ (the wheel's is publish = false,
# the runtime at the root is the application). Each package is unpacked and built on its own, so
# a crate that reads a file from outside its directory (include_str! of ../../robots) fails here;
# the build shares target/ with the tests below, which reuse its dependencies. Run before the
# tests, which may write proptest regression files into the tree. Packaged together, the crates
# resolve each other's path dependencies through cargo's local overlay instead of crates.io,
# where none is published yet.
mapfile -t library_crates < <(cargo metadata --no-deps --format-version 1 | python3 -c '
import json, os, sys
meta = json.load(sys.stdin)
crates = os.path.join(meta["workspace_root"], "crates") + os.sep
for p in meta["packages"]:
    if p["manifest_path"].startswith(crates) and p["publish"] != []:
        print(p["name"])
')
[ "${#library_crates[@]}" -ge 6 ] || { echo "expected the six library crates, found: ${library_crates[*]}" >&2; exit 1; }
CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}" cargo package --quiet "${library_crates[@]/#/-p}"
cargo metadata --no-deps --format-version 1 | python3 -c '
import json, sys, tarfile
meta = json.load(sys.stdin)
versions = {p["name"]: p["version"] for p in meta["packages"]}
package_dir = meta["target_directory"] + "/package"
for crate in sys.argv[1:]:
    stem = f"{crate}-{versions[crate]}"
    with tarfile.open(f"{package_dir}/{stem}.crate") as archive:
        names = set(archive.getnames())
    missing = [f for f in ("LICENSE-MIT", "LICENSE-APACHE", "README.md", "Cargo.toml")
               if f"{stem}/{f}" not in names]
    if missing:
        sys.exit(f"{stem}.crate lacks {missing}")
' "${library_crates[@]}"
echo "ok: ${library_crates[*]} package"

step "Python peers: the official DynamixelSDK, odrive==0.4.12 and MuJoCo (venvs under target/)"
# The driver tests run these independent clients against the emulated devices; with
# UPRIGHT_REQUIRE_PEERS set, a peer that cannot run fails the test instead of skipping it.
export UPRIGHT_DXL_VENV="${UPRIGHT_DXL_VENV:-$PWD/target/venv-dxl}"
export UPRIGHT_ODRIVE_VENV="${UPRIGHT_ODRIVE_VENV:-$PWD/target/venv-odrive}"
UPRIGHT_DXL_PYTHON="$(crates/drivers/tests/python/run.sh)"
crates/drivers/tests/python_odrive/run.sh --setup
export UPRIGHT_DXL_PYTHON UPRIGHT_ODRIVE_PYTHON="$UPRIGHT_ODRIVE_VENV/bin/python"
# MuJoCo loads the same URDF files: the simulation's eigenvalues and fall times are checked
# against it (crates/sim/tests/mujoco_comparison.rs).
export UPRIGHT_MUJOCO_VENV="${UPRIGHT_MUJOCO_VENV:-$PWD/target/venv-mujoco}"
UPRIGHT_MUJOCO_PYTHON="$(crates/sim/tests/mujoco/run.sh)"
export UPRIGHT_MUJOCO_PYTHON
# The live view's independent Foxglove WebSocket client (tests/live_view.rs) runs on `websockets`.
export UPRIGHT_LIVE_VENV="${UPRIGHT_LIVE_VENV:-$PWD/target/venv-live}"
UPRIGHT_LIVE_PYTHON="$(tests/live/run.sh)"
export UPRIGHT_LIVE_PYTHON
# The official MCAP reader and its protobuf decoder read upright's logs (tests/log_python.rs).
export UPRIGHT_LOG_VENV="${UPRIGHT_LOG_VENV:-$PWD/target/venv-log}"
UPRIGHT_LOG_PYTHON="$(tests/log_python/run.sh)"
export UPRIGHT_LOG_PYTHON
# The official Zenoh Python API subscribes to the telemetry (tests/transport_zenoh_python.rs).
export UPRIGHT_ZENOH_VENV="${UPRIGHT_ZENOH_VENV:-$PWD/target/venv-zenoh}"
UPRIGHT_ZENOH_PYTHON="$(tests/transport_zenoh_python/run.sh)"
export UPRIGHT_ZENOH_PYTHON
export UPRIGHT_REQUIRE_PEERS=1

step "cargo test (workspace)"
cargo test --workspace

step "Python: build the upright wheel, install it in a venv, run pytest"
crates/pybind/test.sh

step "upright-core without std and without alloc (no_std staticlib, no global allocator)"
(cd ci/nostd-check && cargo build --release --quiet)
echo "ok: upright-core links into a #![no_std] static library with no allocator"
