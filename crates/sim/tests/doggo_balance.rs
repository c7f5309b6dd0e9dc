//! Doggo balances under an LQR designed on the sim's own sampled linearization (full true
//! state, 200 Hz, the report's Q and R), and the report's 0.0241 A current deadband keeps the
//! command from settling; with backlash added it oscillates about zero.

mod support;

use nalgebra::{DMatrix, DVector};
use upright_core::CommandFrame;
use upright_sim::doggo_model::doggo_discrete_model;
use upright_sim::effects::{Deadband, Effect};
use upright_sim::motor_odrive::{AMPS_PER_NM, ODRIVE_DEADBAND_A};
use upright_sim::{Doggo, DoggoConfig, DoggoState};

const HZ: f64 = 200.0;
const DURATION: f64 = 6.0;
/// Statistics are taken after the initial transient.
const SETTLED_AFTER: f64 = 3.0;

struct Outcome {
    max_phi: f64,
    /// RMS of the knee and hip currents over the settled window (A).
    command_rms: [f64; 2],
    /// Zero crossings per second of the knee current over the settled window.
    crossings_per_s: f64,
    /// RMS of φ over the settled window (rad).
    phi_rms: f64,
    /// Mean of the knee current over the settled window (A).
    knee_mean: f64,
}

fn gain() -> DMatrix<f64> {
    let mut bot = Doggo::doggo(&DoggoConfig::default()).expect("default Doggo builds");
    let model = doggo_discrete_model(bot.plant_mut(), 1.0 / HZ, AMPS_PER_NM);
    let q = DMatrix::from_diagonal(&DVector::from_vec(vec![1000.0, 1.0, 1.0, 1.0, 1.0, 1.0]));
    let r = DMatrix::from_diagonal(&DVector::from_vec(vec![100.0, 100.0]));
    let sol = upright_core::dlqr(&model.ad, &model.bd, &q, &r).expect("stabilizable");
    assert!(sol.stability < 1.0);
    sol.k
}

fn run(k: &DMatrix<f64>, deadband: bool, backlash: Option<f64>) -> Outcome {
    let mut config = DoggoConfig {
        control_hz: HZ,
        // The LQR on exact state recovers 0.0051 rad within the 20 A limit (doggo_bent_leg.rs).
        initial: DoggoState {
            phi: 0.004,
            ..DoggoState::default()
        },
        ..DoggoConfig::default()
    };
    if deadband {
        for input in &mut config.inputs {
            input.deadband = Some(Effect::undeclared(Deadband {
                width: ODRIVE_DEADBAND_A,
            }));
        }
    }
    if let Some(width) = backlash {
        for input in &mut config.inputs {
            input.backlash = Some(Effect::undeclared(upright_sim::effects::Backlash { width }));
        }
    }
    let mut bot = Doggo::doggo(&config).expect("Doggo builds");
    let (mut max_phi, mut sq, mut phi_sq, mut n, mut crossings) = (0.0f64, [0.0; 2], 0.0, 0, 0);
    let mut sum = 0.0;
    let mut last_sign = 0.0f64;
    for _ in 0..(DURATION * HZ) as usize {
        let s = bot.plant().state();
        let x = [
            s.theta[0],
            s.theta[1],
            s.phi,
            s.theta_rate[0],
            s.theta_rate[1],
            s.phi_rate,
        ];
        let u = support::feedback(k, &x);
        bot.step(&CommandFrame {
            values: [u[0], u[1]],
            enable: true,
        })
        .expect("stays finite");
        max_phi = max_phi.max(s.phi.abs());
        if bot.time() > SETTLED_AFTER {
            sum += u[0];
            sq[0] += u[0] * u[0];
            sq[1] += u[1] * u[1];
            phi_sq += s.phi * s.phi;
            n += 1;
            if u[0].signum() != last_sign && last_sign != 0.0 {
                crossings += 1;
            }
            last_sign = u[0].signum();
        }
    }
    let n = n as f64;
    Outcome {
        max_phi,
        command_rms: [(sq[0] / n).sqrt(), (sq[1] / n).sqrt()],
        crossings_per_s: crossings as f64 / (DURATION - SETTLED_AFTER),
        phi_rms: (phi_sq / n).sqrt(),
        knee_mean: sum / n,
    }
}

/// The report: "drivetrain backlash and a control deadband caused large oscillations about
/// zero". Play of 0.05 A in the command path stands for the backlash.
const BACKLASH_A: f64 = 0.05;

#[test]
fn balances_and_the_deadband_keeps_the_command_from_settling() {
    let k = gain();
    let clean = run(&k, false, None);
    let dead = run(&k, true, None);
    let both = run(&k, true, Some(BACKLASH_A));
    for (name, o) in [
        ("no deadband", &clean),
        ("0.0241 A deadband", &dead),
        ("deadband + 0.05 A backlash", &both),
    ] {
        println!(
            "{name}: max |φ| {:.4} rad, settled φ rms {:.2e} rad, current rms [{:.2e}, {:.2e}] A, knee mean {:.2e} A, knee zero crossings {:.1}/s",
            o.max_phi, o.phi_rms, o.command_rms[0], o.command_rms[1], o.knee_mean, o.crossings_per_s
        );
    }
    for o in [&clean, &dead, &both] {
        assert!(o.max_phi < 0.15, "fell: {}", o.max_phi);
    }
    // Without the deadband the loop settles: the command decays to (numerically) nothing.
    assert!(clean.command_rms[0] < 1e-3, "{:?}", clean.command_rms);
    // With it, the loop cannot settle at zero: the command stays above the deadband.
    assert!(
        dead.command_rms[0] > ODRIVE_DEADBAND_A,
        "{:?}",
        dead.command_rms
    );
    // With backlash too, the command oscillates about zero.
    assert!(both.crossings_per_s > 1.0, "{}", both.crossings_per_s);
    assert!(both.knee_mean.abs() < 0.5 * both.command_rms[0]);
}
