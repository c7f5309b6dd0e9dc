//! Robots that exist only as files: each is built from its TOML and URDF, its LQR designed on the
//! simulation's own sampled linearization, and run in lockstep for 10 s with the file's push.

use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, DVector};
use upright_core::dlqr;
use upright_robot::RobotConfig;
use upright_sim::RobotSim;

mod support;

fn robot(file: &str) -> RobotConfig {
    let path: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(file);
    RobotConfig::from_path(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn diag(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_column_slice(v))
}

/// The LQR gain on the simulation's own sampled model.
fn gain(config: &RobotConfig, sim: &mut RobotSim) -> DMatrix<f64> {
    let model = sim.linearize();
    let q = diag(config.lqr.q_diag.get_ref());
    let r = diag(config.lqr.r_diag.get_ref());
    dlqr(&model.ad, &model.bd, &q, &r)
        .unwrap_or_else(|e| panic!("{e:?}"))
        .k
}

/// Largest |tilt| after the push and |tilt| at the end of a 10 s run under full-state LQR
/// (every state is measured by one sensor in these files).
fn run(config: &RobotConfig) -> (f64, f64) {
    let mut sim = RobotSim::new(config).unwrap();
    let k = gain(config, &mut sim);
    let n = config.states.len();
    let tilt = config
        .sensors
        .iter()
        .position(|s| Some(&s.name) == config.safety.tilt_channel.as_ref())
        .unwrap();
    let (mut values, mut fresh) = (vec![0.0; sim.sensors()], vec![false; sim.sensors()]);
    let rate = *config.loop_.rate_hz.get_ref();
    let push = (config.sim.push_at_s.unwrap() * rate) as usize;
    let mut peak = 0.0_f64;
    for cycle in 0..(10.0 * rate) as usize {
        sim.read_into(&mut values, &mut fresh).unwrap();
        if cycle >= push {
            peak = peak.max(values[tilt].abs());
        }
        let mut x = DVector::zeros(n);
        for (s, v) in config.sensors.iter().zip(&values) {
            x[s.state.unwrap()] = *v;
        }
        let u = -&k * x;
        let command: Vec<f64> = config
            .actuators
            .iter()
            .map(|a| (u[a.model_input] * a.scale).clamp(-a.limit, a.limit))
            .collect();
        sim.advance(&command, true).unwrap();
    }
    sim.read_into(&mut values, &mut fresh).unwrap();
    (peak, values[tilt].abs())
}

#[test]
fn the_reaction_wheel_balances_through_a_push() {
    let (peak, end) = run(&robot("reaction_wheel.toml"));
    println!("reaction wheel: peak {peak:.4} rad after the push, {end:.5} rad at 10 s");
    assert!(peak > 0.005 && peak < 0.3, "{peak}");
    assert!(end < 0.005, "{end}");
}

#[test]
fn the_cartpole_balances_through_a_push() {
    let (peak, end) = run(&robot("cartpole.toml"));
    println!("cart-pole: peak {peak:.4} rad after the push, {end:.5} rad at 10 s");
    assert!(peak > 0.005 && peak < 0.3, "{peak}");
    assert!(end < 0.005, "{end}");
}

/// The growth rate (1/s) of the sampled model's unstable mode: ln|λ| / dt.
fn growth_rate(config: &RobotConfig) -> f64 {
    let mut sim = RobotSim::new(config).unwrap();
    let model = sim.linearize();
    let largest = model
        .ad
        .complex_eigenvalues()
        .iter()
        .map(|l| l.norm())
        .fold(0.0, f64::max);
    largest.ln() / model.dt
}

#[test]
fn the_reaction_wheel_falls_as_its_rigid_body_mechanics_say() {
    // Pendulum 0.40 kg with its centre of mass 0.172 m up (I_c = 0.00141 kg·m²), wheel 0.20 kg
    // at 0.20 m spinning freely (its own spin inertia does not resist the fall):
    // λ² = (m_p l_p + m_w l_w) g / (I_c + m_p l_p² + m_w l_w²).
    let torque = (0.40 * 0.172 + 0.20 * 0.20) * 9.81;
    let inertia = 0.00141 + 0.40 * 0.172_f64.powi(2) + 0.20 * 0.20_f64.powi(2);
    let analytic = (torque / inertia).sqrt();
    let sim = growth_rate(&robot("reaction_wheel.toml"));
    println!("reaction wheel: sim {sim:.4} 1/s, analytic {analytic:.4} 1/s");
    assert!((sim / analytic - 1.0).abs() < 0.005, "{sim} vs {analytic}");
}

#[test]
fn the_cartpole_falls_as_its_rigid_body_mechanics_say() {
    // Cart M = 0.60 kg free on its rail, pole m = 0.15 kg with its centre of mass l = 0.25 m up
    // (I_c = 0.003125 kg·m²): λ² = m l g (M + m) / ((M + m)(I_c + m l²) − m² l²).
    let (cart, m, l, ic): (f64, f64, f64, f64) = (0.60, 0.15, 0.25, 0.003125);
    let analytic =
        (m * l * 9.81 * (cart + m) / ((cart + m) * (ic + m * l * l) - (m * l).powi(2))).sqrt();
    let sim = growth_rate(&robot("cartpole.toml"));
    println!("cart-pole: sim {sim:.4} 1/s, analytic {analytic:.4} 1/s");
    assert!((sim / analytic - 1.0).abs() < 0.005, "{sim} vs {analytic}");
}

#[test]
fn a_sensor_samples_at_its_own_rate_and_delivers_after_its_latency() {
    // The pendulum's encoder read at 100 Hz under the 500 Hz loop, 20 ms late (10 cycles).
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/reaction_wheel.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let from = "state = \"pendulum_angle\"\nnoise_variance = 1e-6\n";
    assert!(text.contains(from));
    let to = format!("{from}rate_hz = 100.0\nlatency_s = 0.02\n");
    let config = RobotConfig::from_str_at(&text.replacen(from, &to, 1), &path).unwrap();
    let mut sim = RobotSim::new(&config).unwrap();
    let (mut values, mut fresh) = (vec![0.0; sim.sensors()], vec![false; sim.sensors()]);
    let mut truth = Vec::new();
    let mut delivered = Vec::new();
    for k in 0..500 {
        truth.push(sim.plant().state()[0]);
        sim.read_into(&mut values, &mut fresh).unwrap();
        if fresh[0] {
            delivered.push((k, values[0]));
        }
        sim.advance(&[0.0], false).unwrap();
    }
    // 100 samples a second, each the angle of 10 cycles before, on the 100 Hz grid.
    assert!((98..=100).contains(&delivered.len()), "{}", delivered.len());
    for &(k, value) in &delivered {
        assert!(k >= 10, "nothing arrives before the latency: cycle {k}");
        let sampled = truth[k - 10];
        assert!(
            (value - sampled).abs() < 1e-12,
            "cycle {k}: {value} vs {sampled}"
        );
        assert_eq!((k - 10) % 5, 0, "sampled on the 100 Hz grid: cycle {k}");
    }
    // The other sensors stay at the loop's rate with no delay.
    assert!(fresh[1] && fresh[2] && fresh[3]);
}

/// Bbot from its files alone: the floating base on two wheels built from bbot.urdf by the
/// generic simulation, against Bbot in closed form (the wheeled inverted pendulum with the
/// servos' back-EMF and voltage lag, on the simulation's rolling radius; MuJoCo confirms the
/// same eigenvalues, see mujoco_comparison.rs).
#[test]
fn bbot_from_its_files_has_the_closed_form_dynamics() {
    let config = robot("bbot.toml");
    let mut sim = RobotSim::new(&config).unwrap();
    let model = sim.linearize();
    let mut eig: Vec<f64> = model
        .ad
        .complex_eigenvalues()
        .iter()
        .map(|l| l.norm().ln() / model.dt)
        .collect();
    eig.sort_by(f64::total_cmp);
    let reference = support::closed_form_bbot(support::rolling_radius(&sim, "wheel_left"));
    let mut want: Vec<f64> = reference
        .a
        .complex_eigenvalues()
        .iter()
        .map(|l| l.re)
        .collect();
    want.sort_by(f64::total_cmp);
    println!("files: {eig:?}\nclosed form: {want:?}");
    // The simulation adds the servo's back-EMF and voltage lag analytically to the mechanics
    // probed on the physics (rapier's implicit motor, sampled as it runs, would read -1364 1/s
    // for the electrical mode and 6.32 for the tilt mode; see the sim's design_model.rs).
    let (files, closed) = (eig[eig.len() - 1], want[want.len() - 1]);
    assert!((files / closed - 1.0).abs() < 0.03, "{files} vs {closed}");
    assert!(
        eig.iter().filter(|&&l| l > 1e-3).count() == 1,
        "one unstable mode: {eig:?}"
    );
}

/// Bbot from its files balances through its push under full-state LQR on the sampled model
/// (the true state fed back: its wheel angle has no sensor).
#[test]
fn bbot_from_its_files_balances_through_its_push() {
    let config = robot("bbot.toml");
    let mut sim = RobotSim::new(&config).unwrap();
    let k = gain(&config, &mut sim);
    let rate = *config.loop_.rate_hz.get_ref();
    let push = (config.sim.push_at_s.unwrap() * rate) as usize;
    let mut peak = 0.0_f64;
    for cycle in 0..(10.0 * rate) as usize {
        let x = DVector::from_vec(sim.plant().state());
        if cycle >= push {
            peak = peak.max(x[1].abs());
        }
        let u = (-&k * x)[0].clamp(-885.0, 885.0);
        sim.advance(&[u, u], true).unwrap();
    }
    let end = sim.plant().state()[1].abs();
    println!("bbot from files: peak {peak:.4} rad after the push, {end:.5} rad at 10 s");
    assert!(peak > 0.005 && peak < 0.3, "{peak}");
    assert!(end < 0.005, "{end}");
}

/// The reaction wheel with its pendulum's angle written as the pitch of the `pendulum` link
/// instead of the `pivot` joint's coordinate: on a fixed planar chain the two are the same
/// state, so the sampled models are equal.
#[test]
fn a_links_pitch_on_a_fixed_chain_stands_for_its_unnamed_joint() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/reaction_wheel.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let joint = |q: &str| format!("name = \"pendulum_{q}\"\njoint = \"pivot\"\n");
    let link = |q: &str| format!("name = \"pendulum_{q}\"\nlink = \"pendulum\"\n");
    assert!(text.contains(&joint("angle")) && text.contains(&joint("rate")));
    // The pivot's encoder binds a joint state on the hardware; this is about the simulation.
    let encoder =
        "[[backend.encoders]]\nname = \"pivot_encoder\"\njoint = \"pivot\"\nboard = 0\naxis = 1\n";
    assert!(text.contains(encoder));
    let edited = text
        .replacen(encoder, "", 1)
        .replacen(&joint("angle"), &link("angle"), 1)
        .replacen(&joint("rate"), &link("rate"), 1);
    let by_link = RobotConfig::from_str_at(&edited, &path).unwrap_or_else(|e| panic!("{e}"));
    let by_joint = robot("reaction_wheel.toml");
    let a = RobotSim::new(&by_joint).unwrap().linearize();
    let b = RobotSim::new(&by_link).unwrap().linearize();
    let worst = (&a.ad - &b.ad).abs().max().max((&a.bd - &b.bd).abs().max());
    println!("largest difference between the models: {worst:e}");
    assert!(worst < 1e-9, "{worst}");
    // With the wheel's angle given as the pendulum's pitch as well, the wheel joint has no
    // position state: refused, naming it.
    let two = edited.replacen(
        "joint = \"wheel\"\nquantity = \"position\"",
        "link = \"pendulum\"\nquantity = \"position\"",
        1,
    );
    assert_ne!(two, edited);
    let e = RobotConfig::from_str_at(&two, &path)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("reaction_wheel.toml:") && e.contains("joint `wheel` has no position state"),
        "{e}"
    );
}

