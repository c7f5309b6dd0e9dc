//! Issue #15: does Doggo balance under its report's conditions, and what is the cheapest change
//! that makes it? Doggo from its files (`robots/doggo_report_conditions.toml`: the bent leg,
//! MoCap φ at 100 Hz, 50 ms late, 1.5 % lost, the ODrives' 20 A of which the knee's hold takes
//! 10.28, the 0.0241 A deadband, the sensors' noise) runs in the runtime's own loop: the
//! lockstep simulation of the file (`RobotSim`) and the file's controller (`file_controller`:
//! the report's Q and R, the delayed-measurement Kalman filter when a sensor is late, the
//! safety layer), for 10 s with a 0.01 N·s push on the body at 3 s. A run balances when the
//! safety layer never trips, |φ| stays within the 0.4 rad tilt limit and the last second's
//! largest |φ| is under 0.05 rad.
//!
//! Each condition is the file with a few keys edited, run on a battery of seeds (the seed
//! draws the sensors' noise and the MoCap's lost packets) and reported as the rate that
//! balances. The default test runs `TEST_SEEDS` seeds of the report's conditions and of the
//! cheapest change that balances; `cargo test --test doggo_balance_study -- --ignored
//! --nocapture` runs every condition on the `STUDY_SEEDS` battery of BENCHMARKS.md.

use std::path::PathBuf;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use upright::app::file_controller::file_controller;
use upright::app::{LoadedRobot, RunSettings};
use upright::runner::{run_loop, Pace, RealtimeOptions, RunOptions};
use upright_core::{CommandFrame, SensorFrame};
use upright_sim::RobotSim;

/// Seeds per condition in the test.
const TEST_SEEDS: u64 = 10;
/// Seeds per condition in the study of BENCHMARKS.md.
const STUDY_SEEDS: u64 = 20;
/// Simulated time per run (s).
const DURATION_S: f64 = 10.0;
/// Largest |φ| over the last second of a run that balanced (rad).
const SETTLED: f64 = 0.05;

/// A key edit: `from` (text of the file) becomes `to`.
type Edit = (&'static str, &'static str);

/// The MoCap's rate, latency and loss.
const MOCAP: &str = "rate_hz = 100.0\nlatency_s = 0.05\nloss = 0.015\n";
const LATENCY: &str = "latency_s = 0.05\n";
const KNEE_LIMIT: &str = "limit = 9.72\n";
const HIP_LIMIT: &str = "limit = 20.0\n";
const DEADBAND: &str = "undeclared_deadband = 0.0241\n";
const NOISE: &str = "sensor_noise = true";
const PROCESS_NOISE: &str = "process_noise_diag = [1e-5, 1e-5, 1e-5, 1e-4, 1e-4, 1e-4]";
const GYRO_AT: &str = "[[actuators]]\nname = \"current_knee\"";

/// What a condition changes in the file.
mod edits {
    use super::*;
    /// No MoCap latency.
    pub const NO_LATENCY: Edit = (LATENCY, "");
    /// MoCap sampled at the loop's 200 Hz.
    pub const MOCAP_AT_LOOP_RATE: Edit = ("rate_hz = 100.0\n", "");
    /// No lost MoCap packets.
    pub const NO_LOSS: Edit = ("loss = 0.015\n", "");
    /// No deadband on the drives.
    pub const NO_DEADBAND: Edit = (DEADBAND, "");
    /// Exact sensors.
    pub const EXACT: Edit = (NOISE, "sensor_noise = false");
    /// ODrive current_lim 40 A: 29.72 A about the knee's hold, 40 A on the hip.
    pub const AMPS_40: [Edit; 2] = [
        (KNEE_LIMIT, "limit = 29.72\n"),
        (HIP_LIMIT, "limit = 40.0\n"),
    ];
    /// The measured deadband compensated by the actuator maps (a config key).
    pub const COMPENSATE: [Edit; 2] = [
        (KNEE_LIMIT, "limit = 9.72\ndeadband_compensation = 0.0241\n"),
        (HIP_LIMIT, "limit = 20.0\ndeadband_compensation = 0.0241\n"),
    ];
    /// The estimator trusts its model 100 times more (a config key).
    pub const TRUST_MODEL: Edit = (
        PROCESS_NOISE,
        "process_noise_diag = [1e-7, 1e-7, 1e-7, 1e-6, 1e-6, 1e-6]",
    );
    /// MoCap over a wire: 200 Hz, 10 ms, nothing lost.
    pub const WIRED_MOCAP: Edit = (MOCAP, "latency_s = 0.01\n");
    /// φ from an IMU on the body at the loop rate, on time (its fused pitch).
    pub const IMU: Edit = (MOCAP, "");
    /// The IMU's gyro measuring φ̇ too.
    pub const GYRO: Edit = (
        GYRO_AT,
        "[[sensors]]\nname = \"gyro\"\nstate = \"phi_rate\"\nnoise_variance = 1e-5\n\n[[actuators]]\nname = \"current_knee\"",
    );
}

