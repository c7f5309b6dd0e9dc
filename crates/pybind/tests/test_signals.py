"""Long calls are bounded before they start.

Ctrl-C inside a long call is handled by the solvers' cancel hook, which polls Python's signal
handlers every 10 ms; that hook is tested deterministically in Rust (crates/core/tests/
riccati_limits.rs, crates/sysid/tests/cancellation.rs: a flag raised before the call, a hook that
says stop on its 5th call). A Python test that sends SIGINT from a thread "during" a call depends
on how long the call takes on the machine, so it is not kept here: on a release wheel under load
the call ended before the signal came (seen in CI).
"""

import numpy as np
import pytest

import upright


def test_problems_over_the_size_limit_are_refused_at_once():
    # dlqr on 2000 states ran for minutes and ignored Ctrl-C; now it is a ValueError up front.
    n = 2000
    A = np.eye(n) * 0.5
    with pytest.raises(ValueError, match="2000 states .* at most 100 states"):
        upright.dlqr(A, np.ones((n, 1)), np.eye(n), np.eye(1))
    with pytest.raises(ValueError, match="at most 100"):
        upright.kalman_gain(np.eye(101), np.ones((1, 101)), np.eye(101), np.eye(1))
