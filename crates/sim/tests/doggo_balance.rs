//! Doggo balances under an LQR designed on the sim's own sampled linearization (full true
//! state, 200 Hz, the report's Q and R), and the report's 0.0241 A current deadband keeps the
//! command from settling; with backlash added it oscillates about zero. Doggo is its files
//! (robots/doggo.toml and doggo.urdf) in the generic simulation.

mod support;

use nalgebra::DMatrix;
use upright_sim::effects::{Deadband, Effect};
use upright_sim::motor_odrive::ODRIVE_DEADBAND_A;
use upright_sim::{InputEffects, RobotSim};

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

/// The LQR gain on the sampled model at 200 Hz, inputs in current (A): the file's model inputs
/// are torques, each actuator's current `scale` times its input.
fn gain() -> DMatrix<f64> {
    let config = support::robot("doggo.toml");
    let mut bot = RobotSim::new(&config).expect("Doggo's files build");
    let mut model = bot.linearize();
    for a in &config.actuators {
        let mut column = model.bd.column_mut(a.model_input);
        column /= a.scale;
    }
    let q = support::diag(&[1000.0, 1.0, 1.0, 1.0, 1.0, 1.0]);
    let r = support::diag(&[100.0, 100.0]);
    let sol = upright_core::dlqr(&model.ad, &model.bd, &q, &r).expect("stabilizable");
    assert!(sol.stability < 1.0);
    sol.k
}

fn run(k: &DMatrix<f64>, deadband: bool, backlash: Option<f64>) -> Outcome {
    let mut config = support::robot("doggo.toml");
    config.set_rate_hz(HZ);
    // The LQR on exact state recovers 0.0042 rad within the 20 A limit (robots/doggo.toml).
    config.sim.initial_pitch = 0.004;
    let mut inputs = InputEffects::default();
    if deadband {
        inputs.deadband = Some(Effect::undeclared(Deadband {
            width: ODRIVE_DEADBAND_A,
        }));
    }
    if let Some(width) = backlash {
        inputs.backlash = Some(Effect::undeclared(upright_sim::effects::Backlash { width }));
    }
    let mut bot = RobotSim::with_input_effects(&config, &inputs).expect("Doggo builds");
    let (mut max_phi, mut sq, mut phi_sq, mut n, mut crossings) = (0.0f64, [0.0; 2], 0.0, 0, 0);
    let mut sum = 0.0;
    let mut last_sign = 0.0f64;
    for _ in 0..(DURATION * HZ) as usize {
        // [θ1 θ2 φ θ̇1 θ̇2 φ̇], the report's order.
        let x = bot.plant().state();
        let phi = x[2];
        let u = support::feedback(k, &x);
        bot.advance(&u, true).expect("stays finite");
        max_phi = max_phi.max(phi.abs());
        if bot.time() > SETTLED_AFTER {
            sum += u[0];
            sq[0] += u[0] * u[0];
            sq[1] += u[1] * u[1];
            phi_sq += phi * phi;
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
