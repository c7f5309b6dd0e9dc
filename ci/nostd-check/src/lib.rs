//! A microcontroller-shaped user of upright-core: fixed-size Doggo controller, no std, no heap.
#![no_std]

use core::panic::PanicInfo;
use nalgebra::{SMatrix, SVector, U2, U6};
use upright_core::mpc::{Mpc, MpcBounds, MpcModel, MpcSettings, RateMpc, Stage};
use upright_core::{ActuatorMap, Controller, Kalman, Safety, SafetyLimits, SensorFrame, Window};

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    loop {}
}

/// Designs a 6-state LQR and runs one controller step; returns the first command.
#[no_mangle]
pub extern "C" fn upright_nostd_step(y0: f64) -> f64 {
    let (a, b) = plant();
    let Ok(lqr) = upright_core::dlqr(
        &a,
        &b,
        &SMatrix::identity(),
        &SMatrix::<f64, 2, 2>::identity(),
    ) else {
        return f64::NAN;
    };
    let c = SMatrix::<f64, 5, 6>::from_fn(|r, col| if r == col { 1.0 } else { 0.0 });
    let Ok(kalman) = Kalman::<U6, nalgebra::U2, nalgebra::U5>::steady_state(
        a,
        b,
        c,
        SMatrix::identity() * 1e-5,
        SMatrix::identity() * 1e-3,
        SVector::zeros(),
    ) else {
        return f64::NAN;
    };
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
    let Ok(safety) = Safety::new(limits) else {
        return f64::NAN;
    };
    let mut ctl = Controller::<U6, 2, 5>::new(kalman, lqr.k, [ActuatorMap::IDENTITY; 2], safety);
    let frame = SensorFrame {
        values: [y0; 5],
        fresh: [true; 5],
        stamp_ns: 0,
    };
    match ctl.step(&frame) {
        Ok(out) => out.command.values[0],
        Err(_) => f64::NAN,
    }
}

/// Builds a 6-state, 2-input MPC on a stack buffer of 20 stages and solves it once; returns the
/// first input (clipped to ±1).
#[no_mangle]
pub extern "C" fn upright_nostd_mpc(x: f64) -> f64 {
    with_mpc_model(|model| {
        let bounds = MpcBounds::symmetric_inputs(U6, SVector::<f64, 2>::repeat(1.0));
        let stages = Stage::array::<20>(U6, U2);
        let mut mpc = Mpc::new(model, bounds, MpcSettings::default(), 20, stages).ok()?;
        let solution = mpc.solve(&SVector::<f64, 6>::repeat(x)).ok()?;
        Some(solution.command[0])
    })
}

/// The same MPC with its inputs' rate limited to 0.1 per step (8 augmented states on a stack
/// buffer of 20 stages), solved once from rest; returns the first input.
#[no_mangle]
pub extern "C" fn upright_nostd_rate_mpc(x: f64) -> f64 {
    with_mpc_model(|model| {
        let bounds = MpcBounds::symmetric_inputs(U6, SVector::<f64, 2>::repeat(1.0));
        let stages = Stage::array::<20>(nalgebra::U8, U2);
        let du = SVector::<f64, 2>::repeat(0.1);
        let mut mpc = RateMpc::new(model, bounds, du, MpcSettings::default(), 20, stages).ok()?;
        let solution = mpc
            .solve(&SVector::<f64, 6>::repeat(x), &SVector::zeros())
            .ok()?;
        Some(solution.command[0])
    })
}

/// The plant every entry point controls: three double integrators at 1 kHz (positions in
/// states 0-2, velocities in 3-5) driven by two inputs of different authority.
fn plant() -> (SMatrix<f64, 6, 6>, SMatrix<f64, 6, 2>) {
    let dt = 0.001;
    let mut a = SMatrix::<f64, 6, 6>::identity();
    for i in 0..3 {
        a[(i, i + 3)] = dt;
    }
    let b = SMatrix::<f64, 6, 2>::from_fn(|r, c| if r >= 3 { dt * (1.0 + c as f64) } else { 0.0 });
    (a, b)
}

/// Runs `plan` on the MPCs' model, [`plant`] with unit weights and the LQR cost-to-go as the
/// terminal weight (so an unconstrained plan is the LQR's); NaN when the DARE or `plan` fails,
/// as the C callers expect. The model borrows matrices on this stack frame, hence a callback.
fn with_mpc_model(plan: impl FnOnce(&MpcModel<'_, U6, U2>) -> Option<f64>) -> f64 {
    let (a, b) = plant();
    let (q, r) = (SMatrix::identity(), SMatrix::<f64, 2, 2>::identity());
    let Ok(lqr) = upright_core::dlqr(&a, &b, &q, &r) else {
        return f64::NAN;
    };
    let model = MpcModel {
        a: &a,
        b: &b,
        q: &q,
        r: &r,
        p: &lqr.p,
    };
    plan(&model).unwrap_or(f64::NAN)
}