/// The design model Bbot's files give is its mechanics (as the simulation probes them, checked
/// against the closed form in linearization.rs) with the servos appended in closed form, held
/// over the same 1 ms period: every mode of the sampled model within 0.5 % (the wheel angle's
/// integrator, at zero, within 1e-3 1/s). The back-EMF-damped tilt mode is MuJoCo's (6.48 1/s,
/// see mujoco_comparison.rs).
#[test]
fn bbot_from_its_files_designs_on_its_mechanics_with_the_servos_appended() {
    let config = robot("bbot.toml");
    let mut sim = RobotSim::new(&config).unwrap();
    let model = sim.linearize();
    let rates = |ad: &DMatrix<f64>| {
        let mut e: Vec<f64> = ad
            .complex_eigenvalues()
            .iter()
            .map(|l| l.norm().ln() / model.dt)
            .collect();
        e.sort_by(f64::total_cmp);
        e
    };
    let files = rates(&model.ad);
    let reference = support::with_bbot_servos(&support::simulated_bbot_mechanics(&mut sim));
    let (ad, bd) =
        upright_core::zoh::<nalgebra::Dyn, nalgebra::Dyn>(&reference.a, &reference.b, model.dt)
            .unwrap();
    let closed = rates(&ad);
    println!("files: {files:?}\nservos appended: {closed:?}");
    assert_eq!(files.len(), closed.len());
    for (f, d) in files.iter().zip(&closed) {
        let close = if d.abs() < 1e-2 {
            (f - d).abs() < 1e-3
        } else {
            (f / d - 1.0).abs() < 0.005
        };
        assert!(close, "{f} vs {d}: {files:?} against {closed:?}");
    }
    // The input matrices agree too (the controller's gain depends on both).
    for (f, d) in model.bd.iter().zip(bd.iter()) {
        assert!(
            (f - d).abs() <= 0.005 * bd.abs().max(),
            "{} vs {}",
            model.bd,
            bd
        );
    }
}

/// What the simulation adds to the robot its files describe is on record for the log: Bbot's
/// body with its centre of mass shifted (a disturbance the design is not told of) and its
/// sensors' declared noise; the files as they are add nothing.
#[test]
fn the_effects_a_robot_file_asks_the_simulation_for_are_on_record() {
    let config = robot("bbot.toml");
    assert!(RobotSim::new(&config).unwrap().records().is_empty());
    let mut shifted = config.clone();
    shifted.sim.com_offset = Some([0.005, 0.0, 0.0]);
    shifted.sim.sensor_noise = true;
    let sim = RobotSim::new(&shifted).unwrap();
    let offset: Vec<_> = sim
        .records()
        .iter()
        .filter(|r| r.kind == "com_offset")
        .collect();
    assert_eq!(offset.len(), 1, "{:?}", sim.records());
    assert_eq!(offset[0].target, "body");
    assert!(!offset[0].declared);
    assert!(offset[0].parameters.contains(&("x", 0.005)));
    let noisy = sim.records().iter().filter(|r| r.declared).count();
    assert_eq!(noisy, config.sensors.len(), "{:?}", sim.records());
}
