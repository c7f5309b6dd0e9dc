#![cfg(unix)]
//! Issue #15: Doggo with the cheapest change that balances it under its report's conditions
//! (`robots/doggo_imu.toml`: the report's 20 A, of which the knee's hold takes 10.28, the
//! 0.0241 A deadband and the sensors' noise, with a body IMU giving φ and its gyro φ̇ at the
//! loop rate, the deadband compensated and the process noise 100× smaller; BENCHMARKS.md
//! "Doggo under its report's conditions") balances 60 s and recovers from the file's 0.01 N·s
//! push at 3 s through its emulated hardware: the generic emulator (`upright emulate --robot
//! FILE`'s `FileOdriveEmulator`: the two ODrive boards and the IMU's Dynamixel bus on
//! pseudo-terminals, stepped by the host's commands) and the generic ODrive backend with the
//! body IMU, under the runtime's own loop (`run_loop` in lockstep with the file's controller).
//! Nothing is timed: every board and IMU reply is awaited, so the run is the same on a loaded
//! machine. The emulated encoders and IMU report the simulation's own sensor channels, so the
//! seed draws their noise (`[sim] sensor_noise`) and the encoders' velocity spikes (`[sim]
//! velocity_spikes`, 1 % of the samples off by ±5 rad/s) as in the in-process simulation.
//!
//! The default test runs `TEST_SEEDS` seeds and requires at least 90 % of them to balance;
//! `--ignored` runs the `STUDY_SEEDS` battery of BENCHMARKS.md beside the same seeds in the
//! in-process simulation.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use upright::app::file_controller::file_controller;
use upright::app::{LoadedRobot, RunSettings};
use upright::backend::odrive_body_imu::{BodyImu, DynamixelBodyImu};
use upright::backend::{FileOdrive, FileOdriveBus, FileOdriveEmulator};
use upright::runner::{run_loop, Pace, RealtimeOptions, RunOptions};
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_drivers::dynamixel::{Master, SerialTransport as BusTransport};
use upright_drivers::odrive::serial_transport::DEFAULT_BAUD_RATE;
use upright_drivers::odrive::{ClientConfig, Framing, SerialTransport};
use upright_sim::RobotSim;

/// Seeds in the default test.
const TEST_SEEDS: u64 = 4;
/// Seeds of the battery in BENCHMARKS.md.
const STUDY_SEEDS: u64 = 10;
/// Sensors of the file: φ, the two joints' angles and rates, the gyro.
const NY: usize = 6;
/// Largest |φ| over the last second of a run that balanced (rad).
const SETTLED: f64 = 0.05;
/// Every reply is awaited this long: lockstep, a loaded machine only makes it slower.
const REPLY_WAIT: Duration = Duration::from_secs(5);

fn robot(seed: u64) -> LoadedRobot {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots/doggo_imu.toml");
    let mut robot =
        LoadedRobot::from_path(&path, &RunSettings::default()).unwrap_or_else(|e| panic!("{e}"));
    robot.config.sim.seed = seed;
    robot
}

/// What one run did.
#[derive(Clone, Copy, Debug, Default)]
struct Outcome {
    /// Cycles run.
    cycles: u64,
    /// When it fell (s): the safety layer tripped, |φ| passed the tilt limit or the run ended early.
    fell_at: Option<f64>,
    /// Largest |φ| over the second after the push, and over the last second (rad).
    after_push: f64,
    tail: f64,
    /// Measurements the filter rejected.
    rejected: u64,
}

impl Outcome {
    fn balanced(&self) -> bool {
        self.fell_at.is_none() && self.tail < SETTLED
    }
}

/// Runs `robot`'s loop over `hardware`, judging on `pitch` (the body's φ each cycle).
fn judge<H: Hardware<NY, 2>>(
    robot: &LoadedRobot,
    hardware: &mut H,
    pitch: impl Fn(&mut H, &SensorFrame<NY>) -> f64,
) -> Outcome
where
    H::Error: std::fmt::Display,
{
    let config = &robot.config;
    let (mut controller, _) =
        file_controller::<NY, 2>(robot, &mut RobotSim::new(config).unwrap()).unwrap();
    let rate = *config.loop_.rate_hz.get_ref();
    let cycles = (config.loop_.duration_s * rate).round() as u64;
    let push = (config.sim.push_at_s.unwrap() * rate).round() as u64;
    let tilt_limit = config.safety.tilt_limit.unwrap();
    let options = RunOptions {
        pace: Pace::Lockstep,
        period: Duration::from_secs_f64(1.0 / rate),
        cycles,
        realtime: RealtimeOptions::default(),
    };
    let stop = AtomicBool::new(false);
    let mut out = Outcome::default();
    let observe = |cycle: u64, hw: &mut H, sensors: &SensorFrame<NY>, command: &CommandFrame<2>| {
        let phi = pitch(hw, sensors).abs();
        out.cycles = cycle + 1;
        if (push..push + rate as u64).contains(&cycle) {
            out.after_push = out.after_push.max(phi);
        }
        if cycle + rate as u64 >= cycles {
            out.tail = out.tail.max(phi);
        }
        if out.fell_at.is_none() && (!command.enable || phi > tilt_limit) {
            out.fell_at = Some(cycle as f64 / rate);
            stop.store(true, Ordering::Relaxed);
        }
    };
    let result = run_loop(hardware, &mut controller, &options, &stop, None, observe);
    match result {
        Ok(outcome) => out.rejected = outcome.rejected,
        Err(e) => panic!("the loop failed: {e}"),
    }
    if out.fell_at.is_none() && out.cycles < cycles {
        out.fell_at = Some(out.cycles as f64 / rate);
    }
    out
}

