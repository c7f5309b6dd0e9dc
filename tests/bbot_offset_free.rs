//! Issue #14, offset-free regulation: Bbot from `robots/bbot.toml` with its body's centre of mass
//! shifted forward (`[sim] com_offset`), a disturbance its model does not know, in lockstep with
//! the config's start tilt and 0.2 N·s push at 3 s.
//!
//! Measured before integral action (the issue's baseline, reproduced here): 5 mm leaves the
//! wheels 5.2 rad from where they started, 10 mm 10.4 rad, 20 mm falls. With `[lqr] integral` on
//! the wheel angle the robot comes back to its start and stays up.

use nalgebra::{Const, DMatrix, DefaultAllocator, U5, U6};
use std::path::PathBuf;
use upright::config::RobotConfig;
use upright::robot::controller_builder::{build_controller_discrete, build_regulator_discrete};
use upright_core::dims::SquareDim;
use upright_core::kalman::KalmanAlloc;
use upright_core::{CommandFrame, Hardware, OffsetFreeController, SensorFrame};
use upright_sim::RobotSim;

/// The integral action the tests switch on (robots/README.md describes the key).
const INTEGRAL: &str = "integral = { state = 0, weight = 10.0, limit = 100.0 }";
/// How close to its start the wheel must come back (rad): the issue's 0.05.
const BACK_HOME_RAD: f64 = 0.05;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `robots/bbot.toml` with the body's CoM `offset_mm` forward, integral action if `integral`.
fn config(offset_mm: f64, integral: bool) -> RobotConfig {
    let path = root().join("robots/bbot.toml");
    let text = std::fs::read_to_string(&path).expect("bbot.toml");
    let mut text = text.replace(
        "[sim]\n",
        &format!("[sim]\ncom_offset = [{:e}, 0.0, 0.0]\n", offset_mm * 1e-3),
    );
    if integral {
        text = text.replace(
            "r_diag = [1e-4]\n",
            &format!("r_diag = [1e-4]\n{INTEGRAL}\n"),
        );
    }
    assert!(text.contains("com_offset") && (!integral || text.contains(INTEGRAL)));
    RobotConfig::from_str_at(&text, &path).expect("config")
}

/// The simulation of `config`'s files (the CoM offset applied, the start tilt and the push of
/// `[sim]`) and the sampled linearization of the robot as described (without the offset), the
/// model every run designs on.
fn sim(config: &RobotConfig) -> (RobotSim, DMatrix<f64>, DMatrix<f64>) {
    let mut sim = RobotSim::new(config).expect("sim");
    let model = sim.linearize();
    (sim, model.ad, model.bd)
}

/// Where one run ended.
#[derive(Clone, Copy, Debug)]
struct Ending {
    /// Wheel angle relative to the body, final minus start (rad): what the issue measured.
    wheel: f64,
    /// Wheel angle over the ground (relative angle plus pitch), final minus start (rad).
    rolled: f64,
    /// Final pitch (rad).
    pitch: f64,
    /// The safety layer tripped (the tilt cutoff: the robot fell).
    fell: bool,
    /// The integrator's final value.
    z: f64,
}

impl Ending {
    fn home(&self) -> bool {
        !self.fell && self.wheel.abs() < BACK_HOME_RAD
    }
}

/// Runs `hardware` under `controller` for the config's duration, the push included.
fn run<NX: SquareDim>(
    config: &RobotConfig,
    mut hardware: RobotSim,
    mut controller: OffsetFreeController<NX, 2, 5>,
) -> Ending
where
    DefaultAllocator: KalmanAlloc<NX, Const<2>, Const<5>>,
{
    let rate = *config.loop_.rate_hz.get_ref();
    let cycles = (config.loop_.duration_s * rate).round() as u64;
    // The file's states: [wheel_angle, pitch, wheel_rate, pitch_rate, voltage].
    let start = hardware.plant().state();
    let mut frame = SensorFrame::<5>::default();
    let mut fell = false;
    for _ in 0..cycles {
        Hardware::<5, 2>::read(&mut hardware, &mut frame).expect("read");
        let out = controller.step(&frame).expect("step");
        fell |= out.safety.tripped.is_some();
        Hardware::<5, 2>::write(&mut hardware, &out.command).expect("write");
    }
    Hardware::<5, 2>::write(&mut hardware, &CommandFrame::SAFE).expect("safe");
    let end = hardware.plant().state();
    Ending {
        wheel: end[0] - start[0],
        rolled: (end[0] + end[1]) - (start[0] + start[1]),
        pitch: end[1],
        fell,
        z: controller.integral().map_or(0.0, |i| i.value()),
    }
}

