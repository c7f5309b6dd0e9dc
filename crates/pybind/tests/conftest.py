"""Shared fixtures: the golden reference values and the Doggo model.

The reference file lives outside the repository, in ``<repo>/../shared/reference`` (see
DESIGN.md, "Where to look things up"); ``UPRIGHT_SHARED`` may point at another ``shared`` folder.
Tests that need it fail with a clear message when it is absent: they are not skipped.
"""

import json
import os
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[3]
SHARED = Path(os.environ.get("UPRIGHT_SHARED", REPO.parent / "shared"))
REFERENCE = SHARED / "reference" / "control-reference.json"

# Stanford Doggo, as printed in robots.md (state [th1 th2 phi dth1 dth2 dphi]).
DOGGO_A = np.array(
    [
        [0, 0, 0, 1, 0, 0],
        [0, 0, 0, 0, 1, 0],
        [0, 0, 0, 0, 0, 1],
        [125, 125, -33, 0, 0, 0],
        [125, 125, -33, 0, 0, 0],
        [64, 64, 0, 0, 0, 0],
    ],
    dtype=float,
)
DOGGO_B = np.array([[0, 0], [0, 0], [0, 0], [41, 39], [39, 41], [22, 22]], dtype=float)
DOGGO_Q = np.diag([1000.0, 1, 1, 1, 1, 1])
DOGGO_R = np.diag([100.0, 100.0])
# The Kalman filter's per-step covariances (control-reference.md, section c).
DOGGO_QT = np.diag([1e-5, 1e-5, 1e-5, 1e-4, 1e-4, 1e-4])
DOGGO_RT = np.diag([0.0016, 0.001, 0.001, 0.01, 0.01])


@pytest.fixture(scope="session")
def reference():
    if not REFERENCE.is_file():
        pytest.fail(
            f"golden reference values not found at {REFERENCE}: these tests need the shared/ "
            "folder beside the repository (or UPRIGHT_SHARED=/path/to/shared)",
            pytrace=False,
        )
    with REFERENCE.open() as f:
        return json.load(f)


def hp(rows):
    """A matrix (or vector) of high-precision decimal strings as float64."""
    return np.array(rows, dtype=object).astype(float)


def rel_err(x, y):
    """Relative Frobenius error of ``x`` against the reference ``y``."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    return float(np.linalg.norm(x - y) / np.linalg.norm(y))


def upright_binary():
    """The root `upright` binary: $UPRIGHT_BIN, else target/release, else target/debug (which
    `cargo test --workspace` builds before these tests in scripts/test.sh). Skips when none is
    built, unless $UPRIGHT_REQUIRE_PEERS is set (as scripts/test.sh does): then it fails."""
    import pytest

    candidates = [Path(os.environ["UPRIGHT_BIN"])] if os.environ.get("UPRIGHT_BIN") else []
    candidates += [REPO / "target" / profile / "upright" for profile in ("release", "debug")]
    for binary in candidates:
        if binary.is_file():
            return binary
    message = f"no upright binary at {', '.join(map(str, candidates))}"
    if os.environ.get("UPRIGHT_REQUIRE_PEERS"):
        pytest.fail(message)
    pytest.skip(message)


@pytest.fixture
def sigint_raises():
    """SIGINT raises KeyboardInterrupt for the test, whatever the process inherited: a shell's
    background job starts with SIGINT ignored, and Python then leaves it ignored, so a test
    that sends itself SIGINT would see nothing happen."""
    import signal

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)
