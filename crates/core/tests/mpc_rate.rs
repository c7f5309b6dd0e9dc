//! The rate-limited MPC (`RateMpc`): with no bound active it is the LQR whatever the previous
//! input; every command stays within the rate window and the box, whatever the budget; the
//! plan it returns satisfies the rate limits between its own inputs; it runs on fixed sizes
//! (Doggo's 6 states and 2 inputs, 8 augmented states) without allocating (see mpc_no_alloc).

mod doggo_plant;

use doggo_plant::doggo;
use nalgebra::{DMatrix, DVector, Dyn, SMatrix, SVector, U2, U6, U8};
use upright_core::dlqr;
use upright_core::mpc::{MpcBounds, MpcError, MpcModel, MpcSettings, RateMpc, Stage};

type DoggoRate = RateMpc<U6, U2, [Stage<U8, U2>; 20]>;

fn doggo_rate(limit: f64, du: f64, settings: MpcSettings) -> (DoggoRate, SMatrix<f64, 2, 6>) {
    let (a, b, q, r) = doggo();
    let lqr = dlqr(&a, &b, &q, &r).expect("dlqr");
    let model = MpcModel {
        a: &a,
        b: &b,
        q: &q,
        r: &r,
        p: &lqr.p,
    };
    let bounds = MpcBounds::symmetric_inputs(U6, SVector::<f64, 2>::repeat(limit));
    let stages = Stage::array::<20>(U8, U2);
    let mpc = RateMpc::new(&model, bounds, SVector::repeat(du), settings, 20, stages).unwrap();
    (mpc, lqr.k)
}

fn state(scale: f64) -> SVector<f64, 6> {
    SVector::<f64, 6>::from_row_slice(&[1.0, -0.5, 0.5, 0.0, 0.0, 0.0]) * scale
}

#[test]
fn with_no_bound_active_it_is_the_lqr_whatever_the_previous_input() {
    let (mut mpc, k) = doggo_rate(f64::INFINITY, f64::INFINITY, MpcSettings::default());
    for u_prev in [SVector::<f64, 2>::zeros(), SVector::from([0.3, -0.7])] {
        let x0 = state(0.01);
        let s = mpc.solve(&x0, &u_prev).unwrap();
        assert!(s.report.unconstrained && s.report.iterations == 0);
        let lqr = -(k * x0);
        assert!(
            (s.command - lqr).amax() <= 1e-9 * lqr.amax(),
            "{s:?} vs {lqr}"
        );
    }
}

#[test]
fn every_command_is_within_the_rate_window_and_the_box_whatever_the_budget() {
    let (limit, du) = (0.5, 0.05);
    for budget in [1, 2, 5, 50, 500] {
        let settings = MpcSettings {
            max_iterations: budget,
            ..MpcSettings::default()
        };
        let (mut mpc, _) = doggo_rate(limit, du, settings);
        let (a, b, _, _) = doggo();
        let mut x = state(0.004);
        let mut u_prev = SVector::<f64, 2>::zeros();
        for _ in 0..200 {
            let s = mpc.solve(&x, &u_prev).unwrap();
            let step = (s.command - u_prev).amax();
            assert!(step <= du + 1e-12, "budget {budget}: step {step}");
            assert!(s.command.amax() <= limit, "budget {budget}: {}", s.command);
            x = a * x + b * s.command;
            u_prev = s.command;
        }
    }
}

