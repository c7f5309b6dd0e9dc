"""Bad input gives clear exceptions, never a crash: shapes, NaN, dtypes, ill-posed problems."""

import numpy as np
import pytest

import upright

I2 = np.eye(2)
A2 = [[1.0, 1.0], [0.0, 1.0]]
B2 = [[0.0], [1.0]]


def test_lists_and_integer_arrays_are_converted():
    ref = upright.dlqr(np.array(A2), np.array(B2), I2, np.eye(1))
    for args in (
        (A2, B2, [[1, 0], [0, 1]], [[1]]),  # nested lists, ints
        (np.array([[1, 1], [0, 1]]), np.array([[0], [1]]), np.eye(2, dtype=int), np.array([[1]], dtype=np.int32)),
        (np.array(A2, dtype=np.float32), B2, I2.astype(np.uint8), 1),  # float32, uint8, scalar R
        (np.asfortranarray(A2), np.array(B2)[:, :], I2[::1, ::1], [[True]]),  # layouts, bool
    ):
        K, S, E = upright.dlqr(*args)
        assert K.dtype == np.float64 and S.dtype == np.float64 and E.dtype == np.complex128
        assert np.array_equal(K, ref[0]) and np.array_equal(S, ref[1])


def test_non_contiguous_views_are_read_correctly():
    big = np.arange(36, dtype=float).reshape(6, 6)
    A = big[::2, ::2] / 40  # strided view
    Ad, _ = upright.c2d(A, np.ones((3, 1)), 0.1, method="euler")
    assert np.allclose(Ad, np.eye(3) + 0.1 * A)


def test_scalars_are_1x1():
    K, S, E = upright.dlqr(1, 1, 1, 1)
    assert K.shape == (1, 1) and S.shape == (1, 1) and E.shape == (1,)


@pytest.mark.parametrize(
    "args,pattern",
    [
        ((np.eye(2), [[1.0]], I2, [[1.0]]), r"B has shape \(1, 1\), expected \(2, 1\)"),
        ((np.ones((2, 3)), np.ones((2, 1)), I2, [[1.0]]), r"A must be square, got shape \(2, 3\)"),
        ((A2, B2, np.ones((2, 3)), [[1.0]]), r"Q has shape \(2, 3\), expected \(2, 2\)"),
        ((A2, B2, np.eye(3), [[1.0]]), r"Q has shape \(3, 3\), expected \(2, 2\)"),
        ((A2, B2, I2, np.eye(2)), r"R has shape \(2, 2\), expected \(1, 1\)"),
        (([1.0, 2.0], B2, I2, [[1.0]]), r"A must be a 2-D array, got shape \(2,\)"),
        ((np.ones((2, 2, 2)), B2, I2, [[1.0]]), r"A must be a 2-D array, got shape \(2, 2, 2\)"),
        ((np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((0, 0)), [[1.0]]), r"A is empty"),
        ((A2, np.zeros((2, 0)), I2, np.zeros((0, 0))), r"B has no columns"),
    ],
)
def test_shape_errors_name_the_shapes(args, pattern):
    for fn in (upright.dlqr, upright.lqr, upright.dare, upright.care):
        with pytest.raises(ValueError, match=pattern):
            fn(*args)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_entries_are_value_errors(bad):
    for i, name in enumerate("ABQR"):
        args = [np.array(A2), np.array(B2), I2.copy(), np.eye(1)]
        args[i] = args[i].copy()
        args[i][0, 0] = bad
        with pytest.raises(ValueError, match=rf"{name}\[0, 0\] is not finite"):
            upright.dlqr(*args)
    with pytest.raises(ValueError, match="sample time"):
        upright.c2d(A2, B2, bad)
    with pytest.raises(ValueError, match=r"K\[0, 1\] is not finite"):
        upright.check_gain(A2, B2, [[1.0, bad]])


def test_non_numeric_data_is_a_type_error():
    with pytest.raises(TypeError, match="complex128"):
        upright.dlqr([[1j]], 1, 1, 1)
    with pytest.raises(TypeError, match="real numbers"):
        upright.dlqr([["a"]], 1, 1, 1)
    with pytest.raises(TypeError, match="real numbers"):
        upright.dlqr(np.array([[None]], dtype=object), 1, 1, 1)


def test_ragged_lists_are_value_errors():
    with pytest.raises(ValueError, match="A: cannot be read as an array"):
        upright.dlqr([[1.0, 2.0], [3.0]], B2, I2, [[1.0]])


def test_asymmetric_weights_are_value_errors():
    with pytest.raises(ValueError, match="Q is not symmetric"):
        upright.dlqr(A2, B2, [[1.0, 0.5], [0.0, 1.0]], [[1.0]])
    with pytest.raises(ValueError, match="R is not symmetric"):
        upright.dlqr(A2, [[0.0, 1.0], [1.0, 0.0]], I2, [[1.0, 0.5], [0.0, 1.0]])


def test_exception_hierarchy():
    for cls in (
        upright.NotStabilizableError,
        upright.NotDetectableError,
        upright.NoConvergenceError,
        upright.NotPositiveSemidefiniteError,
        upright.NotPositiveDefiniteError,
    ):
        assert issubclass(cls, upright.UprightError)
        assert cls.__module__ == "upright"
    assert issubclass(upright.UprightError, Exception)
    assert not issubclass(upright.UprightError, ValueError)


