//! `Mpc::solve` and `MpcController::step` must not touch the heap: a counting global allocator
//! proves it, over unconstrained, saturated and unconverged solves and the LQR fallback.

mod counting;

use counting::allocations_in;
use nalgebra::{SMatrix, SVector, U2, U6};
use upright_core::mpc::{Mpc, MpcBounds, MpcController, MpcModel, MpcSettings, Stage};
use upright_core::{ActuatorMap, Kalman, Safety, SafetyLimits, SensorFrame, Window};

type Stages = [Stage<U6, U2>; 20];

fn plant() -> (SMatrix<f64, 6, 6>, SMatrix<f64, 6, 2>) {
    let dt = 0.005;
    let mut a = SMatrix::<f64, 6, 6>::identity();
    for i in 0..3 {
        a[(i, i + 3)] = dt;
    }
    a[(3, 0)] = 0.3; // an unstable mode, as a balancing robot has
    let b = SMatrix::<f64, 6, 2>::from_fn(|r, c| if r >= 3 { dt * (1.0 + c as f64) } else { 0.0 });
    (a, b)
}

fn mpc(settings: MpcSettings) -> (Mpc<U6, U2, Stages>, SMatrix<f64, 2, 6>) {
    let (a, b) = plant();
    let (q, r) = (
        SMatrix::<f64, 6, 6>::identity(),
        SMatrix::<f64, 2, 2>::identity() * 0.01,
    );
    let lqr = upright_core::dlqr(&a, &b, &q, &r).unwrap();
    let model = MpcModel {
        a: &a,
        b: &b,
        q: &q,
        r: &r,
        p: &lqr.p,
    };
    let mut bounds = MpcBounds::symmetric_inputs(U6, SVector::<f64, 2>::repeat(1.0));
    (bounds.x_min[1], bounds.x_max[1]) = (-0.5, 0.5);
    let mpc = Mpc::new(&model, bounds, settings, 20, Stage::array::<20>(U6, U2)).unwrap();
    (mpc, lqr.k)
}

#[test]
fn mpc_solve_allocates_nothing() {
    for max_iterations in [2, 200] {
        let (mut mpc, _) = mpc(MpcSettings {
            max_iterations,
            ..MpcSettings::default()
        });
        let (mut converged, mut unconstrained, mut iterated) = (0, 0, 0);
        let n = allocations_in(|| {
            for k in 0..300 {
                // Small states (no bound active), large ones (saturated), one bad one.
                let scale = if k % 3 == 0 { 1e-3 } else { 2.0 };
                let x0 = SVector::<f64, 6>::from_fn(|i, _| scale * (((k + i) % 7) as f64 - 3.0));
                // Some of these start where the state bound cannot be met (infeasible): the
                // solve then ends unconverged, or with an error, still without allocating.
                let Ok(s) = mpc.solve(&x0) else { continue };
                converged += usize::from(s.report.converged);
                unconstrained += usize::from(s.report.unconstrained);
                iterated += usize::from(s.report.iterations > 0);
                std::hint::black_box(s);
            }
            let bad = SVector::<f64, 6>::repeat(f64::NAN);
            std::hint::black_box(mpc.solve(&bad).unwrap_err());
        });
        assert_eq!(
            n, 0,
            "max_iterations={max_iterations}: {n} allocations in 300 solves"
        );
        assert!(unconstrained > 0 && iterated > 0, "both paths ran");
        if max_iterations == 2 {
            assert!(converged < 300, "some solves ran out of budget");
        }
    }
}

#[test]
fn mpc_controller_step_allocates_nothing_and_falls_back() {
    let (a, b) = plant();
    let mut c = SMatrix::<f64, 5, 6>::zeros();
    for (row, state) in [0, 1, 2, 3, 4].into_iter().enumerate() {
        c[(row, state)] = 1.0;
    }
    let kalman = Kalman::new(
        a,
        b,
        c,
        SMatrix::identity() * 1e-5,
        SMatrix::identity() * 1e-3,
        SVector::zeros(),
        SMatrix::identity(),
    )
    .unwrap();
    let limits = SafetyLimits {
        command: [Window {
            min: -1.0,
            max: 1.0,
        }; 2],
        rate: [f64::INFINITY; 2],
        sensor: [Window::UNBOUNDED; 5],
        tilt: None,
        max_stale_cycles: [u32::MAX; 5],
    };
    // A budget of 2 iterations: saturated cycles do not converge and fall back.
    let (solver, k) = mpc(MpcSettings {
        max_iterations: 2,
        ..MpcSettings::default()
    });
    let mut ctl = MpcController::new(
        kalman,
        solver,
        k,
        [ActuatorMap::IDENTITY; 2],
        Safety::new(limits).unwrap(),
    );
    let mut frame = SensorFrame::<5> {
        values: [0.01; 5],
        fresh: [true; 5],
        stamp_ns: 0,
    };
    ctl.step(&frame).unwrap(); // warm-up outside the count
    let n = allocations_in(|| {
        for k in 0..1000 {
            let big = if k % 100 < 10 { 3.0 } else { 0.0 };
            frame.values[1] = 0.01 * ((k % 7) as f64 - 3.0) + big;
            let out = ctl.step(&frame).unwrap();
            assert!(out.requested.iter().all(|u| u.abs() <= 1.0));
            std::hint::black_box(out);
        }
    });
    assert_eq!(n, 0, "{n} allocations in 1000 steps");
    assert!(
        ctl.fallbacks() > 0,
        "the unconverged cycles fell back to the saturated LQR"
    );
}

#[test]
fn rate_limited_solve_allocates_nothing() {
    use upright_core::mpc::RateMpc;
    let (a, b) = plant();
    let (q, r) = (
        SMatrix::<f64, 6, 6>::identity(),
        SMatrix::<f64, 2, 2>::identity() * 0.01,
    );
    let lqr = upright_core::dlqr(&a, &b, &q, &r).unwrap();
    let model = MpcModel {
        a: &a,
        b: &b,
        q: &q,
        r: &r,
        p: &lqr.p,
    };
    let bounds = MpcBounds::symmetric_inputs(U6, SVector::<f64, 2>::repeat(1.0));
    let stages = Stage::array::<20>(nalgebra::U8, U2);
    let mut mpc = RateMpc::new(
        &model,
        bounds,
        SVector::repeat(0.1),
        MpcSettings::default(),
        20,
        stages,
    )
    .unwrap();
    let mut u_prev = SVector::<f64, 2>::zeros();
    let mut iterated = 0;
    let n = allocations_in(|| {
        for k in 0..300 {
            let scale = if k % 3 == 0 { 1e-4 } else { 1.0 };
            let x0 = SVector::<f64, 6>::from_fn(|i, _| scale * (((k + i) % 7) as f64 - 3.0));
            let s = mpc.solve(&x0, &u_prev).unwrap();
            iterated += usize::from(s.report.iterations > 0);
            u_prev = s.command;
        }
    });
    assert_eq!(n, 0, "{n} allocations in 300 rate-limited solves");
    assert!(iterated > 0, "the rate limit was active");
}
