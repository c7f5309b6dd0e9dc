//! The loop's `Controller` with the delayed-measurement filter as its estimator (issue #15):
//! with every latency zero it is the plain controller step for step; with MoCap late its
//! estimate is the delayed filter's driven by hand with the inputs the hardware received; a
//! sensor's NaN trips the safety layer as with the plain filter instead of failing the cycle.

use nalgebra::{SMatrix, SVector, U6};
use upright_core::delayed::{Channel, DelayedKalman};
use upright_core::kalman::CHI2_1DOF_999;
use upright_core::safety::TripReason;
use upright_core::{
    ActuatorMap, Controller, Gate, Kalman, Safety, SafetyLimits, SensorFrame, Window,
};

type Plain = Kalman<U6, nalgebra::U2, nalgebra::U5>;
type Late = DelayedKalman<U6, 2, 5, 16>;

/// Three angles and their rates at 200 Hz, Doggo's channel order.
fn matrices() -> (SMatrix<f64, 6, 6>, SMatrix<f64, 6, 2>, SMatrix<f64, 5, 6>) {
    let dt = 0.005;
    let mut a = SMatrix::<f64, 6, 6>::identity();
    for i in 0..3 {
        a[(i, i + 3)] = dt;
    }
    let b = SMatrix::<f64, 6, 2>::from_fn(|r, c| if r >= 3 { dt * (1.0 + c as f64) } else { 0.0 });
    let c = SMatrix::<f64, 5, 6>::from_fn(|r, col| f64::from(u8::from([2, 0, 1, 3, 4][r] == col)));
    (a, b, c)
}

fn filter() -> Plain {
    let (a, b, c) = matrices();
    let q = SMatrix::<f64, 6, 6>::identity() * 1e-5;
    let r = SMatrix::<f64, 5, 5>::identity() * 1e-3;
    Plain::new(a, b, c, q, r, SVector::zeros(), SMatrix::identity() * 1e-2)
        .unwrap()
        .with_gate(Gate::PerChannel(CHI2_1DOF_999))
}

fn safety() -> Safety<5, 2> {
    Safety::new(SafetyLimits {
        command: [Window {
            min: -2.0,
            max: 2.0,
        }; 2],
        rate: [f64::INFINITY; 2],
        sensor: [Window::UNBOUNDED; 5],
        tilt: None,
        max_stale_cycles: [u32::MAX; 5],
    })
    .unwrap()
}

fn gain() -> SMatrix<f64, 2, 6> {
    SMatrix::from_fn(|r, c| 0.3 + 0.1 * (r + c) as f64)
}

/// Deterministic frames: every channel a slow wave, MoCap fresh every other cycle.
fn frame(k: u64) -> SensorFrame<5> {
    let t = k as f64 * 0.005;
    SensorFrame {
        values: core::array::from_fn(|i| 0.05 * (t * (1.0 + i as f64) + i as f64).sin()),
        fresh: [k % 2 == 0, true, k % 7 != 3, true, k % 5 != 1],
        stamp_ns: k * 5_000_000,
    }
}

fn channels(mocap_latency: u32) -> [Channel; 5] {
    let mut c = [Channel::ON_TIME; 5];
    c[0] = Channel {
        latency: mocap_latency,
        period: 2.0,
    };
    c
}

#[test]
fn with_no_latency_it_is_the_plain_controller_step_for_step() {
    let maps = [ActuatorMap::torque_to_current(2.0); 2];
    let mut plain = Controller::new(filter(), gain(), maps, safety());
    let late = Late::new(filter(), channels(0)).unwrap();
    let mut delayed = Controller::new(late, gain(), maps, safety());
    for k in 1..=300 {
        let (a, b) = (
            plain.step(&frame(k)).unwrap(),
            delayed.step(&frame(k)).unwrap(),
        );
        assert_eq!(a, b, "cycle {k}");
    }
    assert_eq!(delayed.estimator().stats().replays, 0);
}

#[test]
fn with_mocap_late_its_estimate_is_the_delayed_filters() {
    // Identity maps: the input the hardware received is the command itself.
    let maps = [ActuatorMap::IDENTITY; 2];
    let mut ctl = Controller::new(
        Late::new(filter(), channels(10)).unwrap(),
        gain(),
        maps,
        safety(),
    );
    let mut by_hand = Late::new(filter(), channels(10)).unwrap();
    let mut applied = SVector::<f64, 2>::zeros();
    for k in 1..=200 {
        let out = ctl.step(&frame(k)).unwrap();
        by_hand.step_frame(&applied, &frame(k)).unwrap();
        assert_eq!(&out.estimate, by_hand.state(), "cycle {k}");
        applied = if out.command.enable {
            SVector::from(out.command.values)
        } else {
            SVector::zeros()
        };
    }
    let mocap = ctl.estimator().stats().channels[0];
    assert_eq!(mocap.delayed, mocap.fused);
    assert!(mocap.fused > 90 && ctl.estimator().stats().replays > 90);
}

#[test]
fn a_sensors_nan_trips_the_safety_layer_and_is_not_fused() {
    let maps = [ActuatorMap::IDENTITY; 2];
    let mut ctl = Controller::new(
        Late::new(filter(), channels(10)).unwrap(),
        gain(),
        maps,
        safety(),
    );
    for k in 1..=20 {
        ctl.step(&frame(k)).unwrap();
    }
    let mut bad = frame(21);
    bad.values[3] = f64::NAN;
    let out = ctl.step(&bad).unwrap();
    assert_eq!(
        out.safety.tripped,
        Some(TripReason::NonFiniteSensor { channel: 3 })
    );
    assert!(!out.command.enable);
    assert!(out.estimate.iter().all(|x| x.is_finite()));
    assert_eq!(ctl.estimator().stats().channels[3].fused, 20);
}

#[test]
fn the_dynamically_sized_filter_is_the_fixed_size_one() {
    // The runtime builds robots from files with `Dyn` states: the same filter, on the heap.
    use nalgebra::{Dyn, OMatrix, U2, U5};
    let dynamic =
        |m: &SMatrix<f64, 6, 6>| OMatrix::<f64, Dyn, Dyn>::from_column_slice(6, 6, m.as_slice());
    let (a, b, c) = matrices();
    let plain = Kalman::<Dyn, U2, U5>::new(
        dynamic(&a),
        OMatrix::<f64, Dyn, U2>::from_column_slice(b.as_slice()),
        OMatrix::<f64, U5, Dyn>::from_column_slice(c.as_slice()),
        dynamic(&(SMatrix::identity() * 1e-5)),
        SMatrix::<f64, 5, 5>::identity() * 1e-3,
        OMatrix::<f64, Dyn, nalgebra::U1>::zeros(6),
        dynamic(&(SMatrix::identity() * 1e-2)),
    )
    .unwrap()
    .with_gate(Gate::PerChannel(CHI2_1DOF_999));
    let mut heap = DelayedKalman::<Dyn, 2, 5, 16>::new(plain, channels(10)).unwrap();
    let mut fixed = Late::new(filter(), channels(10)).unwrap();
    let u = SVector::<f64, 2>::new(0.2, -0.1);
    for k in 1..=100 {
        heap.step_frame(&u, &frame(k)).unwrap();
        fixed.step_frame(&u, &frame(k)).unwrap();
        let d = (heap.state() - fixed.state()).amax();
        assert!(d <= 1e-12, "cycle {k}: {d:e}");
    }
    assert_eq!(heap.stats(), fixed.stats());
}