def test_not_stabilizable():
    # An unstable mode (2) that the input does not reach.
    A = np.diag([2.0, 0.5])
    B = [[0.0], [1.0]]
    for fn in (upright.dlqr, upright.dare):
        with pytest.raises(upright.NotStabilizableError, match="not stabilizable") as info:
            fn(A, B, I2, [[1.0]])
        assert info.value.mode == pytest.approx(2.0)
    with pytest.raises(upright.NotStabilizableError) as info:
        upright.lqr(np.diag([1.0, -1.0]), B, I2, [[1.0]])
    assert info.value.mode == pytest.approx(1.0)


def test_not_detectable():
    # A mode on the unit circle that Q does not weight: no stabilizing DARE solution.
    A = np.diag([1.0, 0.5])
    Q = np.diag([0.0, 1.0])
    with pytest.raises(upright.NotDetectableError, match="not detectable") as info:
        upright.dlqr(A, np.eye(2), Q, np.eye(2))
    assert info.value.mode == pytest.approx(1.0)
    with pytest.raises(upright.NotDetectableError):
        upright.lqr(np.diag([0.0, -1.0]), np.eye(2), Q, np.eye(2))


def test_weights_not_definite():
    with pytest.raises(upright.NotPositiveSemidefiniteError, match="Q is not positive semidefinite") as info:
        upright.dlqr(A2, B2, np.diag([1.0, -1.0]), [[1.0]])
    assert info.value.min_eigenvalue == pytest.approx(-1.0)
    with pytest.raises(upright.NotPositiveDefiniteError, match="R is not positive definite"):
        upright.dlqr(A2, B2, I2, [[0.0]])
    with pytest.raises(upright.NotPositiveDefiniteError):
        upright.lqr(A2, B2, I2, [[-1.0]])


def test_kalman_gain_errors_are_named_for_the_filter():
    with pytest.raises(ValueError, match=r"C has shape \(1, 3\), expected \(1, 2\)"):
        upright.kalman_gain(A2, [[1.0, 0.0, 0.0]], I2, [[1.0]])
    with pytest.raises(ValueError, match=r"Rn has shape \(2, 2\), expected \(1, 1\)"):
        upright.kalman_gain(A2, [[1.0, 0.0]], I2, I2)
    with pytest.raises(upright.NotPositiveSemidefiniteError, match="Qn"):
        upright.kalman_gain(A2, [[1.0, 0.0]], -I2, [[1.0]])
    with pytest.raises(upright.NotPositiveDefiniteError, match="Rn"):
        upright.kalman_gain(A2, [[1.0, 0.0]], I2, [[-1.0]])
    # An unstable mode the sensor does not see: not detectable (the dual of not stabilizable).
    with pytest.raises(upright.NotDetectableError, match=r"\(A, C\) is not detectable") as info:
        upright.kalman_gain(np.diag([2.0, 0.5]), [[0.0, 1.0]], I2, [[1.0]])
    assert info.value.mode == pytest.approx(2.0)


def test_c2d_errors():
    with pytest.raises(ValueError, match="unknown discretization method 'trapezoid'|unknown discretization method \"trapezoid\""):
        upright.c2d(A2, B2, 0.1, method="trapezoid")
    for dt in (0.0, -0.1):
        with pytest.raises(ValueError, match="sample time"):
            upright.c2d(A2, B2, dt)
    with pytest.raises(TypeError):
        upright.c2d(A2, B2, "fast")


def test_check_gain_shape():
    with pytest.raises(ValueError, match=r"K has shape \(2, 1\), expected \(1, 2\)"):
        upright.check_gain(A2, B2, [[1.0], [2.0]])


def test_check_gain_without_optimum_reports_why():
    A = np.diag([2.0, 0.5])
    g = upright.check_gain(A, [[0.0], [1.0]], [[0.0, 1.0]], discrete=True)
    assert not g.stable and g.optimal_gain is None and g.distance_to_optimal is None
    assert "not stabilizable" in g.optimal_error


def test_huge_values_do_not_crash():
    for big in (1e300, 1e308):
        try:
            upright.dlqr([[big]], [[1.0]], [[1.0]], [[1.0]])
        except (upright.UprightError, ValueError):
            pass
        try:
            upright.lqr([[big, -big], [big, big]], [[1.0], [0.0]], np.eye(2), [[1.0]])
        except (upright.UprightError, ValueError):
            pass
        with pytest.raises(OverflowError, match="overflows"):
            upright.c2d([[big]], [[1.0]], 1.0)
    # Extreme but representable scales still give a finite answer.
    K, S, E = upright.dlqr([[1e-300]], [[1e-300]], [[1e300]], [[1e-300]])
    assert np.all(np.isfinite(K)) and np.all(np.isfinite(S)) and np.all(np.abs(E) < 1)


def test_wrong_argument_count_is_a_type_error():
    with pytest.raises(TypeError):
        upright.dlqr(A2, B2, I2)
    with pytest.raises(TypeError):
        upright.dlqr(A2, B2, I2, [[1.0]], [[0.0], [0.0]], [[0.0]])  # A, B, Q, R, N and one more
    with pytest.raises(TypeError, match="unexpected keyword"):
        upright.dlqr(A2, B2, I2, [[1.0]], M=[[0.0], [0.0]])


def test_a_rust_panic_becomes_an_upright_error():
    from upright import _upright

    for detached in (True, False):
        with pytest.raises(upright.UprightError, match="internal error in upright.*panic guard self-test"):
            _upright._panic_guard_selftest(detached)
    # The interpreter and the module are still fine afterwards.
    assert upright.dlqr(1, 1, 1, 1)[0][0, 0] == pytest.approx(0.6180339887498949)


def test_empty_identification_data_says_it_is_empty():
    # Used to say "input is not persistently exciting".
    with pytest.raises(ValueError, match="empty"):
        upright.sysid.identify(np.array([]), np.array([]), dt=0.01)