/// `upright run`'s Bbot (the sim and the model from the TOML) with the CoM `offset_mm` forward.
fn run_from_toml(offset_mm: f64, integral: bool) -> Ending {
    let config = config(offset_mm, integral);
    let (bot, a, b) = sim(&config);
    let (controller, _) = build_regulator_discrete::<U5, 2, 5>(&config, a, b).expect("controller");
    let ending = run(&config, bot, controller);
    eprintln!("{offset_mm} mm, integral {integral}: {ending:?}");
    ending
}

#[test]
fn without_integral_action_an_offset_com_leaves_bbot_off_its_start_as_the_issue_measured() {
    // The plain LQR: the equilibrium has the wheel angle balancing the lean, K_θ θ = −K_ψ ψ.
    let five = run_from_toml(5.0, false);
    let ten = run_from_toml(10.0, false);
    assert!(!five.fell && (five.wheel - 5.2).abs() < 0.1, "{five:?}");
    assert!(!ten.fell && (ten.wheel - 10.4).abs() < 0.1, "{ten:?}");
    assert!(run_from_toml(20.0, false).fell);
}

#[test]
fn with_integral_action_bbot_returns_to_its_start_with_the_com_5_and_10_mm_forward() {
    let mut stored = Vec::new();
    for mm in [5.0, 10.0] {
        let e = run_from_toml(mm, true);
        assert!(e.home(), "{mm} mm: {e:?}");
        // It holds its balance lean: the CoM over the axle, about −offset / 0.1 m; over the
        // ground it has rolled only by the change of lean (the wheel angle is relative).
        assert!((e.pitch + mm * 1e-3 / 0.1).abs() < 0.01, "{mm} mm: {e:?}");
        assert!(
            (e.rolled - (e.pitch - 0.05)).abs() < BACK_HOME_RAD,
            "{mm} mm: {e:?}"
        );
        stored.push(e.z);
    }
    // The integrator holds what balances the offset, in proportion to it (a linear loop).
    assert!(
        stored[0] > 0.0 && (stored[1] / stored[0] - 2.0).abs() < 0.05,
        "{stored:?}"
    );
}

#[test]
fn the_plain_controller_is_unchanged_when_no_integral_is_configured() {
    // build_regulator without `integral` is build_controller, step for step.
    let config = config(5.0, false);
    let (bot, a, b) = sim(&config);
    let (plain, _) =
        build_controller_discrete::<U5, 2, 5>(&config, a.clone(), b.clone()).expect("plain");
    let (regulator, _) =
        build_regulator_discrete::<U5, 2, 5>(&config, a.clone(), b.clone()).expect("regulator");
    assert!(regulator.integral().is_none());
    assert_eq!(regulator.controller(), &plain);
    drop(bot);
    // And the plain builder refuses a config asking for an integrator it would not run.
    let config = self::config(5.0, true);
    let err = build_controller_discrete::<U5, 2, 5>(&config, a, b).unwrap_err();
    assert!(err.to_string().contains("lqr.integral"), "{err}");
}

/// Bbot with the CoM `offset_mm` forward and sensor noise of the config's variances drawn from
/// `seed`, the controller designed on the robot as described (no offset), integral action on.
fn run_noisy(offset_mm: f64, seed: u64) -> Ending {
    let config = config(offset_mm, true);
    let (bot, a, b) = noisy_bbot(&config, offset_mm, seed, config.sim.initial_pitch);
    let (controller, _) = build_regulator_discrete::<U5, 2, 5>(&config, a, b).expect("controller");
    run(&config, bot, controller)
}

/// Bbot of `config` with the CoM `offset_mm` forward, started at `initial_pitch`, with sensor
/// noise of the config's variances drawn from `seed` (`[sim] sensor_noise`), and the sampled
/// model of the nominal robot.
fn noisy_bbot(
    config: &RobotConfig,
    offset_mm: f64,
    seed: u64,
    initial_pitch: f64,
) -> (RobotSim, DMatrix<f64>, DMatrix<f64>) {
    let mut noisy = config.clone();
    noisy.sim.seed = seed;
    noisy.sim.initial_pitch = initial_pitch;
    noisy.sim.sensor_noise = true;
    noisy.sim.com_offset = Some([offset_mm * 1e-3, 0.0, 0.0]);
    sim(&noisy)
}

