//! The finite-difference linearizations against physics worked out by hand, and Doggo's beside
//! the report's matrices. Each robot is its files (robots/*.toml) in the generic simulation.

mod support;

use nalgebra::DMatrix;
use upright_sim::{LinearModel, RobotSim};

/// The report's A (6 × 6, row-major).
const REPORT_A: [[f64; 6]; 6] = [
    [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    [125.0, 125.0, -33.0, 0.0, 0.0, 0.0],
    [125.0, 125.0, -33.0, 0.0, 0.0, 0.0],
    [64.0, 64.0, 0.0, 0.0, 0.0, 0.0],
];

/// The report's B (6 × 2, row-major).
const REPORT_B: [[f64; 2]; 6] = [
    [0.0, 0.0],
    [0.0, 0.0],
    [0.0, 0.0],
    [41.0, 39.0],
    [39.0, 41.0],
    [22.0, 22.0],
];

/// Rows θ̈1, θ̈2, φ̈ of the simulation's model (torque inputs) beside the report's.
fn print_beside_the_report(sim: &LinearModel) {
    println!(
        "row     | sim A [θ1 θ2 φ]            sim B [u1 u2]     | report A [θ1 θ2 φ]   report B"
    );
    for (r, name) in ["θ̈1", "θ̈2", "φ̈"].iter().enumerate() {
        let i = r + 3;
        println!(
            "{name:<7} | {:8.2} {:8.2} {:8.2}   {:7.2} {:7.2}   | {:6.0} {:6.0} {:6.0}   {:4.0} {:4.0}",
            sim.a[(i, 0)],
            sim.a[(i, 1)],
            sim.a[(i, 2)],
            sim.b[(i, 0)],
            sim.b[(i, 1)],
            REPORT_A[i][0],
            REPORT_A[i][1],
            REPORT_A[i][2],
            REPORT_B[i][0],
            REPORT_B[i][1],
        );
    }
}

/// Bbot with free wheels (no motor) is a wheeled inverted pendulum; with φ the absolute wheel
/// angle and ψ the pitch, M = [[(m_b + 2m_w) r² + 2I_w, m_b r l], [m_b r l, I_b + m_b l²]] and
/// gravity m_b g l ψ. The sim's rows are in (θ = φ − ψ, ψ).
#[test]
fn bbot_mechanics_match_the_wheeled_pendulum() {
    let mut bot = RobotSim::new(&support::robot("bbot.toml")).expect("Bbot's files build");
    // The soft contact sinks the wheel a little: the rolling radius is the axle height.
    let world = bot.plant().world();
    let r = world
        .body(world.link("wheel_left").expect("wheel_left"))
        .translation()
        .z as f64;
    // x = [θ, ψ, θ̇, ψ̇, V], u = a torque τ on each wheel.
    let model = support::simulated_bbot_mechanics(&mut bot);
    let (mb, mw, iw, ib, l, g) = (1.2, 0.05, 4e-5, 0.005, 0.10, 9.81);
    let m = DMatrix::from_row_slice(
        2,
        2,
        &[
            (mb + 2.0 * mw) * r * r + 2.0 * iw,
            mb * r * l,
            mb * r * l,
            ib + mb * l * l,
        ],
    );
    let minv = m.try_inverse().expect("positive definite");
    // Gravity column (∂/∂ψ) and torque column (+τ on each wheel, −2τ on the body), in (φ, ψ).
    let grav = &minv * DMatrix::from_column_slice(2, 1, &[0.0, mb * g * l]);
    let torque = &minv * DMatrix::from_column_slice(2, 1, &[2.0, -2.0]);
    let expected = [
        (model.a[(2, 1)], grav[0] - grav[1], "θ̈/ψ"),
        (model.a[(3, 1)], grav[1], "ψ̈/ψ"),
        (model.b[(2, 0)], torque[0] - torque[1], "θ̈/τ"),
        (model.b[(3, 0)], torque[1], "ψ̈/τ"),
    ];
    for (sim, hand, name) in expected {
        let err = (sim - hand).abs() / hand.abs();
        println!(
            "{name}: sim {sim:.2}, by hand {hand:.2} ({:.2} %)",
            100.0 * err
        );
        assert!(err < 0.03, "{name}");
    }
}

#[test]
fn doggo_linearization_is_an_underactuated_inverted_pendulum() {
    let mut bot = RobotSim::new(&support::robot("doggo.toml")).expect("Doggo's files build");
    // The continuous model about the standing posture its holding current holds, torque inputs.
    let sim = bot.continuous_model();
    print_beside_the_report(&sim);
    let a = &sim.a;
    assert_eq!(a.view((0, 3), (3, 3)), DMatrix::identity(3, 3));
    let unstable = a
        .complex_eigenvalues()
        .iter()
        .filter(|e| e.re > 1.0)
        .count();
    assert!(unstable >= 1, "upright must be unstable");
    assert_eq!(sim.b.view((3, 0), (3, 2)).rank(1e-9), 2);
    // The sampled model has the same instability at the control rate.
    let d = bot.linearize();
    assert_eq!(d.dt, 0.005);
    let rho =
        d.ad.complex_eigenvalues()
            .iter()
            .map(|e| e.norm())
            .fold(0.0, f64::max);
    println!("sampled model at 200 Hz: spectral radius {rho:.4}");
    assert!(rho > 1.0);
}
