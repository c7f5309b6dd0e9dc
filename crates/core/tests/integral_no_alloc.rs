//! `OffsetFreeController::step` (the controller with integral action) must not touch the heap:
//! a counting global allocator proves it, saturated steps (anti-windup) included.

mod counting;

use counting::allocations_in;
use nalgebra::{SMatrix, SVector, U6};
use upright_core::kalman::CHI2_1DOF_999;
use upright_core::{
    ActuatorMap, Controller, Gate, IntegralAction, Kalman, OffsetFreeController, Safety,
    SafetyLimits, SensorFrame, Window,
};

/// A Doggo-sized controller (6 states, 2 inputs, 5 sensors) with an integrator on state 0.
fn controller() -> OffsetFreeController<U6, 2, 5> {
    let dt = 0.005;
    let mut a = SMatrix::<f64, 6, 6>::identity();
    for i in 0..3 {
        a[(i, i + 3)] = dt;
    }
    let b = SMatrix::<f64, 6, 2>::from_fn(|r, c| if r >= 3 { dt * (1.0 + c as f64) } else { 0.0 });
    let mut c = SMatrix::<f64, 5, 6>::zeros();
    for (row, state) in [2, 0, 1, 3, 4].into_iter().enumerate() {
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
    let inner = Controller::new(
        kalman.with_gate(Gate::PerChannel(CHI2_1DOF_999)),
        SMatrix::<f64, 2, 6>::from_element(0.5),
        [ActuatorMap::IDENTITY; 2],
        Safety::new(limits).unwrap(),
    );
    let integral = IntegralAction::new(0, dt, [0.3, -0.2], 10.0).unwrap();
    OffsetFreeController::new(inner, Some(integral)).unwrap()
}

#[test]
fn offset_free_step_allocates_nothing() {
    let mut ctl = controller();
    let mut frame = SensorFrame::<5> {
        values: [0.01; 5],
        fresh: [true; 5],
        stamp_ns: 0,
    };
    ctl.step(&frame).unwrap(); // warm-up outside the count
    let n = allocations_in(|| {
        for k in 0..1000 {
            // Every 100 steps a large reading drives the commands into their clamp.
            let big = if k % 100 < 10 { 50.0 } else { 0.0 };
            frame.values[1] = 0.01 * ((k % 7) as f64 - 3.0) + big;
            frame.fresh[3] = k % 10 != 0;
            std::hint::black_box(ctl.step(&frame).unwrap());
        }
    });
    assert_eq!(n, 0, "{n} allocations in 1000 steps");
    let frozen = ctl.integral().unwrap().frozen_steps();
    assert!(frozen > 0, "the clamp was reached (anti-windup ran)");
}
