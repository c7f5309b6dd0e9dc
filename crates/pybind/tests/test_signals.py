"""Ctrl-C interrupts long calls: SIGINT raises KeyboardInterrupt from inside the call.

Each call is made long by its size (seconds to tens of seconds of work); a helper thread sends
SIGINT to the main thread once the call has started. No test reads a clock: a call that ignored
the signal would run to its end and return (or raise its own error), and the test would fail.
"""

import signal
import threading

import numpy as np
import pytest

import upright


def interrupted(call, after=0.1):
    """Runs ``call()`` with SIGINT sent to this thread ``after`` seconds into it."""
    started = threading.Event()

    def send():
        started.wait()
        threading.Event().wait(after)
        signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)

    sender = threading.Thread(target=send, daemon=True)
    sender.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            started.set()
            call()
    finally:
        sender.join()


def random_problem(n, m, seed=7):
    """A random continuous (A, B) with Q = I, R = I: the CARE's starting-gain search fails on
    it after seconds of work at 100 states (it is nearly uncontrollable in double precision)."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (n, n)), rng.uniform(-1, 1, (n, m)), np.eye(n), np.eye(m)


def first_order(n):
    """A first-order plant behind a deadband, ``n`` samples."""
    k = np.arange(n)
    u = ((k // 7 * 7919) % 200) / 100.0 - 1.0
    drive = np.where(np.abs(u) <= 0.2, 0.0, u - 0.2 * np.sign(u))
    y = np.zeros(n)
    noise = 0.01 * ((k * 37 % 11) - 5) / 5
    for i in range(1, n):
        y[i] = 0.8 * y[i - 1] + drive[i - 1] + noise[i]
    return u, y


def test_ctrl_c_interrupts_a_large_continuous_lqr():
    # Used to run to its end (minutes at 200 states) with Ctrl-C ignored.
    A, B, Q, R = random_problem(100, 1)
    interrupted(lambda: upright.lqr(A, B, Q, R))


def test_ctrl_c_interrupts_the_same_problem_through_care_and_check_gain():
    A, B, Q, R = random_problem(100, 1)
    interrupted(lambda: upright.care(A, B, Q, R))
    interrupted(lambda: upright.check_gain(A, B, np.zeros((1, 100)), Q, R))


def test_ctrl_c_interrupts_a_long_identification():
    # 300,000 samples take tens of seconds; it used to go on 20 s after SIGINT (1e6 samples).
    u, y = first_order(300_000)
    interrupted(lambda: upright.sysid.identify(u, y, dt=0.001), after=0.3)


def test_calls_after_an_interrupt_still_work():
    A, B, Q, R = random_problem(100, 1)
    interrupted(lambda: upright.lqr(A, B, Q, R))
    K, S, E = upright.dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    assert abs(K[0, 0] - 0.6180339887498949) < 1e-12
    u, y = first_order(2000)
    assert upright.sysid.identify(u, y, dt=0.01).samples == 2000


def test_problems_over_the_size_limit_are_refused_at_once():
    # dlqr on 2000 states ran for minutes and ignored Ctrl-C; now it is a ValueError up front.
    n = 2000
    A = np.eye(n) * 0.5
    with pytest.raises(ValueError, match="2000 states .* at most 100 states"):
        upright.dlqr(A, np.ones((n, 1)), np.eye(n), np.eye(1))
    with pytest.raises(ValueError, match="at most 100"):
        upright.kalman_gain(np.eye(101), np.ones((1, 101)), np.eye(101), np.eye(1))
