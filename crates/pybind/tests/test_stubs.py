"""The stubs match the module: ``mypy.stubtest upright`` with the allowlist reports nothing
(crates/pybind/stubtest-allowlist.txt holds only what pyo3 and stub-only types cannot express)."""

import subprocess
import sys
from pathlib import Path

import mypy.stubtest  # noqa: F401  (in test.sh's requirements: a missing mypy fails, never skips)

ALLOWLIST = Path(__file__).resolve().parents[1] / "stubtest-allowlist.txt"


def test_stubtest_reports_no_differences(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "upright", "--allowlist", str(ALLOWLIST), "--mypy-config-file", ""],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    # Every module, the MPC's included: nothing outside the allowlist differs.
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
    assert "Success: no issues found" in out.stdout, out.stdout[-4000:]
    assert "not checking stubs" not in out.stdout, out.stdout