/// `seeds` seeds at each offset; returns how many came home.
fn battery(offsets_mm: &[f64], seeds: u64) -> Vec<(f64, usize)> {
    offsets_mm
        .iter()
        .map(|&mm| {
            let home = (1..=seeds)
                .filter(|&seed| {
                    let e = run_noisy(mm, seed);
                    eprintln!("{mm} mm, seed {seed}: {e:?}");
                    e.home()
                })
                .count();
            eprintln!("{mm} mm: {home} of {seeds} seeds came home");
            (mm, home)
        })
        .collect()
}

#[test]
fn battery_over_seeds_with_the_com_up_to_10_mm_off_every_run_comes_home() {
    let rates = battery(&[-10.0, -5.0, 0.0, 5.0, 10.0], 10);
    assert!(rates.iter().all(|&(_, home)| home == 10), "{rates:?}");
}

#[test]
fn from_the_configs_start_15_and_20_mm_are_beyond_the_pwm_limit_for_the_integrator() {
    // The start (0.05 rad forward) is then 0.2 to 0.25 rad from the balance lean, which the PWM
    // limit cannot catch even without an offset (the nominal robot falls from 0.2 rad, below):
    // saturation, not offset, failures. Measured over 10 seeds: 0 of 40 came home; 3 here.
    let rates = battery(&[-20.0, -15.0, 15.0, 20.0], 3);
    assert!(rates.iter().all(|&(_, home)| home == 0), "{rates:?}");
}

/// The config's error for `robots/bbot.toml` with `from` replaced by `to`.
/// The error must point at the line of the last line of `to`.
fn config_error(from: &str, to: &str) -> String {
    let path = root().join("robots/bbot.toml");
    let text = std::fs::read_to_string(&path).expect("bbot.toml");
    let at = text.find(from).expect("in bbot.toml");
    let line = text[..at].lines().count() + to.trim_end().lines().count();
    let e = RobotConfig::from_str_at(&text.replacen(from, to, 1), &path)
        .expect_err("must be refused")
        .to_string();
    let named = e.contains(&format!("bbot.toml:{line}")) || e.contains(&format!("line {line},"));
    assert!(named, "line {line}: {e}");
    e
}

#[test]
fn bad_offsets_and_integrators_are_refused_with_file_line_and_key() {
    let e = config_error("[sim]\n", "[sim]\ncom_offset = [0.0, 0.25, 0.0]\n");
    assert!(
        e.contains("bbot.toml:") && e.contains("sim.com_offset[1]") && e.contains("0.25"),
        "{e}"
    );
    let e = config_error("[sim]\n", "[sim]\ncom_offset = [0.0, 0.0]\n");
    assert!(e.contains("com_offset"), "{e}");
    let e = config_error(
        "r_diag = [1e-4]\n",
        "r_diag = [1e-4]\nintegral = { state = 5, weight = 1.0 }\n",
    );
    assert!(
        e.contains("bbot.toml:") && e.contains("lqr.integral.state"),
        "{e}"
    );
    let e = config_error(
        "r_diag = [1e-4]\n",
        "r_diag = [1e-4]\nintegral = { state = 0, weight = -1.0 }\n",
    );
    assert!(e.contains("lqr.integral.weight"), "{e}");
    let e = config_error(
        "r_diag = [1e-4]\n",
        "r_diag = [1e-4]\nintegral = { state = 0, weight = 1.0, limit = 0.0 }\n",
    );
    assert!(e.contains("lqr.integral.limit"), "{e}");
}

#[test]
fn a_com_offset_on_a_robot_whose_sim_cannot_apply_it_is_refused() {
    for robot in ["cartpole", "doggo"] {
        let path = root().join(format!("robots/{robot}.toml"));
        let text = std::fs::read_to_string(&path).expect("robot file");
        let text = if text.contains("[sim]\n") {
            text.replacen("[sim]\n", "[sim]\ncom_offset = [0.005, 0.0, 0.0]\n", 1)
        } else {
            format!("{text}\n[sim]\ncom_offset = [0.005, 0.0, 0.0]\n")
        };
        let e = RobotConfig::from_str_at(&text, &path)
            .expect_err("must be refused")
            .to_string();
        assert!(
            e.contains("sim.com_offset") && e.contains("only Bbot"),
            "{robot}: {e}"
        );
    }
}