fn open(path: &Path) -> SerialTransport {
    SerialTransport::open(&path.display().to_string(), DEFAULT_BAUD_RATE).unwrap()
}

/// The body IMU on the emulator's IMU terminal.
fn body_imu(path: &Path, robot: &LoadedRobot) -> Box<dyn BodyImu> {
    let transport = BusTransport::open(&path.display().to_string(), 1_000_000).unwrap();
    let link = transport.link(Duration::ZERO);
    let master = Master::new(transport, link).with_margin(REPLY_WAIT);
    let id = robot.config.backend.imu_id.expect("the file's IMU");
    Box::new(DynamixelBodyImu::connect(master, id).unwrap_or_else(|e| panic!("{e}")))
}

/// One seeded run through the emulated boards and IMU.
fn emulated(seed: u64) -> Outcome {
    let robot = robot(seed);
    let config = &robot.config;
    let bus = FileOdriveBus::from_robot(config).unwrap();
    assert!(bus.reads_imu() && !bus.reads_mocap(), "{:?}", bus.sensors);
    let emulator = FileOdriveEmulator::start(RobotSim::new(config).unwrap(), &bus, config)
        .unwrap_or_else(|e| panic!("{e}"));
    let boards: Vec<SerialTransport> = (0..bus.ports.len())
        .map(|b| open(emulator.board_path(b).unwrap()))
        .collect();
    let imu = body_imu(emulator.imu_path().expect("an IMU terminal"), &robot);
    let client = ClientConfig {
        response_timeout: REPLY_WAIT,
        ..ClientConfig::new(Framing::Stream)
    };
    let mut backend =
        FileOdrive::<SerialTransport>::connect_with_sensors(boards, None, Some(imu), bus, &client)
            .unwrap_or_else(|e| panic!("{e}"));
    // φ as the IMU reads it (0.001 rad of noise, far below the 0.05 rad judged).
    let out = judge(&robot, &mut backend, |_, s| s.values[0]);
    assert_eq!(backend.lost_replies(), 0, "seed {seed}");
    backend.shutdown().unwrap();
    let (steps, failure) = emulator.stop().unwrap();
    assert!(failure.is_none(), "seed {seed}: {failure:?}");
    // The shutdown's zero commands may step it once more.
    assert!(
        (out.cycles..=out.cycles + 2).contains(&steps),
        "seed {seed}: {steps} periods simulated for {} cycles",
        out.cycles
    );
    out
}

/// The same seed in the in-process simulation (its encoders noisy too), judged on the truth.
fn in_process(seed: u64) -> Outcome {
    let robot = robot(seed);
    let mut sim = RobotSim::new(&robot.config).unwrap();
    judge(&robot, &mut sim, |sim, _| sim.plant().state()[2])
}

/// A battery's runs, printed one line each; how many balanced.
fn battery(seeds: u64, run: impl Fn(u64) -> Outcome, label: &str) -> usize {
    let mut balanced = 0;
    for seed in 0..seeds {
        let o = run(seed);
        println!(
            "{label} seed {seed}: balanced {}, fell at {:?} s, peak |φ| after the push {:.4} rad, \
             last second {:.4} rad, {} rejected",
            o.balanced(),
            o.fell_at,
            o.after_push,
            o.tail,
            o.rejected
        );
        balanced += usize::from(o.balanced());
    }
    println!("{label}: {balanced} of {seeds} seeds balance 60 s through the push");
    balanced
}

#[test]
fn doggo_with_a_body_imu_balances_60_s_through_the_push_on_its_emulated_boards() {
    let balanced = battery(TEST_SEEDS, emulated, "emulated");
    assert!(
        balanced as f64 >= 0.9 * TEST_SEEDS as f64,
        "{balanced} of {TEST_SEEDS}"
    );
}

/// The battery of BENCHMARKS.md: the emulated boards and IMU beside the in-process simulation.
#[test]
#[ignore = "the battery of BENCHMARKS.md (several minutes in a debug build)"]
fn the_battery() {
    let emulated = battery(STUDY_SEEDS, emulated, "emulated");
    let simulated = battery(STUDY_SEEDS, in_process, "in-process");
    assert!(emulated as f64 >= 0.9 * STUDY_SEEDS as f64);
    assert!(simulated as f64 >= 0.9 * STUDY_SEEDS as f64);
}
