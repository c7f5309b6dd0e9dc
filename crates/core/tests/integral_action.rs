//! Integral action with anti-windup (issue #14, offset-free regulation), against hand-computed
//! cases: the integrator's own arithmetic, and a scalar loop whose fixed point is known in
//! closed form.

use nalgebra::{SMatrix, SVector, U1};
use upright_core::{
    ActuatorMap, Controller, IntegralAction, IntegralError, Kalman, OffsetFreeController, Safety,
    SafetyLimits, SensorFrame, Window,
};

#[test]
fn the_integrator_sums_freezes_while_saturated_and_stays_within_its_bound() {
    // dt = 0.1, gains (2, −1), |z| <= 0.12; every value below by hand.
    let mut i = IntegralAction::<2>::new(3, 0.1, [2.0, -1.0], 0.12).unwrap();
    assert!(i.advance(0.5, false)); // z = 0.05
    assert!((i.value() - 0.05).abs() < 1e-15);
    assert!(i.advance(0.5, false)); // z = 0.10
    assert!(!i.advance(0.5, true)); // saturated: frozen at 0.10
    assert!((i.value() - 0.10).abs() < 1e-15);
    assert!(i.advance(0.5, false)); // 0.15, clamped to 0.12
    assert!((i.value() - 0.12).abs() < 1e-15);
    assert!(i.advance(-1.0, false)); // 0.12 − 0.1 = 0.02
    assert!(!i.advance(f64::NAN, false)); // a bad estimate is not integrated
    assert!((i.value() - 0.02).abs() < 1e-15);
    let f = i.feedback(); // −k_z z = (−0.04, 0.02)
    assert!((f[0] + 0.04).abs() < 1e-15 && (f[1] - 0.02).abs() < 1e-15);
    assert_eq!(i.frozen_steps(), 2);
    assert_eq!(i.state(), 3);
    i.reset();
    assert_eq!(i.value(), 0.0);
}

#[test]
fn bad_integrators_are_refused_with_their_reason() {
    assert_eq!(
        IntegralAction::<1>::new(0, 0.0, [1.0], 1.0),
        Err(IntegralError::BadStep)
    );
    assert_eq!(
        IntegralAction::<1>::new(0, f64::NAN, [1.0], 1.0),
        Err(IntegralError::BadStep)
    );
    assert_eq!(
        IntegralAction::<1>::new(0, 0.1, [1.0], f64::NAN),
        Err(IntegralError::BadLimit)
    );
    assert_eq!(
        IntegralAction::<1>::new(0, 0.1, [1.0], -1.0),
        Err(IntegralError::BadLimit)
    );
    assert_eq!(
        IntegralAction::<2>::new(0, 0.1, [1.0, f64::INFINITY], 1.0),
        Err(IntegralError::BadGain { actuator: 1 })
    );
    assert!(IntegralAction::<1>::new(0, 0.1, [1.0], f64::INFINITY).is_ok());
    let err = OffsetFreeController::new(
        scalar_controller(1.0, 1e-4, 10.0),
        Some(IntegralAction::new(1, DT, [K_Z], 1.0).unwrap()),
    )
    .unwrap_err();
    assert_eq!(
        err,
        IntegralError::BadState {
            state: 1,
            states: 1
        }
    );
}

/// The scalar plant `x ← x + B (u + d)`, measured directly.
const B: f64 = 0.1;
const DT: f64 = 0.1;
const K: f64 = 5.0;
const K_Z: f64 = 5.0;

/// `u = −K x̂` on a steady-state Kalman filter of the plant without `d`, process noise `q`,
/// measurement noise `r`, the command clamped to ±`limit`.
fn scalar_controller(q: f64, r: f64, limit: f64) -> Controller<U1, 1, 1> {
    let kalman = Kalman::<U1, U1, U1>::steady_state(
        SMatrix::<f64, 1, 1>::new(1.0),
        SMatrix::<f64, 1, 1>::new(B),
        SMatrix::<f64, 1, 1>::new(1.0),
        SMatrix::<f64, 1, 1>::new(q),
        SMatrix::<f64, 1, 1>::new(r),
        SVector::<f64, 1>::zeros(),
    )
    .unwrap();
    let limits = SafetyLimits {
        command: [Window {
            min: -limit,
            max: limit,
        }],
        rate: [f64::INFINITY],
        sensor: [Window::UNBOUNDED],
        tilt: None,
        max_stale_cycles: [u32::MAX],
    };
    Controller::new(
        kalman,
        SMatrix::<f64, 1, 1>::new(K),
        [ActuatorMap::IDENTITY],
        Safety::new(limits).unwrap(),
    )
}