/// The pitch-offset state the tests switch on (robots/README.md describes the key).
const READING_OFFSET: &str = "reading_offset = { sensor = \"pitch\", prior_variance = 0.04 }";

/// The controller of [`run_from_toml`] with `[estimator] reading_offset` on the pitch: the
/// sensor reads `ψ + d`, `d` a constant the filter estimates (prior variance 0.04 rad²) and the
/// regulator does not act on. A CoM offset shifts the balance lean, which `d` takes from the
/// first pitch samples; the integrator then only has to bring the wheel back.
fn run_with_pitch_offset_state(offset_mm: f64, initial_pitch: f64) -> Ending {
    let path = root().join("robots/bbot.toml");
    let mut text = std::fs::read_to_string(&path).expect("bbot.toml");
    text = text
        .replace(
            "[sim]\n",
            &format!("[sim]\ncom_offset = [{:e}, 0.0, 0.0]\n", offset_mm * 1e-3),
        )
        .replace(
            "r_diag = [1e-4]\n",
            &format!("r_diag = [1e-4]\n{INTEGRAL}\n"),
        )
        .replace("[estimator]\n", &format!("[estimator]\n{READING_OFFSET}\n"))
        .replace(
            "initial_pitch = 0.05",
            &format!("initial_pitch = {initial_pitch:e}"),
        );
    assert!(text.contains(READING_OFFSET) && text.contains(INTEGRAL));
    let config = RobotConfig::from_str_at(&text, &path).expect("config");
    let (bot, a, b) = sim(&config);
    let (controller, _) = build_regulator_discrete::<U6, 2, 5>(&config, a, b).expect("controller");
    let ending = run(&config, bot, controller);
    eprintln!("{offset_mm} mm from {initial_pitch} rad, pitch-offset state: {ending:?}");
    ending
}

#[test]
fn at_20_mm_started_at_its_lean_only_the_pitch_offset_state_keeps_bbot_up() {
    // The integrator alone reads the balance lean (−0.2 rad) as a tilt to correct, saturates the
    // PWM and falls; with the offset estimated it stands, recovers the push and comes home.
    let mut config = config(20.0, true);
    config.sim.initial_pitch = -0.2;
    let (bot, a, b) = sim(&config);
    let (controller, _) = build_regulator_discrete::<U5, 2, 5>(&config, a, b).expect("controller");
    let alone = run(&config, bot, controller);
    assert!(alone.fell, "{alone:?}");
    for start in [-0.2, -0.1] {
        let e = run_with_pitch_offset_state(20.0, start);
        assert!(
            e.home() && (e.pitch + 0.2).abs() < 0.01,
            "from {start}: {e:?}"
        );
    }
    // From the config's start (0.05 rad, 0.25 rad from the lean) it still falls: that is the
    // PWM limit, as the nominal robot started 0.2 rad from upright falls too.
    assert!(run_with_pitch_offset_state(20.0, 0.05).fell);
    let mut nominal = self::config(0.0, false);
    nominal.sim.initial_pitch = 0.2;
    let (bot, a, b) = sim(&nominal);
    let (controller, _) = build_regulator_discrete::<U5, 2, 5>(&nominal, a, b).expect("controller");
    assert!(run(&nominal, bot, controller).fell);
}

#[test]
fn bad_reading_offsets_are_refused_and_other_run_paths_refuse_the_key() {
    let e = config_error(
        "[estimator]\n",
        "[estimator]\nreading_offset = { sensor = \"tilt\", prior_variance = 0.04 }\n",
    );
    assert!(
        e.contains("estimator.reading_offset.sensor") && e.contains("tilt"),
        "{e}"
    );
    let e = config_error(
        "[estimator]\n",
        "[estimator]\nreading_offset = { sensor = \"yaw_rate\", prior_variance = 0.04 }\n",
    );
    assert!(e.contains("measures no model state"), "{e}");
    let e = config_error(
        "[estimator]\n",
        "[estimator]\nreading_offset = { sensor = \"pitch\", prior_variance = 0.0 }\n",
    );
    assert!(e.contains("estimator.reading_offset.prior_variance"), "{e}");
    // The plain builder (every run path but Bbot's simulated one) refuses it.
    let path = root().join("robots/bbot.toml");
    let text = std::fs::read_to_string(&path).expect("bbot.toml");
    let text = text.replace("[estimator]\n", &format!("[estimator]\n{READING_OFFSET}\n"));
    let config = RobotConfig::from_str_at(&text, &path).expect("config");
    let (_, a, b) = sim(&config);
    let err =
        build_controller_discrete::<nalgebra::U6, 2, 5>(&config, a.clone(), b.clone()).unwrap_err();
    assert!(
        err.to_string().contains("estimator.reading_offset"),
        "{err}"
    );
    // And a five-state controller cannot hold the sixth state.
    let err = build_regulator_discrete::<U5, 2, 5>(&config, a, b).unwrap_err();
    assert!(err.to_string().contains("reading_offset"), "{err}");
}

