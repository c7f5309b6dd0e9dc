//! A microcontroller-shaped user of upright-core: fixed-size Doggo controller, no std, no heap.
#![no_std]

use core::panic::PanicInfo;
use nalgebra::{SMatrix, SVector, U6};
use upright_core::mpc::{Mpc, MpcBounds, MpcModel, MpcSettings, RateMpc, Stage};
use upright_core::{ActuatorMap, Controller, Kalman, Safety, SafetyLimits, SensorFrame, Window};

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    loop {}
}

/// Designs a 6-state LQR and runs one controller step; returns the first command.
#[no_mangle]
pub extern "C" fn upright_nostd_step(y0: f64) -> f64 {
    let dt = 0.001;
    let mut a = SMatrix::<f64, 6, 6>::identity();
    for i in 0..3 {
        a[(i, i + 3)] = dt;
    }
    let b = SMatrix::<f64, 6, 2>::from_fn(|r, c| if r >= 3 { dt * (1.0 + c as f64) } else { 0.0 });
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
    let dt = 0.001;
    let mut a = SMatrix::<f64, 6, 6>::identity();
    for i in 0..3 {
        a[(i, i + 3)] = dt;
    }
    let b = SMatrix::<f64, 6, 2>::from_fn(|r, c| if r >= 3 { dt * (1.0 + c as f64) } else { 0.0 });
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
    let bounds = MpcBounds::symmetric_inputs(U6, SVector::<f64, 2>::repeat(1.0));
    let stages = Stage::array::<20>(U6, nalgebra::U2);
    let Ok(mut mpc) = Mpc::new(&model, bounds, MpcSettings::default(), 20, stages) else {
        return f64::NAN;
    };
    match mpc.solve(&SVector::<f64, 6>::repeat(x)) {
        Ok(solution) => solution.command[0],
        Err(_) => f64::NAN,
    }
}

/// The same MPC with its inputs' rate limited to 0.1 per step (8 augmented states on a stack
/// buffer of 20 stages), solved once from rest; returns the first input.
#[no_mangle]
pub extern "C" fn upright_nostd_rate_mpc(x: f64) -> f64 {
    let dt = 0.001;
    let mut a = SMatrix::<f64, 6, 6>::identity();
    for i in 0..3 {
        a[(i, i + 3)] = dt;
    }
    let b = SMatrix::<f64, 6, 2>::from_fn(|r, c| if r >= 3 { dt * (1.0 + c as f64) } else { 0.0 });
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
    let bounds = MpcBounds::symmetric_inputs(U6, SVector::<f64, 2>::repeat(1.0));
    let stages = Stage::array::<20>(nalgebra::U8, nalgebra::U2);
    let du = SVector::<f64, 2>::repeat(0.1);
    let Ok(mut mpc) = RateMpc::new(&model, bounds, du, MpcSettings::default(), 20, stages) else {
        return f64::NAN;
    };
    match mpc.solve(&SVector::<f64, 6>::repeat(x), &SVector::zeros()) {
        Ok(solution) => solution.command[0],
        Err(_) => f64::NAN,
    }
}

/// Builds Doggo's delayed-measurement filter at 1 kHz (MoCap 100 Hz, 50 ms late, in a 64-cycle
/// buffer) and runs 60 cycles with a late sample; returns the estimate of what it measured.
#[no_mangle]
pub extern "C" fn upright_nostd_delayed_step(y0: f64) -> f64 {
    use upright_core::delayed::{Channel, DelayedKalman, Measurement};
    let dt = 0.001;
    let mut a = SMatrix::<f64, 6, 6>::identity();
    for i in 0..3 {
        a[(i, i + 3)] = dt;
    }
    let b = SMatrix::<f64, 6, 2>::from_fn(|r, c| if r >= 3 { dt * (1.0 + c as f64) } else { 0.0 });
    let c = SMatrix::<f64, 5, 6>::from_fn(|r, col| if r == col { 1.0 } else { 0.0 });
    let Ok(kalman) = Kalman::<U6, nalgebra::U2, nalgebra::U5>::new(
        a,
        b,
        c,
        SMatrix::identity() * 1e-5,
        SMatrix::identity() * 1e-3,
        SVector::zeros(),
        SMatrix::identity(),
    ) else {
        return f64::NAN;
    };
    let mut channels = [Channel::ON_TIME; 5];
    let Ok(mocap) = Channel::from_seconds(0, 0.05, 100.0, 1000.0) else {
        return f64::NAN;
    };
    channels[0] = mocap;
    let Ok(mut filter) = DelayedKalman::<U6, 2, 5, 64>::new(kalman, channels) else {
        return f64::NAN;
    };
    let u = SVector::<f64, 2>::zeros();
    for _ in 0..60 {
        if filter.step(&u, &[]).is_err() {
            return f64::NAN;
        }
    }
    let late = Measurement {
        channel: 0,
        value: y0,
        taken: filter.now() + 1 - 50,
    };
    match filter.step(&u, &[late]) {
        Ok(_) => filter.state()[0],
        Err(_) => f64::NAN,
    }
}
