//! `DelayedKalman::step` must not touch the heap, in on-time cycles and in cycles that rewind
//! 50 cycles for Doggo's MoCap at 1 kHz: a counting global allocator proves it.

mod counting;

use counting::allocations_in;
use nalgebra::{SMatrix, SVector, U6};
use upright_core::delayed::{Channel, DelayedKalman, Measurement};
use upright_core::kalman::CHI2_1DOF_999;
use upright_core::{Gate, Kalman, SensorFrame};

/// Doggo-sized at 1 kHz: MoCap (channel 0) 100 Hz and 50 ms late, four encoders on time.
fn doggo(steady: bool) -> DelayedKalman<U6, 2, 5, 64> {
    let dt = 0.001;
    let mut a = SMatrix::<f64, 6, 6>::identity();
    for i in 0..3 {
        a[(i, i + 3)] = dt;
    }
    let b = SMatrix::<f64, 6, 2>::from_fn(|r, c| if r >= 3 { dt * (1.0 + c as f64) } else { 0.0 });
    let mut c = SMatrix::<f64, 5, 6>::zeros();
    for (row, state) in [2, 0, 1, 3, 4].into_iter().enumerate() {
        c[(row, state)] = 1.0;
    }
    let (q, r) = (
        SMatrix::<f64, 6, 6>::identity() * 1e-5,
        SMatrix::<f64, 5, 5>::identity() * 1e-3,
    );
    let kalman = if steady {
        Kalman::steady_state(a, b, c, q, r, SVector::zeros()).unwrap()
    } else {
        Kalman::new(a, b, c, q, r, SVector::zeros(), SMatrix::identity()).unwrap()
    };
    let mut channels = [Channel::ON_TIME; 5];
    channels[0] = Channel::from_seconds(0, 0.05, 100.0, 1000.0).unwrap();
    DelayedKalman::new(kalman.with_gate(Gate::PerChannel(CHI2_1DOF_999)), channels).unwrap()
}

#[test]
fn delayed_step_allocates_nothing() {
    for steady in [false, true] {
        let mut f = doggo(steady);
        let u = SVector::<f64, 2>::new(0.1, -0.1);
        let mut frame = SensorFrame::<5> {
            values: [0.01; 5],
            fresh: [true; 5],
            stamp_ns: 0,
        };
        f.step_frame(&u, &frame).unwrap(); // warm-up outside the count
        let n = allocations_in(|| {
            for k in 0..1000u64 {
                frame.values[1] = 0.001 * ((k % 7) as f64 - 3.0);
                frame.fresh[0] = k % 10 == 0;
                frame.fresh[3] = k % 10 != 3;
                let report = f.step_frame(&u, &frame).unwrap();
                // And a stamped packet overtaken by a later one, now and then.
                if k % 50 == 25 && k > 100 {
                    let late = Measurement {
                        channel: 0,
                        value: 0.02,
                        taken: f.now() - 57,
                    };
                    std::hint::black_box(f.step(&u, &[late]).unwrap());
                }
                std::hint::black_box(report);
            }
        });
        assert_eq!(n, 0, "steady={steady}: {n} allocations");
        let s = f.stats();
        assert!(s.replays >= 90 && s.channels[0].out_of_order > 0, "{s:?}");
    }
}

#[test]
fn a_controller_with_the_delayed_filter_allocates_nothing() {
    use upright_core::{ActuatorMap, Controller, Safety, SafetyLimits, Window};
    let limits = SafetyLimits {
        command: [Window {
            min: -10.0,
            max: 10.0,
        }; 2],
        rate: [f64::INFINITY; 2],
        sensor: [Window::UNBOUNDED; 5],
        tilt: Some((0, 0.8)),
        max_stale_cycles: [100; 5],
    };
    let mut ctl = Controller::new(
        doggo(false),
        SMatrix::<f64, 2, 6>::from_element(0.5),
        [ActuatorMap::torque_to_current(39.5388).with_deadband_compensation(0.0241); 2],
        Safety::new(limits).unwrap(),
    );
    let mut frame = SensorFrame::<5> {
        values: [0.01; 5],
        fresh: [true; 5],
        stamp_ns: 0,
    };
    ctl.step(&frame).unwrap(); // warm-up outside the count
    let n = allocations_in(|| {
        for k in 0..1000u64 {
            frame.values[1] = 0.001 * ((k % 7) as f64 - 3.0);
            frame.fresh[0] = k % 10 == 0;
            std::hint::black_box(ctl.step(&frame).unwrap());
        }
    });
    assert_eq!(n, 0, "{n} allocations");
    assert!(ctl.estimator().stats().replays >= 90);
}
