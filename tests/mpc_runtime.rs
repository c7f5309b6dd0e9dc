//! Issue #14: `[controller] kind = "mpc"` in a robot file runs the core's constrained MPC in
//! place of the LQR gain, through the same loop as `upright run`: with input-rate limits
//! (`controller.rate_limit`), state windows (`[[controller.state_bounds]]`), and on the
//! delayed-measurement filter when a sensor is late.

mod common_cli;

use common_cli::{root, Scratch};
use std::ops::Deref;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use upright::app::file_controller::{file_controller, FileController};
use upright::app::{run_inproc, LoadedRobot, RunSettings};
use upright::robot::mpc_builder::FilePlanner;
use upright::runner::LoopController;
use upright_core::{Hardware, SensorFrame};
use upright_sim::RobotSim;

/// A robot file in a scratch folder beside its URDF: the file's path, the folder removed with it
/// when the test passes (so it must outlive every load and run of the file).
struct Wheel {
    _dir: Scratch,
    path: PathBuf,
}

impl Deref for Wheel {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for Wheel {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

/// The reaction wheel with `controller` appended, in a scratch folder beside its URDF.
fn wheel_with(name: &str, controller: &str) -> Wheel {
    let dir = Scratch::new("mpc", name);
    std::fs::copy(
        root().join("robots/reaction_wheel.urdf"),
        dir.join("reaction_wheel.urdf"),
    )
    .unwrap();
    let text = std::fs::read_to_string(root().join("robots/reaction_wheel.toml")).unwrap();
    let path = dir.join("reaction_wheel.toml");
    std::fs::write(&path, format!("{text}\n{controller}\n")).unwrap();
    Wheel { _dir: dir, path }
}

fn load(path: &Path) -> Result<LoadedRobot, String> {
    LoadedRobot::from_path(path, &RunSettings::default()).map_err(|e| e.to_string())
}

#[test]
fn the_mpc_balances_the_reaction_wheel_through_its_push_within_its_limit() {
    let path = wheel_with("run", "[controller]\nkind = \"mpc\"\nhorizon = 50");
    let settings = RunSettings {
        log_dir: path.parent().unwrap().join("logs"),
        ..RunSettings::default()
    };
    let robot = LoadedRobot::from_path(&path, &settings).unwrap();
    let s = run_inproc(&robot, &settings, &AtomicBool::new(false)).unwrap();
    println!(
        "MPC: peak after the push {:.4} rad, last second {:.5} rad",
        s.balance.peak_after_push, s.balance.tail_peak
    );
    assert!(s.recovered && s.tripped_cycles == 0);
    assert!(s.balance.tail_peak < 0.005);
}

#[test]
fn far_from_upright_the_mpc_plans_within_the_limit_where_the_lqr_would_clip() {
    let wheel = wheel_with("plan", "[controller]\nkind = \"mpc\"\nhorizon = 50");
    let robot = load(&wheel).unwrap();
    let limit = robot.config.actuators[0].limit;
    let mut sim = RobotSim::new(&robot.config).unwrap();
    let (mut c, design) = file_controller::<4, 1>(&robot, &mut sim).unwrap();
    assert!(matches!(c, FileController::Mpc(_)));
    // A tilt the LQR answers with far more current than the drive has.
    let x = [0.3, 0.0, 0.0, 0.0];
    let lqr: f64 = -(0..4).map(|j| design.lqr.k[(0, j)] * x[j]).sum::<f64>();
    assert!(lqr.abs() > 2.0 * limit, "{lqr} vs {limit}");
    let mut frame = SensorFrame::<4>::default();
    for (i, s) in robot.config.sensors.iter().enumerate() {
        frame.values[i] = x[s.state.unwrap()];
    }
    frame.fresh = [true; 4];
    for _ in 0..20 {
        let out = c.cycle(&frame).unwrap();
        assert!(
            out.requested[0].abs() <= limit + 1e-9,
            "{:?}",
            out.requested
        );
        assert!(out.requested[0].signum() == lqr.signum());
    }
    let FileController::Mpc(m) = &c else {
        unreachable!()
    };
    assert!(!m.report().unconstrained, "the bound was active");
    assert_eq!(m.fallbacks(), 0, "every solve converged");
}

#[test]
fn bad_mpc_settings_are_refused_naming_the_key() {
    let e = load(&wheel_with(
        "horizon",
        "[controller]\nkind = \"mpc\"\nhorizon = 0",
    ))
    .unwrap_err();
    assert!(e.contains("controller.horizon"), "{e}");
    let e = load(&wheel_with("kind", "[controller]\nkind = \"pid\"")).unwrap_err();
    assert!(
        e.contains("pid") && e.contains("reaction_wheel.toml"),
        "{e}"
    );
}

/// The true pendulum angle's peak after the file's push and its last value, and every command
/// the controller asked for, over `seconds` of simulation.
fn fly(
    robot: &LoadedRobot,
    controller: &mut impl LoopController<4, 1>,
    seconds: f64,
) -> (f64, f64, Vec<f64>) {
    fly_wheel(robot, controller, seconds).0
}

type Flight = ((f64, f64, Vec<f64>), f64);

fn fly_wheel(
    robot: &LoadedRobot,
    controller: &mut impl LoopController<4, 1>,
    seconds: f64,
) -> Flight {
    let config = &robot.config;
    let mut sim = RobotSim::new(config).unwrap();
    let rate = *config.loop_.rate_hz.get_ref();
    let push = (config.sim.push_at_s.unwrap() * rate) as usize;
    let mut frame = SensorFrame::<4>::default();
    let (mut peak, mut commands, mut wheel) = (0.0_f64, Vec::new(), 0.0_f64);
    for cycle in 0..(seconds * rate) as usize {
        Hardware::<4, 1>::read(&mut sim, &mut frame).unwrap();
        let out = controller.cycle(&frame).unwrap();
        assert!(
            out.trip.is_none(),
            "tripped at cycle {cycle}: {:?}",
            out.trip
        );
        commands.push(out.requested[0]);
        Hardware::<4, 1>::write(&mut sim, &out.command).unwrap();
        if cycle >= push {
            peak = peak.max(sim.plant().state()[0].abs());
        }
        wheel = wheel.max(sim.plant().state()[3].abs());
    }
    ((peak, sim.plant().state()[0], commands), wheel)
}

#[test]
fn with_a_rate_limit_every_command_moves_at_most_its_rate_and_the_wheel_recovers() {
    // 1000 A/s at 500 Hz: 2 A per cycle, where the LQR's first answer to the start's 0.05 rad
    // is a jump of over 10 A.
    let wheel = wheel_with(
        "rate",
        "[controller]\nkind = \"mpc\"\nhorizon = 30\nrate_limit = [1000.0]",
    );
    let robot = load(&wheel).unwrap();
    let mut sim = RobotSim::new(&robot.config).unwrap();
    let (mut c, design) = file_controller::<4, 1>(&robot, &mut sim).unwrap();
    let lqr_first = (design.lqr.k[(0, 0)] * 0.05).abs();
    assert!(lqr_first > 4.0 * 2.0, "the LQR's first move {lqr_first} A");
    let (peak, last, commands) = fly(&robot, &mut c, 6.0);
    let mut prev = 0.0;
    let mut binding = 0;
    for (k, u) in commands.iter().enumerate() {
        let step = (u - prev).abs();
        assert!(step <= 2.0 + 1e-9, "cycle {k}: {prev} -> {u} A");
        binding += usize::from(step >= 2.0 - 1e-6);
        assert!(u.abs() <= 30.0 + 1e-9);
        prev = *u;
    }
    let FileController::Mpc(m) = &c else {
        panic!("not the MPC")
    };
    println!(
        "rate-limited MPC: peak after the push {peak:.4} rad, last {last:.5} rad, {binding} \
         cycles at the rate limit, {} fallbacks",
        m.fallbacks()
    );
    assert!(binding >= 3, "the rate limit was active");
    assert!(peak < 0.1 && last.abs() < 0.005, "{peak} {last}");
}

#[test]
fn the_mpc_plans_from_the_delayed_filter_when_a_sensor_is_late() {
    let dir = wheel_with("late", "[controller]\nkind = \"mpc\"\nhorizon = 30");
    let text = std::fs::read_to_string(&dir).unwrap();
    let from = "state = \"pendulum_angle\"\nnoise_variance = 1e-6\n";
    let to = format!("{from}rate_hz = 100.0\nlatency_s = 0.04\n");
    std::fs::write(&dir, text.replacen(from, &to, 1)).unwrap();
    let robot = load(&dir).unwrap();
    let mut sim = RobotSim::new(&robot.config).unwrap();
    let (mut c, _) = file_controller::<4, 1>(&robot, &mut sim).unwrap();
    assert!(matches!(c, FileController::MpcDelayed(_)));
    let (peak, last, commands) = fly(&robot, &mut c, 10.0);
    println!("MPC on the delayed filter: peak after the push {peak:.4} rad, last {last:.5} rad");
    // tests/delayed_measurements.rs: the LQR on the delayed filter peaks at 0.0326 rad, on the
    // plain filter (each late sample taken for the present) at 0.0445.
    assert!(peak < 0.036, "{peak}");
    assert!(last.abs() < 0.005, "{last}");
    assert!(commands.iter().all(|u| u.abs() <= 30.0 + 1e-9));
}

#[test]
fn bad_rate_limits_and_state_bounds_are_refused_naming_the_key() {
    let cases = [
        (
            "rate-len",
            "rate_limit = [1.0, 2.0]",
            "controller.rate_limit",
        ),
        (
            "rate-neg",
            "rate_limit = [-1.0]",
            "controller.rate_limit[0]",
        ),
        (
            "bound-name",
            "[[controller.state_bounds]]\nstate = \"knee\"\nmax = 0.3",
            "controller.state_bounds[0].state",
        ),
        (
            "bound-min",
            "[[controller.state_bounds]]\nstate = \"pendulum_angle\"\nmin = 0.1",
            "controller.state_bounds[0].min",
        ),
        (
            "bound-max",
            "[[controller.state_bounds]]\nstate = 1\nmax = -0.1",
            "controller.state_bounds[0].max",
        ),
        (
            "bound-none",
            "[[controller.state_bounds]]\nstate = 1",
            "controller.state_bounds[0]",
        ),
    ];
    for (name, body, key) in cases {
        let e = load(&wheel_with(
            name,
            &format!("[controller]\nkind = \"mpc\"\n{body}"),
        ))
        .unwrap_err();
        assert!(
            e.contains(key) && e.contains("reaction_wheel.toml:"),
            "{name}: {e}"
        );
    }
}

#[test]
fn a_state_window_and_a_rate_limit_reach_the_solver_in_model_units() {
    let wheel = wheel_with(
        "window",
        "[controller]\nkind = \"mpc\"\nhorizon = 30\n\n[[controller.state_bounds]]\n\
         state = \"wheel_rate\"\nmin = -18.0\nmax = 18.0\n\n[[controller.state_bounds]]\n\
         state = 0\nmax = 0.2",
    );
    let robot = load(&wheel).unwrap();
    let mut sim = RobotSim::new(&robot.config).unwrap();
    let (c, _) = file_controller::<4, 1>(&robot, &mut sim).unwrap();
    let FileController::Mpc(m) = &c else {
        panic!("not the MPC")
    };
    let FilePlanner::Plain(plain) = m.mpc() else {
        panic!("no rate limit set: the plain MPC")
    };
    let b = plain.bounds();
    let inf = f64::INFINITY;
    assert_eq!(b.x_min.as_slice(), &[-inf, -inf, -inf, -18.0]);
    assert_eq!(b.x_max.as_slice(), &[0.2, inf, inf, 18.0]);
    assert_eq!((b.u_min[0], b.u_max[0]), (-30.0, 30.0));
    // The actuator's own per-cycle rate limit (3 A) is tighter than 2000 A/s at 500 Hz (4 A).
    let text = "[controller]\nkind = \"mpc\"\nrate_limit = [2000.0]";
    let path = wheel_with("both-rates", text);
    let file = std::fs::read_to_string(&path).unwrap();
    let file = file.replacen("limit = 30.0 ", "limit = 30.0\nrate_limit = 3.0 ", 1);
    std::fs::write(&path, file).unwrap();
    let robot = load(&path).unwrap();
    let mut sim = RobotSim::new(&robot.config).unwrap();
    let (c, _) = file_controller::<4, 1>(&robot, &mut sim).unwrap();
    let FileController::Mpc(m) = &c else {
        panic!("not the MPC")
    };
    let FilePlanner::Rate(rate) = m.mpc() else {
        panic!("a rate limit set: the rate-limited MPC")
    };
    assert_eq!(rate.rate_limits()[0], 3.0);
}

/// The run of the reaction wheel file at `path`, and its log as read back.
fn run_logged(path: &Path) -> (upright::app::InprocSummary, upright::log::LogContents) {
    let settings = RunSettings {
        log_dir: path.parent().unwrap().join("logs"),
        ..RunSettings::default()
    };
    let robot = LoadedRobot::from_path(path, &settings).unwrap();
    let s = run_inproc(&robot, &settings, &AtomicBool::new(false)).unwrap();
    let log = upright::log::read_log(&s.log.path).unwrap();
    (s, log)
}

/// Each `/solver` message's (iterations, primal, dual, fallback), checked against `/timing`'s
/// cycles: one message per cycle, in order.
fn solves(log: &upright::log::LogContents) -> Vec<(f64, f64, f64, bool)> {
    let solver = &log.channels["/solver"];
    let cycles = log.channels["/timing"].column("cycle").unwrap();
    assert_eq!(
        solver.column("cycle").unwrap(),
        cycles,
        "one solve per cycle"
    );
    let column = |f: &str| solver.column(f).unwrap();
    let (it, p, d, fb) = (
        column("iterations"),
        column("primal_residual"),
        column("dual_residual"),
        column("fallback"),
    );
    (0..it.len())
        .map(|k| (it[k], p[k], d[k], fb[k] != 0.0))
        .collect()
}

#[test]
fn an_mpc_run_logs_every_solve_and_its_summary_counts_the_logged_fallbacks() {
    // From 0.3 rad the drive's limit binds: the solver iterates within its budget, and with a
    // budget of one iteration it cannot meet its tolerance and falls back.
    let text = std::fs::read_to_string(root().join("robots/reaction_wheel.toml")).unwrap();
    for (name, budget, pitch) in [("solves", 200u32, "0.3"), ("fallback", 1, "0.3")] {
        let path = wheel_with(
            name,
            &format!("[controller]\nkind = \"mpc\"\nhorizon = 20\nmax_iterations = {budget}"),
        );
        let tilted = std::fs::read_to_string(&path).unwrap().replacen(
            "initial_pitch = 0.05",
            &format!("initial_pitch = {pitch}"),
            1,
        );
        assert!(text.contains("initial_pitch = 0.05"));
        std::fs::write(&path, tilted).unwrap();
        let (s, log) = run_logged(&path);
        let rows = solves(&log);
        assert_eq!(rows.len() as u64, s.log.records);
        assert_eq!(rows.len() as u64, s.timing.cycles);
        for &(it, p, d, _) in &rows {
            assert!(it >= 0.0 && it <= f64::from(budget), "{it} iterations");
            assert!(p.is_finite() && d.is_finite(), "residuals {p} {d}");
        }
        let tally = s.solver.expect("an MPC run has a solver tally");
        let fallbacks = rows.iter().filter(|r| r.3).count() as u64;
        let most = rows.iter().map(|r| r.0).fold(0.0, f64::max);
        println!(
            "{name}: {} cycles, {fallbacks} fallbacks, at most {most} iterations",
            rows.len()
        );
        assert_eq!(tally.fallbacks, fallbacks);
        assert_eq!(f64::from(tally.max_iterations), most);
        let text = s.to_string();
        assert!(text.contains(&format!("{fallbacks} fallbacks")), "{text}");
        let first = text.lines().next().unwrap_or_default();
        assert!(first.contains(", MPC on the LQR (closed-loop"), "{first}");
        if budget == 1 {
            assert!(
                fallbacks > 0,
                "one iteration cannot meet the tolerance on a binding bound"
            );
        } else {
            assert_eq!(fallbacks, 0);
            assert!(most >= 1.0, "the bound was active: the solver iterated");
        }
    }
}

#[test]
fn an_lqr_run_logs_no_solver_channel() {
    let (s, log) = run_logged(&wheel_with("lqr", ""));
    assert!(s.solver.is_none());
    let text = s.to_string();
    let first = text.lines().next().unwrap_or_default();
    assert!(
        first.contains(", LQR (closed-loop") && !first.contains("MPC"),
        "{first}"
    );
    assert!(!log.channels.contains_key("/solver"));
    let topics: Vec<&str> = log.channels.keys().map(String::as_str).collect();
    assert_eq!(
        topics,
        [
            "/command",
            "/estimate",
            "/log_stats",
            "/safety",
            "/sensors",
            "/timing"
        ]
    );
}