/// One condition: a name and the edits that make it from the file.
struct Condition {
    name: &'static str,
    edits: Vec<Edit>,
}

fn condition(name: &'static str, edits: &[&[Edit]]) -> Condition {
    Condition {
        name,
        edits: edits.concat(),
    }
}

/// The software changes every hardware candidate gets (both are keys of the file).
fn software() -> Vec<Edit> {
    [&edits::COMPENSATE[..], &[edits::TRUST_MODEL]].concat()
}

/// The report's conditions, each single one relaxed, the software changes, and the hardware
/// candidates (on top of the software changes), in that order.
fn conditions() -> Vec<Condition> {
    use edits::*;
    let sw = software();
    vec![
        condition("report's conditions", &[]),
        condition("no MoCap latency", &[&[NO_LATENCY]]),
        condition("MoCap at 200 Hz", &[&[MOCAP_AT_LOOP_RATE]]),
        condition("no lost MoCap packets", &[&[NO_LOSS]]),
        condition("no deadband", &[&[NO_DEADBAND]]),
        condition("exact sensors", &[&[EXACT]]),
        condition("40 A current limit", &[&AMPS_40]),
        condition("software: deadband compensated, model trusted", &[&sw]),
        condition("software + 40 A", &[&sw, &AMPS_40]),
        condition(
            "software + wired MoCap (200 Hz, 10 ms)",
            &[&sw, &[WIRED_MOCAP]],
        ),
        condition(
            "software + wired MoCap + 40 A",
            &[&sw, &[WIRED_MOCAP], &AMPS_40],
        ),
        condition("body IMU and gyro, no software change", &[&[IMU, GYRO]]),
        condition(
            "software + gyro on the body (φ from the MoCap as reported)",
            &[&sw, &[GYRO]],
        ),
        condition("software + body IMU", &[&sw, &[IMU]]),
        condition("software + body IMU and gyro", &[&sw, &[IMU, GYRO]]),
        condition("software + body IMU + 40 A", &[&sw, &[IMU], &AMPS_40]),
        condition(
            "software + body IMU and gyro + 40 A",
            &[&sw, &[IMU, GYRO], &AMPS_40],
        ),
    ]
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The study's file with `edits` applied, in a scratch folder beside a copy of the URDF.
fn robot(tag: usize, edits: &[Edit]) -> LoadedRobot {
    let dir =
        std::env::temp_dir().join(format!("upright-doggo-study-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(root().join("robots/doggo.urdf"), dir.join("doggo.urdf")).unwrap();
    let file = root().join("robots/doggo_report_conditions.toml");
    let mut text = std::fs::read_to_string(file).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "the file has no `{from}`");
        text = text.replacen(from, to, 1);
    }
    let path = dir.join("doggo_report_conditions.toml");
    std::fs::write(&path, text).unwrap();
    LoadedRobot::from_path(&path, &RunSettings::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// What one seeded run did.
#[derive(Clone, Copy, Debug)]
struct Outcome {
    /// Stood the whole run, settled at the end.
    balanced: bool,
    /// When it fell (s): the safety layer tripped or |φ| passed the tilt limit.
    fell_at: Option<f64>,
    /// Cycles with a command at its limit.
    clipped: usize,
}

/// Runs `robot` with seed `seed` in lockstep with its file's controller.
fn run(robot: &LoadedRobot, seed: u64) -> Outcome {
    match robot.config.sensors.len() {
        5 => run_sized::<5>(robot, seed),
        6 => run_sized::<6>(robot, seed),
        n => panic!("{n} sensors"),
    }
}

fn run_sized<const NY: usize>(robot: &LoadedRobot, seed: u64) -> Outcome {
    let mut robot = robot.clone();
    robot.config.sim.seed = seed;
    let config = &robot.config;
    let mut sim = RobotSim::new(config).unwrap();
    let (mut controller, _) = file_controller::<NY, 2>(&robot, &mut sim).unwrap();
    let mut sim = RobotSim::new(config).unwrap();
    let rate = *config.loop_.rate_hz.get_ref();
    let tilt_limit = config.safety.tilt_limit.unwrap();
    let limits: Vec<f64> = config.actuators.iter().map(|a| a.limit).collect();
    let cycles = (DURATION_S * rate).round() as u64;
    let options = RunOptions {
        pace: Pace::Lockstep,
        period: Duration::from_secs_f64(1.0 / rate),
        cycles,
        realtime: RealtimeOptions::default(),
    };
    // A fall ends the run: the rest would only be the motors off.
    let stop = AtomicBool::new(false);
    let (mut fell_at, mut tail, mut clipped) = (None, 0.0_f64, 0);
    let observe =
        |cycle: u64, sim: &mut RobotSim, _: &SensorFrame<NY>, command: &CommandFrame<2>| {
            let phi = sim.plant().state()[2];
            if cycle + rate as u64 >= cycles {
                tail = tail.max(phi.abs());
            }
            let at_limit = command.values.iter().zip(&limits);
            if at_limit
                .filter(|(u, l)| u.abs() >= **l * (1.0 - 1e-9))
                .count()
                > 0
            {
                clipped += 1;
            }
            if fell_at.is_none() && (!command.enable || phi.abs() > tilt_limit) {
                fell_at = Some(cycle as f64 / rate);
                stop.store(true, Ordering::Relaxed);
            }
        };
    let result = run_loop(&mut sim, &mut controller, &options, &stop, None, observe);
    // The physics diverging (a fall the tilt limit did not see first) ends the loop too.
    let fell_at = fell_at.or_else(|| result.is_err().then_some(0.0));
    Outcome {
        balanced: fell_at.is_none() && tail < SETTLED,
        fell_at,
        clipped,
    }
}

/// A condition's battery: how many of `seeds` balanced, and each run.
struct Battery {
    balanced: usize,
    runs: Vec<Outcome>,
}

impl Battery {
    fn rate(&self) -> f64 {
        self.balanced as f64 / self.runs.len() as f64
    }

    /// Median time of the falls (s), if any fell.
    fn median_fall(&self) -> Option<f64> {
        let mut falls: Vec<f64> = self.runs.iter().filter_map(|o| o.fell_at).collect();
        falls.sort_by(f64::total_cmp);
        falls.get(falls.len() / 2).copied()
    }
}

fn battery(tag: usize, condition: &Condition, seeds: u64) -> Battery {
    let robot = robot(tag, &condition.edits);
    let runs: Vec<Outcome> = (0..seeds).map(|seed| run(&robot, seed)).collect();
    Battery {
        balanced: runs.iter().filter(|o| o.balanced).count(),
        runs,
    }
}

/// Every condition's battery, printed as the table of BENCHMARKS.md.
fn study(seeds: u64) -> Vec<(&'static str, Battery)> {
    println!("| condition | balanced (of {seeds} seeds) | median fall | median cycles at the current limit |");
    println!("|---|---|---|---|");
    conditions()
        .into_iter()
        .enumerate()
        .map(|(i, c)| {
            let b = battery(i, &c, seeds);
            let mut clipped: Vec<usize> = b.runs.iter().map(|o| o.clipped).collect();
            clipped.sort_unstable();
            let fall = b.median_fall().map_or("-".into(), |t| format!("{t:.2} s"));
            println!(
                "| {} | {}/{} ({:.0} %) | {fall} | {} |",
                c.name,
                b.balanced,
                b.runs.len(),
                100.0 * b.rate(),
                clipped[clipped.len() / 2]
            );
            (c.name, b)
        })
        .collect()
}

/// The cheapest change found: the software keys and a body IMU with its gyro (BENCHMARKS.md).
const CHEAPEST: &str = "software + body IMU and gyro";

fn named(name: &str) -> (usize, Condition) {
    conditions()
        .into_iter()
        .enumerate()
        .find(|(_, c)| c.name == name)
        .unwrap_or_else(|| panic!("no condition `{name}`"))
}

#[test]
fn under_the_reports_conditions_doggo_falls_and_a_body_imu_with_its_gyro_balances_it() {
    let (i, report) = named("report's conditions");
    let as_reported = battery(i, &report, TEST_SEEDS);
    let (j, cheapest) = named(CHEAPEST);
    let changed = battery(j, &cheapest, TEST_SEEDS);
    println!(
        "of {TEST_SEEDS} seeds: {} balance under the report's conditions (median fall {:?} s), \
         {} with {CHEAPEST}",
        as_reported.balanced,
        as_reported.median_fall(),
        changed.balanced
    );
    assert_eq!(as_reported.balanced, 0);
    assert!(as_reported
        .runs
        .iter()
        .all(|o| o.fell_at.is_some_and(|t| t < 1.0)));
    assert!(
        changed.rate() >= 0.9,
        "{} of {TEST_SEEDS}",
        changed.balanced
    );
}

/// The whole study: no single relaxation of the report's conditions balances Doggo, and the
/// cheapest change that balances at least 90 % of the seeds is the software keys with a body
/// IMU and its gyro.
#[test]
#[ignore = "the 20-seed battery of BENCHMARKS.md (about 4 min in a debug build on a busy machine)"]
fn the_study() {
    let rows = study(STUDY_SEEDS);
    let rate = |name: &str| {
        rows.iter()
            .find(|(n, _)| *n == name)
            .map(|(_, b)| b.rate())
            .unwrap()
    };
    assert_eq!(rate("report's conditions"), 0.0);
    for (name, battery) in rows.iter().take(7) {
        assert!(battery.rate() < 0.9, "{name}");
    }
    assert!(rate(CHEAPEST) >= 0.9);
}