#[test]
fn battery_over_seeds_at_15_and_20_mm_started_at_the_lean_with_the_pitch_offset_state() {
    // Ten noisy seeds at ±15 and ±20 mm, each started at its balance lean (about −offset/0.1 m
    // rad), with the integrator and the offset state: every run stands and comes home.
    let mut failures = Vec::new();
    for mm in [-20.0, -15.0, 15.0, 20.0] {
        let lean = -mm * 1e-3 / 0.1;
        let text = std::fs::read_to_string(root().join("robots/bbot.toml")).expect("bbot.toml");
        let text = text
            .replace(
                "r_diag = [1e-4]\n",
                &format!("r_diag = [1e-4]\n{INTEGRAL}\n"),
            )
            .replace("[estimator]\n", &format!("[estimator]\n{READING_OFFSET}\n"));
        let config =
            RobotConfig::from_str_at(&text, &root().join("robots/bbot.toml")).expect("config");
        let mut home = 0;
        for seed in 1..=10u64 {
            let (bot, a, b) = noisy_bbot(&config, mm, seed, lean);
            let (controller, _) =
                build_regulator_discrete::<U6, 2, 5>(&config, a, b).expect("controller");
            let e = run(&config, bot, controller);
            if e.home() {
                home += 1;
            } else {
                failures.push(format!("{mm} mm, seed {seed}: {e:?}"));
            }
        }
        eprintln!("{mm} mm from its lean {lean:.2} rad: {home} of 10 seeds came home");
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Bbot through its files: the generic simulation of bbot.toml and the file's controller with
/// its integrator (and, with `reading_offset`, the offset state). Both come home from 5 and
/// 10 mm as the dedicated path does above (measured side by side: the wheel 0.0009 and 0.0011
/// rad from its start on both paths, -0.028 and -0.044 with the offset state).
#[test]
fn from_its_files_bbot_returns_to_its_start_with_integral_action_and_with_the_offset_state() {
    use upright::app::file_controller::file_controller;
    use upright::app::{LoadedRobot, RunSettings};
    use upright::runner::LoopController;
    for offset_state in [false, true] {
        for mm in [5.0, 10.0] {
            let path = root().join("robots/bbot.toml");
            let mut text = std::fs::read_to_string(&path).expect("bbot.toml");
            text = text
                .replace(
                    "[sim]\n",
                    &format!("[sim]\ncom_offset = [{:e}, 0.0, 0.0]\n", mm * 1e-3),
                )
                .replace(
                    "r_diag = [1e-4]\n",
                    &format!("r_diag = [1e-4]\n{INTEGRAL}\n"),
                );
            if offset_state {
                text = text.replace("[estimator]\n", &format!("[estimator]\n{READING_OFFSET}\n"));
            }
            let robot =
                LoadedRobot::from_text(&text, &path, &RunSettings::default()).expect("config");
            let mut sim = upright_sim::RobotSim::new(&robot.config).expect("sim");
            let (mut controller, _) = file_controller::<5, 2>(&robot, &mut sim).expect("design");
            let start = sim.plant().state();
            let mut frame = SensorFrame::<5>::default();
            let mut fell = false;
            for _ in 0..robot.cycles() {
                Hardware::<5, 2>::read(&mut sim, &mut frame).expect("read");
                let out = controller.cycle(&frame).expect("cycle");
                fell |= out.trip.is_some();
                Hardware::<5, 2>::write(&mut sim, &out.command).expect("write");
            }
            let end = sim.plant().state();
            let wheel = end[0] - start[0];
            eprintln!(
                "from files, {mm} mm, offset state {offset_state}: wheel {wheel}, pitch {}",
                end[1]
            );
            assert!(
                !fell && wheel.abs() < BACK_HOME_RAD,
                "{mm} mm: wheel {wheel}"
            );
            assert!(
                (end[1] + mm * 1e-3 / 0.1).abs() < 0.01,
                "{mm} mm: pitch {}",
                end[1]
            );
        }
    }
}
