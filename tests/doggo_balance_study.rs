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

mod common_cli;

use common_cli::{root, Scratch};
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
const SPIKES: &str = "velocity_spikes = { probability = 0.01, magnitude = 5.0 }";
const GATE: &str = "gate_chi2 = 10.83\n";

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
    /// No velocity spikes on the encoders.
    pub const NO_SPIKES: Edit = (SPIKES, "");
    /// No outlier gate in the Kalman filter: every sample is fused.
    pub const NO_GATE: Edit = (GATE, "");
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
        condition("no velocity spikes", &[&[NO_SPIKES]]),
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
        condition(
            "software + body IMU and gyro, no outlier gate",
            &[&sw, &[IMU, GYRO, NO_GATE]],
        ),
        condition("software + body IMU + 40 A", &[&sw, &[IMU], &AMPS_40]),
        condition(
            "software + body IMU and gyro + 40 A",
            &[&sw, &[IMU, GYRO], &AMPS_40],
        ),
    ]
}

/// The study's file with `edits` applied, in a scratch folder beside a copy of the URDF.
fn robot(tag: usize, edits: &[Edit]) -> LoadedRobot {
    let owned: Vec<(String, String)> = edits
        .iter()
        .map(|(from, to)| (from.to_string(), to.to_string()))
        .collect();
    robot_owned(tag, &owned)
}

/// [`robot`] with edits made at run time. The file names the repository's URDF by its full
/// path, so its scratch folder (one per call) is gone once it is loaded.
fn robot_owned(tag: usize, edits: &[(String, String)]) -> LoadedRobot {
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, Ordering::Relaxed);
    let dir = Scratch::new("doggo-study", &format!("{tag}-{call}"));
    let file = root().join("robots/doggo_report_conditions.toml");
    let mut text = std::fs::read_to_string(file).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from.as_str()), "the file has no `{from}`");
        text = text.replacen(from.as_str(), to, 1);
    }
    let urdf = root().join("robots/doggo.urdf");
    let text = text.replacen(
        "urdf = \"doggo.urdf\"",
        &format!("urdf = {:?}", urdf.display().to_string()),
        1,
    );
    let path = dir.join("doggo_report_conditions.toml");
    std::fs::write(&path, text).unwrap();
    let robot = LoadedRobot::from_path(&path, &RunSettings::default());
    drop(dir);
    robot.unwrap_or_else(|e| panic!("{e}"))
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
    /// Largest |φ| over the last second (rad).
    tail: f64,
    /// Encoder-velocity samples that carried a spike (read off the truth by more than half
    /// the spike's height).
    spikes: usize,
    /// Measurements the Kalman filter's gate rejected.
    rejected: u64,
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
    run_designed::<NY>(&robot, &robot, DURATION_S)
}

