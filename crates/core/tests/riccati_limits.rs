//! Bounded work in the Riccati solvers: the size limit is checked before any work, a cancel hook
//! stops every solver at its next iteration, and a failure says what failed.

use nalgebra::{DMatrix, Matrix1, Matrix2, Matrix2x1};
use std::cell::Cell;
use std::sync::atomic::AtomicBool;
use upright_core::{
    care, care_with, check_gain_with, dare, dare_with, kalman_gain_with, lqr_with, Domain,
    LqrError, Never, MAX_STATES,
};

/// The double integrator: unstable (on the boundary) in both domains, easy to solve.
fn double_integrator() -> (Matrix2<f64>, Matrix2x1<f64>, Matrix2<f64>, Matrix1<f64>) {
    (
        Matrix2::new(1.0, 0.1, 0.0, 1.0),
        Matrix2x1::new(0.005, 0.1),
        Matrix2::identity(),
        Matrix1::new(1.0),
    )
}

/// Four unstable modes at 1, 1.01, 1.02 and 1.03 rad/s driven by one input: stabilizable by the
/// PBH test, but too close to uncontrollable for the CARE's starting-gain search.
fn nearly_uncontrollable() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = 4;
    (
        DMatrix::from_fn(
            n,
            n,
            |i, j| if i == j { 1.0 + 0.01 * i as f64 } else { 0.0 },
        ),
        DMatrix::from_element(n, 1, 1.0),
        DMatrix::identity(n, n),
        DMatrix::identity(1, 1),
    )
}

#[test]
fn a_raised_flag_stops_every_solver() {
    let raised = AtomicBool::new(true);
    let (a, b, q, r) = double_integrator();
    let k = nalgebra::Matrix1x2::new(1.0, 1.5);
    assert_eq!(dare_with(&a, &b, &q, &r, &raised), Err(LqrError::Cancelled));
    assert_eq!(care_with(&a, &b, &q, &r, &raised), Err(LqrError::Cancelled));
    assert_eq!(lqr_with(&a, &b, &q, &r, &raised), Err(LqrError::Cancelled));
    let c = nalgebra::Matrix1x2::new(1.0, 0.0);
    assert_eq!(
        kalman_gain_with(&a, &c, &q, &r, &raised).map(|g| g.filter_gain),
        Err(LqrError::Cancelled)
    );
    for domain in [Domain::Discrete, Domain::Continuous] {
        assert_eq!(
            check_gain_with(&a, &b, &q, &r, &k, domain, &raised).map(|c| c.stable),
            Err(LqrError::Cancelled)
        );
    }
}

#[test]
fn a_hook_that_says_stop_mid_solve_is_obeyed_at_once() {
    // The hook says "go on" four times, then "stop": the solver must be asking it during its
    // iterations (more than four times for this CARE) and return at the first "stop".
    let (a, b, q, r) = double_integrator();
    let a = a - Matrix2::identity(); // the continuous double integrator [[0, 0.1], [0, 0]]
    let calls = Cell::new(0usize);
    let hook = || {
        calls.set(calls.get() + 1);
        calls.get() >= 5
    };
    assert_eq!(care_with(&a, &b, &q, &r, &hook), Err(LqrError::Cancelled));
    assert_eq!(calls.get(), 5);
    calls.set(0);
    assert!(care_with(&a, &b, &q, &r, &|| false).is_ok());
}

#[test]
fn the_never_hook_changes_nothing() {
    let (a, b, q, r) = double_integrator();
    assert_eq!(dare(&a, &b, &q, &r), dare_with(&a, &b, &q, &r, &Never));
    let a = a - Matrix2::identity();
    assert_eq!(care(&a, &b, &q, &r), care_with(&a, &b, &q, &r, &Never));
}

#[test]
fn a_problem_beyond_the_size_limit_is_refused_before_any_work() {
    // 200 states took 128 s before failing; now it is refused at once, naming the limit.
    let n = 2 * MAX_STATES;
    let a = DMatrix::from_fn(n, n, |i, j| ((i * 31 + j * 17) % 13) as f64 - 6.0);
    let b = DMatrix::from_element(n, 2, 1.0);
    let q = DMatrix::identity(n, n);
    let r = DMatrix::identity(2, 2);
    for result in [care(&a, &b, &q, &r), dare(&a, &b, &q, &r)] {
        let err = result.unwrap_err();
        assert_eq!(
            err,
            LqrError::TooLarge {
                states: n,
                inputs: 2
            }
        );
        let text = err.to_string();
        assert!(
            text.contains("200 states") && text.contains("at most 100"),
            "{text}"
        );
    }
    let wide = DMatrix::from_element(2, MAX_STATES + 1, 1.0);
    let err = dare(
        &DMatrix::identity(2, 2),
        &wide,
        &DMatrix::identity(2, 2),
        &DMatrix::identity(MAX_STATES + 1, MAX_STATES + 1),
    )
    .unwrap_err();
    assert!(
        matches!(err, LqrError::TooLarge { inputs: 101, .. }),
        "{err}"
    );
}

#[test]
fn a_care_without_a_starting_gain_says_so() {
    // It used to say "no stabilizing solution after 0 iterations (closed-loop margin inf)".
    let (a, b, q, r) = nearly_uncontrollable();
    let err = care(&a, &b, &q, &r).unwrap_err();
    let LqrError::NoStartingGain {
        largest_dt,
        smallest_dt,
        steps,
    } = err
    else {
        panic!("expected NoStartingGain, got {err}");
    };
    assert_eq!(steps, 8);
    assert!(smallest_dt > 0.0 && (largest_dt / smallest_dt - 128.0).abs() < 1e-9);
    let text = err.to_string();
    assert!(
        text.contains("no stabilizing gain to start")
            && text.contains("8 steps")
            && !text.contains("inf"),
        "{text}"
    );
}

#[test]
fn a_broken_down_iteration_does_not_report_an_infinite_margin() {
    let err = LqrError::NoConvergence {
        iterations: 400,
        margin: f64::INFINITY,
    };
    let text = err.to_string();
    assert!(
        text.contains("broke down") && !text.contains("inf"),
        "{text}"
    );
    let finite = LqrError::NoConvergence {
        iterations: 3,
        margin: 0.25,
    };
    assert!(finite.to_string().contains("margin 2.5e-1"), "{finite}");
}