#[test]
fn a_converged_plan_meets_the_rate_limit_between_its_inputs_and_binds_it() {
    let tight = MpcSettings {
        max_iterations: 20_000,
        eps_abs: 1e-9,
        eps_rel: 1e-9,
        ..MpcSettings::default()
    };
    let (du, limit) = (0.02, 0.5);
    let (mut mpc, k) = doggo_rate(limit, du, tight);
    let x0 = state(0.004);
    let u_prev = SVector::<f64, 2>::zeros();
    let lqr_first = (k * x0).amax();
    assert!(
        lqr_first > 3.0 * du,
        "the LQR's first move {lqr_first} breaks the rate limit"
    );
    let s = mpc.solve(&x0, &u_prev).unwrap();
    assert!(s.report.converged, "{:?}", s.report);
    let mut prev = u_prev;
    let mut u = SVector::<f64, 2>::zeros();
    let mut binding = 0;
    for stage in 0..20 {
        mpc.planned_input(stage, &mut u);
        let step = (u - prev).amax();
        assert!(step <= du * (1.0 + 1e-6), "stage {stage}: step {step}");
        binding += usize::from(step >= du * (1.0 - 1e-6));
        assert!(u.amax() <= limit * (1.0 + 1e-6));
        prev = u;
    }
    assert!(binding >= 1, "the rate limit is active in the plan");
}

#[test]
fn dynamically_sized_is_the_same_solver() {
    let (a, b, q, r) = doggo();
    let lqr = dlqr(&a, &b, &q, &r).unwrap();
    let (ad, bd, qd, rd, pd) = (
        DMatrix::from_column_slice(6, 6, a.as_slice()),
        DMatrix::from_column_slice(6, 2, b.as_slice()),
        DMatrix::from_column_slice(6, 6, q.as_slice()),
        DMatrix::from_column_slice(2, 2, r.as_slice()),
        DMatrix::from_column_slice(6, 6, lqr.p.as_slice()),
    );
    let model = MpcModel {
        a: &ad,
        b: &bd,
        q: &qd,
        r: &rd,
        p: &pd,
    };
    let bounds = MpcBounds::symmetric_inputs(Dyn(6), DVector::from_element(2, 0.5));
    let stages = vec![Stage::zeros(Dyn(8), Dyn(2)); 20];
    let mut dynamic = RateMpc::new(
        &model,
        bounds,
        DVector::from_element(2, 0.05),
        MpcSettings::default(),
        20,
        stages,
    )
    .unwrap();
    let (mut fixed, _) = doggo_rate(0.5, 0.05, MpcSettings::default());
    let x0 = state(0.004);
    let u_prev = SVector::<f64, 2>::from([0.01, -0.02]);
    let s_fixed = fixed.solve(&x0, &u_prev).unwrap();
    let s_dyn = dynamic
        .solve(
            &DVector::from_column_slice(x0.as_slice()),
            &DVector::from_column_slice(u_prev.as_slice()),
        )
        .unwrap();
    assert_eq!(s_fixed.report.iterations, s_dyn.report.iterations);
    for i in 0..2 {
        let gap = (s_fixed.command[i] - s_dyn.command[i]).abs();
        assert!(gap <= 1e-9, "input {i}: {gap}");
    }
}

#[test]
fn bad_rate_limits_and_previous_inputs_are_typed_errors() {
    let (a, b, q, r) = doggo();
    let lqr = dlqr(&a, &b, &q, &r).unwrap();
    let model = MpcModel {
        a: &a,
        b: &b,
        q: &q,
        r: &r,
        p: &lqr.p,
    };
    for bad in [0.0, -1.0, f64::NAN] {
        let bounds = MpcBounds::symmetric_inputs(U6, SVector::<f64, 2>::repeat(0.5));
        let du = SVector::<f64, 2>::from([0.1, bad]);
        let err = DoggoRate::new(&model, bounds, du, MpcSettings::default(), 20, {
            Stage::array::<20>(U8, U2)
        })
        .unwrap_err();
        assert_eq!(
            err,
            MpcError::BadBound {
                kind: "rate",
                index: 1
            }
        );
    }
    let (mut mpc, _) = doggo_rate(0.5, 0.05, MpcSettings::default());
    let err = mpc
        .solve(&state(0.001), &SVector::from([f64::NAN, 0.0]))
        .unwrap_err();
    assert!(matches!(err, MpcError::NonFinite(e) if e.name == "u_prev"));
}