/// Runs `robot` for `duration_s` with the controller of `designed` (the same file, or the file
/// as told to the controller: its sensors without their latency for a delay-unaware filter).
fn run_designed<const NY: usize>(
    robot: &LoadedRobot,
    designed: &LoadedRobot,
    duration_s: f64,
) -> Outcome {
    let config = &robot.config;
    let mut design_sim = RobotSim::new(&designed.config).unwrap();
    let (mut controller, _) = file_controller::<NY, 2>(designed, &mut design_sim).unwrap();
    let mut sim = RobotSim::new(config).unwrap();
    let rate = *config.loop_.rate_hz.get_ref();
    let tilt_limit = config.safety.tilt_limit.unwrap();
    let limits: Vec<f64> = config.actuators.iter().map(|a| a.limit).collect();
    let cycles = (duration_s * rate).round() as u64;
    let options = RunOptions {
        pace: Pace::Lockstep,
        period: Duration::from_secs_f64(1.0 / rate),
        cycles,
        realtime: RealtimeOptions::default(),
    };
    // A fall ends the run: the rest would only be the motors off.
    let stop = AtomicBool::new(false);
    let (mut fell_at, mut tail, mut clipped, mut spikes) = (None, 0.0_f64, 0, 0);
    // The encoders' rate sensors and the states they read, and half a spike's height.
    let rates: Vec<(usize, usize)> = config
        .sensors
        .iter()
        .enumerate()
        .filter(|(_, s)| s.name.ends_with("_rate"))
        .filter_map(|(i, s)| Some((i, s.state?)))
        .collect();
    let half_spike = config
        .sim
        .velocity_spikes
        .map_or(f64::INFINITY, |v| 0.5 * v.magnitude);
    let observe =
        |cycle: u64, sim: &mut RobotSim, sensors: &SensorFrame<NY>, command: &CommandFrame<2>| {
            let truth = sim.plant().state();
            let phi = truth[2];
            spikes += rates
                .iter()
                .filter(|&&(i, x)| {
                    sensors.fresh[i] && (sensors.values[i] - truth[x]).abs() > half_spike
                })
                .count();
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
        tail,
        spikes,
        rejected: result.map_or(0, |r| r.rejected),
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

    /// Velocity spikes the encoders delivered over every run.
    fn spikes(&self) -> usize {
        self.runs.iter().map(|o| o.spikes).sum()
    }

    /// Measurements the filter rejected over every run.
    fn rejected(&self) -> u64 {
        self.runs.iter().map(|o| o.rejected).sum()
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
    println!("| condition | balanced (of {seeds} seeds) | median fall | median cycles at the current limit | velocity spikes / rejections (all seeds) |");
    println!("|---|---|---|---|---|");
    conditions()
        .into_iter()
        .enumerate()
        .map(|(i, c)| {
            let b = battery(i, &c, seeds);
            let mut clipped: Vec<usize> = b.runs.iter().map(|o| o.clipped).collect();
            clipped.sort_unstable();
            let fall = b.median_fall().map_or("-".into(), |t| format!("{t:.2} s"));
            println!(
                "| {} | {}/{} ({:.0} %) | {fall} | {} | {} / {} |",
                c.name,
                b.balanced,
                b.runs.len(),
                100.0 * b.rate(),
                clipped[clipped.len() / 2],
                b.spikes(),
                b.rejected()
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
         {} with {CHEAPEST} ({} velocity spikes, {} rejections)",
        as_reported.balanced,
        as_reported.median_fall(),
        changed.balanced,
        changed.spikes(),
        changed.rejected()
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
    // The spikes come at the file's 1 % of each encoder velocity's samples (two channels at
    // 200 Hz for 10 s a run: 40 expected), and the filter's gate rejects them (at least as many
    // rejections as spikes; the IMU and encoders give few outliers of their own).
    let expected = 0.01 * 2.0 * 200.0 * DURATION_S * TEST_SEEDS as f64;
    let spikes = changed.spikes() as f64;
    assert!(
        (0.7 * expected..1.3 * expected).contains(&spikes),
        "{spikes} spikes, {expected} expected"
    );
    assert!(
        changed.rejected() as f64 >= spikes,
        "{}",
        changed.rejected()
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
    for (name, battery) in rows.iter().take(8) {
        assert!(battery.rate() < 0.9, "{name}");
    }
    assert!(rate(CHEAPEST) >= 0.9);
}

/// The largest initial tilt of φ (rad) from which any controller, even one that knows the
/// whole state at once, can bring the linearized robot back with model inputs bounded by
/// `umax` (N·m each): for every real unstable eigenvalue μ of `ad` with left eigenvector w, the
/// mode z = w·x obeys z⁺ = μ z + (w·Bd) u, and with |u_j| ≤ umax_j it can only shrink while
/// |z| < Σ_j |w·Bd_j| umax_j / (μ − 1). A tilt θ puts z = w_φ θ on it: past that, the mode
/// grows whatever the inputs do. The smallest such θ over the unstable modes bounds every
/// controller (LQR, MPC, anything); a late or noisy measurement can only do worse.
fn tilt_bound(
    model: &upright_sim::linearize::DiscreteLinearModel,
    umax: &[f64],
    phi: usize,
) -> f64 {
    let (ad, bd) = (&model.ad, &model.bd);
    let n = ad.nrows();
    let mut bound = f64::INFINITY;
    for mu in ad.complex_eigenvalues().iter() {
        if mu.im.abs() > 1e-9 || mu.re <= 1.0 {
            continue;
        }
        let shifted = ad.transpose() - nalgebra::DMatrix::<f64>::identity(n, n) * mu.re;
        let svd = shifted.svd(false, true);
        let (k, _) = svd.singular_values.argmin();
        let w = svd.v_t.expect("V^T").row(k).transpose();
        let gain = (w.transpose() * bd).map(f64::abs);
        let push: f64 = gain.iter().zip(umax).map(|(g, u)| g * u).sum();
        bound = bound.min(push / (mu.re - 1.0) / w[phi].abs());
    }
    bound
}

/// The model inputs' bounds (N·m) of `robot`'s actuators: each limit (A) over its scale.
fn input_bounds(robot: &LoadedRobot, amps: impl Fn(usize, f64) -> f64) -> Vec<f64> {
    let mut umax = vec![0.0; 2];
    for (i, a) in robot.config.actuators.iter().enumerate() {
        umax[a.model_input] = amps(i, a.limit) / a.scale;
    }
    umax
}

/// Issue #15's target of 0.05 rad of recoverable tilt is out of reach of any controller within
/// the ODrives' 20 A, whatever the latency: on the bent leg's linearization at 200 Hz the
/// fastest unstable mode (52 rad/s) cannot be brought back from a tilt of more than
/// `tilt_bound` even with the whole state known at once. Printed: the bound at 20 A (the knee's
/// 9.72 A about its hold, as the file; and with the knee's full 30.28 A on the way back), at
/// 40 A, and the current it takes to reach 0.05 rad.
#[test]
fn no_controller_recovers_0_05_rad_within_20_a() {
    let robot = robot(100, &[]);
    let mut sim = RobotSim::new(&robot.config).unwrap();
    let model = sim.linearize();
    let phi = 2;
    let at_20 = tilt_bound(&model, &input_bounds(&robot, |_, limit| limit), phi);
    // The most the knee can push at all: the whole 20 A plus its 10.28 A hold, both ways.
    let generous = tilt_bound(
        &model,
        &input_bounds(&robot, |i, l| if i == 0 { 30.28 } else { l }),
        phi,
    );
    let at_40 = tilt_bound(
        &model,
        &input_bounds(&robot, |i, l| if i == 0 { 29.72 } else { 2.0 * l }),
        phi,
    );
    // The bound is linear in the limits: the ODrive limit (A) at which it reaches 0.05 rad, both
    // drives scaled alike about the knee's hold.
    let scale_needed = 0.05 / at_20;
    println!(
        "tilt any controller recovers, exact state, no latency: 20 A {at_20:.5} rad (knee's \
         30.28 A both ways {generous:.5}), 40 A {at_40:.5} rad; 0.05 rad takes the limits \
         {scale_needed:.1}x (knee {:.0} A about its hold, hip {:.0} A)",
        9.72 * scale_needed,
        20.0 * scale_needed
    );
    assert!(generous < 0.05 && at_20 < generous, "{at_20} {generous}");
    assert!(at_40 < 0.05);
}

/// The controllers of the tilt-against-latency figures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Design {
    /// The LQR on the plain Kalman filter, which takes each late sample for the present.
    LqrPlain,
    /// The LQR on the delay-aware filter (the file's own with a latency).
    LqrDelayed,
    /// The constrained MPC (horizon 20) on the delay-aware filter.
    Mpc,
}

/// Whether Doggo with its φ `latency_s` late (ideal otherwise: exact sensors without spikes,
/// no deadband, no loss, φ at the loop's 200 Hz, 20 A; the report's Q, R and Q_t) comes back from an initial tilt `tilt` with `design`,
/// as `upright robustness` judges: 4 s, never tripped nor past the tilt limit, the last second
/// within 0.02 rad.
fn recovers_tilt(design: Design, latency_s: f64, tilt: f64) -> bool {
    let ideal = [
        (NOISE.to_string(), "sensor_noise = false".to_string()),
        (SPIKES.to_string(), String::new()),
        (DEADBAND.to_string(), String::new()),
        ("loss = 0.015\n".to_string(), String::new()),
        ("rate_hz = 100.0\n".to_string(), String::new()),
        ("push_impulse = 0.01 ".to_string(), "# ".to_string()),
        (
            "initial_pitch = 0.0".to_string(),
            format!("initial_pitch = {tilt}"),
        ),
    ];
    let late = if latency_s > 0.0 {
        format!("latency_s = {latency_s}\n")
    } else {
        String::new()
    };
    let mut edits = ideal.to_vec();
    edits.push((LATENCY.to_string(), late));
    if design == Design::Mpc {
        edits.push((
            "[safety]".to_string(),
            "[controller]\nkind = \"mpc\"\nhorizon = 20\n\n[safety]".to_string(),
        ));
    }
    let robot = robot_owned(200, &edits);
    let designed = match design {
        Design::LqrPlain => {
            let mut told = ideal.to_vec();
            told.push((LATENCY.to_string(), String::new()));
            robot_owned(201, &told)
        }
        _ => robot.clone(),
    };
    let o = run_designed::<5>(&robot, &designed, 4.0);
    o.fell_at.is_none() && o.tail < 0.02
}

/// The largest tilt (rad) `design` recovers from at `latency_s`, bisected to 1/128 of the
/// 0.016 rad searched (above the 0.0142 rad no controller recovers at 20 A).
fn recoverable_tilt(design: Design, latency_s: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 0.016);
    for _ in 0..7 {
        let mid = 0.5 * (lo + hi);
        if recovers_tilt(design, latency_s, mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The recoverable tilt against the MoCap's latency for the LQR on the plain filter, the LQR
/// on the delay-aware filter and the MPC, at 20 A with otherwise ideal sensors (BENCHMARKS.md):
/// far below 0.05 rad at every latency, and falling with it.
#[test]
#[ignore = "the tilt-against-latency table of BENCHMARKS.md (minutes in a debug build)"]
fn recoverable_tilt_against_latency() {
    let latencies = [0.0, 0.01, 0.02, 0.03, 0.05];
    println!("| φ latency | LQR, plain filter | LQR, delay-aware filter | MPC (horizon 20), delay-aware |");
    println!("|---|---|---|---|");
    let mut rows = Vec::new();
    for latency in latencies {
        let row: Vec<f64> = [Design::LqrPlain, Design::LqrDelayed, Design::Mpc]
            .iter()
            .map(|&d| recoverable_tilt(d, latency))
            .collect();
        println!(
            "| {:.0} ms | {:.5} rad | {:.5} rad | {:.5} rad |",
            latency * 1e3,
            row[0],
            row[1],
            row[2]
        );
        rows.push(row);
    }
    for row in &rows {
        assert!(row.iter().all(|&t| t < 0.0142), "{row:?}");
    }
}