/// Runs the loop `steps` steps from `x` with the disturbance `d(step)`; returns the final `x`.
fn run(
    ctl: &mut OffsetFreeController<U1, 1, 1>,
    mut x: f64,
    steps: usize,
    d: impl Fn(usize) -> f64,
) -> f64 {
    for k in 0..steps {
        let frame = SensorFrame {
            values: [x],
            fresh: [true],
            stamp_ns: k as u64,
        };
        let out = ctl.step(&frame).unwrap();
        x += B * (out.command.values[0] + d(k));
    }
    x
}

#[test]
fn a_constant_disturbance_is_regulated_away_to_the_hand_computed_fixed_point() {
    let (q, r, d) = (1.0, 1e-2, 0.5);
    // Without the integrator: at rest u = −K x̂ = −d, so the plant sits near x = d/K = 0.1.
    let mut plain = OffsetFreeController::new(scalar_controller(q, r, 10.0), None).unwrap();
    let x = run(&mut plain, 0.0, 400, |_| d);
    // The filter is biased too (see below): x̂ = d/K exactly, x = x̂ + B d (1 − L)/L.
    let p = 0.5 * (q + (q * q + 4.0 * q * r).sqrt()); // prior variance: P² − qP − qr = 0
    let l = p / (p + r);
    let bias = B * d * (1.0 - l) / l;
    assert!((x - (d / K + bias)).abs() < 1e-9, "plain: x = {x}");

    // With it: z can only be at rest where x̂ = 0, and then u = −k_z z = −d, so z = d / k_z; the
    // plant itself sits where the filter's bias puts it, B d (1 − L)/L.
    let integral = IntegralAction::new(0, DT, [K_Z], f64::INFINITY).unwrap();
    let mut ctl = OffsetFreeController::new(scalar_controller(q, r, 10.0), Some(integral)).unwrap();
    let x = run(&mut ctl, 0.0, 400, |_| d);
    let z = ctl.integral().unwrap().value();
    assert!((z - d / K_Z).abs() < 1e-9, "z = {z}");
    assert!(ctl.estimator().state()[0].abs() < 1e-9);
    assert!((x - bias).abs() < 1e-9, "x = {x}, expected {bias}");
    assert!(
        bias.abs() < 0.1 * d / K,
        "the filter's bias is small beside the plain offset"
    );
    assert_eq!(ctl.integral().unwrap().frozen_steps(), 0);
}

#[test]
fn anti_windup_freezes_the_integrator_while_the_command_is_clamped() {
    let (q, r) = (1.0, 1e-2);
    // d = 0.5 beyond the 0.3 limit for 300 steps: the command is clamped, x runs away, and an
    // unguarded integrator would gather Σ dt·x, hundreds; this one stops when the clamp starts.
    let integral = IntegralAction::new(0, DT, [K_Z], f64::INFINITY).unwrap();
    let mut ctl = OffsetFreeController::new(scalar_controller(q, r, 0.3), Some(integral)).unwrap();
    let x = run(&mut ctl, 0.0, 300, |_| 0.5);
    let i = ctl.integral().unwrap();
    assert!(x > 5.0, "the plant ran away: x = {x}");
    assert!(i.frozen_steps() > 250, "{} frozen steps", i.frozen_steps());
    // Clamped from the first steps: before it, z gathered at most dt·x over a few steps.
    assert!(i.value().abs() < 0.1, "z = {}", i.value());
    // With the disturbance back within reach the loop settles where the fixed point says.
    let d = 0.2;
    let x = run(&mut ctl, x, 2000, |_| d);
    let z = ctl.integral().unwrap().value();
    assert!((z - d / K_Z).abs() < 1e-9, "z = {z}");
    let p = 0.5 * (q + (q * q + 4.0 * q * r).sqrt());
    let l = p / (p + r);
    assert!((x - B * d * (1.0 - l) / l).abs() < 1e-9, "x = {x}");
}
