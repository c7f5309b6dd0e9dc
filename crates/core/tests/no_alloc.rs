//! `Controller::step` must not touch the heap: a counting global allocator proves it.

mod counting;

use counting::allocations_in;
use nalgebra::{SMatrix, SVector, U6};
use upright_core::kalman::CHI2_1DOF_999;
use upright_core::{
    ActuatorMap, Controller, Gate, Kalman, Safety, SafetyLimits, SensorFrame, Window,
};

fn doggo_controller(steady: bool) -> Controller<U6, 2, 5> {
    let dt = 0.005;
    let mut a = SMatrix::<f64, 6, 6>::identity();
    for i in 0..3 {
        a[(i, i + 3)] = dt;
    }
    let b = SMatrix::<f64, 6, 2>::from_fn(|r, c| {
        if r >= 3 {
            dt * (1.0 + (r + c) as f64 * 0.1)
        } else {
            0.0
        }
    });
    let mut c = SMatrix::<f64, 5, 6>::zeros();
    for (row, state) in [2, 0, 1, 3, 4].into_iter().enumerate() {
        c[(row, state)] = 1.0;
    }
    let q = SMatrix::<f64, 6, 6>::identity() * 1e-5;
    let r = SMatrix::<f64, 5, 5>::identity() * 1e-3;
    let kalman = if steady {
        Kalman::steady_state(a, b, c, q, r, SVector::zeros()).unwrap()
    } else {
        Kalman::new(a, b, c, q, r, SVector::zeros(), SMatrix::identity()).unwrap()
    };
    let limits = SafetyLimits {
        command: [Window {
            min: -10.0,
            max: 10.0,
        }; 2],
        rate: [f64::INFINITY; 2],
        sensor: [Window::UNBOUNDED; 5],
        tilt: Some((0, 0.8)),
        max_stale_cycles: [20; 5],
    };
    Controller::new(
        kalman.with_gate(Gate::PerChannel(CHI2_1DOF_999)),
        SMatrix::<f64, 2, 6>::from_element(0.5),
        [ActuatorMap::torque_to_current(39.5388).with_deadband_compensation(0.0241); 2],
        Safety::new(limits).unwrap(),
    )
}

#[test]
fn controller_step_allocates_nothing() {
    for steady in [false, true] {
        let mut ctl = doggo_controller(steady);
        let mut frame = SensorFrame::<5> {
            values: [0.01; 5],
            fresh: [true; 5],
            stamp_ns: 0,
        };
        ctl.step(&frame).unwrap(); // warm-up outside the count
        let n = allocations_in(|| {
            for k in 0..1000 {
                frame.values[0] = 0.01 * ((k % 7) as f64 - 3.0) * 0.01;
                frame.fresh[3] = k % 10 != 0;
                let out = ctl.step(&frame).unwrap();
                std::hint::black_box(out);
            }
        });
        assert_eq!(n, 0, "steady={steady}: {n} allocations in 1000 steps");
    }
}
