"""The stubs match the module: ``mypy.stubtest upright`` with the allowlist reports nothing
(crates/pybind/stubtest-allowlist.txt holds only what pyo3 and stub-only types cannot express)."""

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mypy")

ALLOWLIST = Path(__file__).resolve().parents[1] / "stubtest-allowlist.txt"
# The MPC area's stubs are checked by that area (crates/pybind/src/mpc.rs), not here.
OTHER_AREAS = ("upright._upright.Mpc", "upright._upright.mpc_solve")


def test_stubtest_reports_no_differences(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "upright", "--allowlist", str(ALLOWLIST), "--mypy-config-file", ""],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    errors = [
        line
        for line in out.stdout.splitlines()
        if line.startswith("error: ") and not line[len("error: ") :].startswith(OTHER_AREAS)
    ]
    assert errors == [], out.stdout[-4000:] + out.stderr[-2000:]
    assert "not checking stubs" not in out.stdout, out.stdout
