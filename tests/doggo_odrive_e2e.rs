#![cfg(unix)]
//! Doggo balancing on ODrive native-protocol bytes: the simulated robot sits behind two
//! emulated ODrive boards (one per hind leg, knee and hip axes, the right leg mirrored), each
//! served on its own pseudo-terminal, and an emulated MoCap radio on a third one (100 Hz,
//! 2 % of packets lost, one corrupted); the simulation steps once both boards have their commands. The loop
//! runs in lockstep against the generic ODrive backend (`FileOdrive`) over `SerialTransport`s
//! opened on the terminals' paths of the generic emulator (`FileOdriveEmulator`, what
//! `upright emulate --robot FILE` serves), with the controller designed on the simulation of
//! robots/doggo.toml's files sampled at the loop rate (the report's Q and R, the config's
//! estimator noise and initial body angle: what `upright run --robot robots/doggo.toml`
//! designs). 10 s of sim time (2000 cycles at 200 Hz) take a few seconds in a debug build.
//! Timing is measured and printed, never asserted.
//!
//! The MoCap stream has no latency here: this estimator does not model it, and with as little
//! as 5 ms (one cycle) of MoCap latency this LQR (about 4000 A/rad of body angle against a
//! 20 A limit) loses the robot. Balancing through Doggo's 50 ms needs a latency-aware
//! estimator; the MoCap sensor's `latency_s` is there to test one.
//!
//! The radio's losses are seeded by the file's `[sim] seed` (0), as `upright emulate odrive`
//! seeds them. The first packet goes out before the backend opens the radio's port (which
//! discards it), so φ first arrives on cycle 2; the shipped 0.004 rad is 95 % of the largest
//! tilt this design recovers (0.0042 rad), and a seed whose losses also take the packet of
//! cycle 2 (seed 7 of 0-9, which this test used with the dedicated Doggo path, whose own design
//! recovered 0.0046 rad) leaves the filter without φ for the first 20 ms and loses the robot;
//! the nine others balance with the figures asserted here.

use std::ops::Range;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use upright::app::file_controller::file_controller;
use upright::app::{LoadedRobot, RunSettings};
use upright::backend::mocap_emitter::MocapEmitterStats;
use upright::backend::{FileOdrive, FileOdriveBus, FileOdriveEmulator, OdriveSource};
use upright::config::RobotConfig;
use upright::runner::{run_loop, Pace, RealtimeOptions, RunOptions};
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_drivers::odrive::firmware::AXIS_STATE_IDLE;
use upright_drivers::odrive::mocap::MocapStats;
use upright_drivers::odrive::pty_server::lock_device;
use upright_drivers::odrive::serial_transport::DEFAULT_BAUD_RATE;
use upright_drivers::odrive::{ClientConfig, Framing, SerialTransport};
use upright_sim::RobotSim;

const DOGGO_TOML: &str = include_str!("../robots/doggo.toml");
/// Sim time (s) of the run: 1200 cycles at 200 Hz.
const DURATION_S: f64 = 10.0;
/// The config's loop rate.
const RATE_HZ: f64 = 200.0;
/// A cycle after which one MoCap packet goes out corrupted.
const CORRUPT_AT: u64 = 1000;

fn open(path: &Path) -> SerialTransport {
    SerialTransport::open(&path.display().to_string(), DEFAULT_BAUD_RATE).unwrap()
}

/// The emulator thread shares two cores with builds: a slow reply must not read as a lost one.
const PATIENT: Duration = Duration::from_secs(5);

fn patient() -> ClientConfig {
    ClientConfig {
        response_timeout: PATIENT,
        ..ClientConfig::new(Framing::Stream)
    }
}

/// What the emulator did by the end of a run.
struct Report {
    /// Control periods simulated.
    steps: u64,
    /// Why the simulation stopped stepping, if it did.
    failure: Option<String>,
    /// The radio's counters.
    mocap: MocapEmitterStats,
}

/// What one run did.
struct Run {
    cycles: u64,
    outcome: upright::runner::RunOutcome,
    /// First cycle whose command was disabled.
    first_disabled: Option<u64>,
    /// Replies the backend saw lost.
    lost_replies: u64,
    /// Responses the emulated boards lost on purpose.
    lost_responses: u64,
    /// MoCap stream as the backend received it.
    received: MocapStats,
    report: Report,
    /// True body angle: RMS, peak, peak over the last second, at the end (rad).
    rms: f64,
    peak: f64,
    tail_peak: f64,
    final_phi: f64,
    /// Every axis idle after shutdown.
    idle: bool,
}

fn parse(toml: &str) -> RobotConfig {
    RobotConfig::from_str_at(toml, Path::new("robots/doggo.toml")).unwrap()
}

/// The config the emulated radio runs on: the file's, its MoCap sensor's packets delivered
/// without latency and 2 % of them lost, as `upright emulate odrive --physics doggo
/// --mocap-latency 0 --mocap-loss 0.02` sends them (the losses seeded by the file's `[sim]
/// seed`; the simulation itself is built from the file as it is).
fn radio_config(config: &RobotConfig, bus: &FileOdriveBus) -> RobotConfig {
    let mut emulated = config.clone();
    for (sensor, source) in emulated.sensors.iter_mut().zip(&bus.sensors) {
        if *source == OdriveSource::Mocap {
            sensor.latency_s = Some(0.0);
            sensor.loss = Some(0.02);
        }
    }
    emulated
}

/// The index of the body angle φ in the file's state vector.
fn phi_state(config: &RobotConfig) -> usize {
    config
        .states
        .iter()
        .position(|s| s.name == "phi")
        .expect("the file names phi")
}

/// The generic emulator of `config`'s files behind its boards and radio.
fn start_emulator(config: &RobotConfig) -> (FileOdriveBus, FileOdriveEmulator) {
    let bus = FileOdriveBus::from_robot(config).unwrap_or_else(|e| panic!("{e}"));
    let sim = RobotSim::new(config).unwrap();
    let emulator = FileOdriveEmulator::start(sim, &bus, &radio_config(config, &bus))
        .unwrap_or_else(|e| panic!("{e}"));
    (bus, emulator)
}

/// Runs `cycles` lockstep cycles; at each cycle of `lose` one response of board 1 is lost,
/// at `corrupt_at` one MoCap packet goes out corrupted.
fn run(cycles: u64, timeout: Duration, lose: Range<u64>, corrupt_at: Option<u64>) -> Run {
    run_config(DOGGO_TOML, cycles, timeout, lose, corrupt_at)
}

/// [`run`] on the config `toml`.
fn run_config(
    toml: &str,
    cycles: u64,
    timeout: Duration,
    lose: Range<u64>,
    corrupt_at: Option<u64>,
) -> Run {
    // The config as shipped: its initial body angle, its estimator's noise, its Q and R.
    let robot = LoadedRobot::from_text(
        toml,
        Path::new("robots/doggo.toml"),
        &RunSettings::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let config = &robot.config;
    assert!(config.sim.initial_pitch > 0.0, "the run starts tilted");
    let (mut controller, _) =
        file_controller::<5, 2>(&robot, &mut RobotSim::new(config).unwrap()).unwrap();
    let (bus, emulator) = start_emulator(config);
    let boards = bus.ports.len();
    let transports = (0..boards)
        .map(|board| open(emulator.board_path(board).unwrap()))
        .collect();
    let radio = open(emulator.mocap_path().expect("a terminal for the radio"));
    // Setup and every cycle outside the losses wait patiently, so a host or an emulator
    // descheduled on a loaded machine loses nothing there; only around the injected losses is
    // the timeout `timeout`, to keep them quick (a spurious timeout there is one more loss
    // inside the window, which changes nothing).
    let (short_from, short_to) = (lose.start.saturating_sub(2), lose.end + 1);
    let mut hardware = FileOdrive::connect_with_mocap(transports, Some(radio), bus, &patient())
        .unwrap_or_else(|e| panic!("{e}"));
    let rate = *config.loop_.rate_hz.get_ref();
    let options = RunOptions {
        pace: Pace::Lockstep,
        period: Duration::from_secs_f64(1.0 / rate),
        cycles,
        realtime: RealtimeOptions::default(),
    };
    let devices: Vec<_> = (0..boards)
        .map(|board| emulator.device(board).unwrap())
        .collect();
    let phi_at = phi_state(config);
    let tail_start = cycles.saturating_sub(rate as u64);
    let (mut sum_sq, mut peak, mut tail_peak) = (0.0, 0.0f64, 0.0f64);
    let mut first_disabled = None;
    let outcome = run_loop(
        &mut hardware,
        &mut controller,
        &options,
        &AtomicBool::new(false),
        None,
        |cycle, hw: &mut FileOdrive<_, _>, _: &SensorFrame<5>, command: &CommandFrame<2>| {
            if !command.enable && first_disabled.is_none() {
                first_disabled = Some(cycle);
            }
            let wait = match cycle {
                c if c == short_from && !lose.is_empty() => Some(timeout),
                c if c == short_to && !lose.is_empty() => Some(PATIENT),
                _ => None,
            };
            for board in 0..boards {
                if let (Some(w), Some(client)) = (wait, hw.client_mut(board)) {
                    client.set_response_timeout(w);
                }
            }
            if lose.contains(&cycle) {
                lock_device(&devices[1]).lose_responses(1);
            }
            let phi = emulator.with_physics(|physics| {
                if corrupt_at == Some(cycle) {
                    assert!(physics.corrupt_next_mocap(), "a sensor reads the radio");
                }
                physics.true_state()[phi_at]
            });
            sum_sq += phi * phi;
            peak = peak.max(phi.abs());
            if cycle >= tail_start {
                tail_peak = tail_peak.max(phi.abs());
            }
        },
    )
    .expect("lost replies are not a run error below the limit");
    let received = hardware.mocap_stats().expect("the backend reads the radio");
    let lost_replies = hardware.lost_replies();
    hardware
        .shutdown()
        .expect("zero current and idle on every axis");
    let lost_responses = devices
        .iter()
        .map(|device| lock_device(device).stats().lost_responses)
        .sum();
    let idle = devices.iter().all(|device| {
        (0..2).all(|axis| lock_device(device).current_state(axis) == Ok(AXIS_STATE_IDLE))
    });
    let final_phi = emulator.with_physics(|physics| physics.true_state()[phi_at]);
    let mocap = emulator.mocap_stats().expect("the radio emits");
    let (steps, failure) = emulator.stop().unwrap();
    Run {
        cycles,
        rms: (sum_sq / cycles as f64).sqrt(),
        outcome,
        first_disabled,
        lost_replies,
        lost_responses,
        received,
        report: Report {
            steps,
            failure,
            mocap,
        },
        peak,
        tail_peak,
        final_phi,
        idle,
    }
}
#[test]
fn doggo_balances_through_two_odrives_and_a_lossy_mocap_stream_over_ptys() {
    let cycles = (DURATION_S * RATE_HZ).round() as u64;
    let run = run(cycles, PATIENT, 0..0, Some(CORRUPT_AT));
    let (report, received) = (&run.report, run.received);
    let wall = run.outcome.timing.wall_s;
    eprintln!(
        "{cycles} cycles over 2 ODrive ptys + MoCap pty in {wall:.2} s ({:.0} cycles/s); \
         body angle RMS {:.4} rad, peak {:.4} rad, last second {:.4} rad; \
         MoCap sampled {}, lost {}, corrupted {}, delivered {}; received {}, gaps {}",
        cycles as f64 / wall.max(1e-9),
        run.rms,
        run.peak,
        run.tail_peak,
        report.mocap.sampled,
        report.mocap.lost,
        report.mocap.corrupted,
        report.mocap.delivered,
        received.packets,
        received.missed,
    );
    assert_eq!(run.outcome.timing.cycles, run.cycles);
    assert!(report.failure.is_none(), "{:?}", report.failure);
    assert_eq!(
        run.outcome.tripped_cycles, 0,
        "the safety layer never tripped"
    );
    assert_eq!(run.lost_replies, 0);
    assert!(report.steps >= cycles, "{} steps", report.steps);
    assert!(
        report.mocap.lost > 0,
        "the radio lost packets: {:?}",
        report.mocap
    );
    assert!(
        received.missed > 0,
        "the backend saw the gaps: {received:?}"
    );
    assert_eq!(report.mocap.corrupted, 1);
    assert_eq!(
        received.corrupted, 1,
        "the corrupted packet was rejected: {received:?}"
    );
    assert!(run.peak < 0.15, "body angle stays bounded ({})", run.peak);
    assert!(
        run.tail_peak < 0.01,
        "body angle recovers ({})",
        run.tail_peak
    );
    assert!(run.rms < 0.05, "body angle RMS {}", run.rms);
    assert!(run.idle, "every axis idle at the end");
}

#[test]
fn doggo_balances_on_firmware_0_4_current_setpoints_and_encoder_counts() {
    let toml = DOGGO_TOML.replace("firmware = \"0.5\"", "firmware = \"0.4\"");
    assert_ne!(toml, DOGGO_TOML);
    let run = run_config(&toml, 1000, PATIENT, 0..0, None);
    assert_eq!(
        run.outcome.tripped_cycles, 0,
        "the safety layer never tripped"
    );
    assert!(run.peak < 0.15, "body angle stays bounded ({})", run.peak);
    assert!(
        run.final_phi.abs() < 0.01,
        "body angle recovers ({})",
        run.final_phi
    );
    assert!(run.idle, "every axis idle at the end");
}

/// The bent knee carries 10.28 A on hardware: the backend adds the file's `hold_current` to
/// every command it writes, and the emulated boards add nothing of their own (the simulation
/// is handed the boards' current less the file's hold, which its motors add back), so the
/// emulated Doggo stands only through the backend's hold. Without the key the knee folds under
/// the body and the safety layer trips.
#[test]
fn the_emulated_doggo_stands_on_the_backends_hold_current() {
    let config = parse(DOGGO_TOML);
    let hold = config.actuators[0].hold_current;
    assert!((hold - 10.2777).abs() < 1e-9, "{hold}");
    let (bus, emulator) = start_emulator(&config);
    assert_eq!(bus.holds, [hold, 0.0]);
    // One enabled zero command: every knee axis carries the hold, the simulation is handed
    // zero about it.
    let transports = (0..bus.ports.len())
        .map(|board| open(emulator.board_path(board).unwrap()))
        .collect();
    let radio = open(emulator.mocap_path().unwrap());
    let mut hardware =
        FileOdrive::connect_with_mocap(transports, Some(radio), bus.clone(), &patient()).unwrap();
    let mut frame = SensorFrame::<5>::default();
    Hardware::<5, 2>::read(&mut hardware, &mut frame).unwrap();
    let zero = CommandFrame {
        values: [0.0, 0.0],
        enable: true,
    };
    Hardware::<5, 2>::write(&mut hardware, &zero).unwrap();
    Hardware::<5, 2>::read(&mut hardware, &mut frame).unwrap();
    for (board, sign) in [(0, 1.0), (1, -1.0)] {
        let device = emulator.device(board).unwrap();
        let knee = f64::from(lock_device(&device).commanded_current(0).unwrap());
        assert!((knee - sign * hold).abs() < 1e-3, "board {board}: {knee} A");
    }
    let handed = emulator.with_physics(|physics| physics.last_command().to_vec());
    assert!(
        handed.iter().all(|c| c.abs() < 1e-3),
        "behind the boards the simulation gets no second hold: {handed:?}"
    );
    hardware.shutdown().unwrap();
    emulator.stop().unwrap();

    let with = run(1000, PATIENT, 0..0, None);
    assert_eq!(with.outcome.tripped_cycles, 0);
    assert!(with.final_phi.abs() < 0.01, "stands: {}", with.final_phi);

    let line = "hold_current = 10.2777\n";
    assert!(DOGGO_TOML.contains(line));
    let without = run_config(&DOGGO_TOML.replacen(line, "", 1), 1000, PATIENT, 0..0, None);
    println!(
        "with the hold: final body angle {:.5} rad; without: peak {:.3} rad, tripped at cycle {:?}",
        with.final_phi, without.peak, without.first_disabled
    );
    assert!(without.outcome.tripped_cycles > 0, "the knee folds");
    assert!(without.first_disabled.is_some_and(|c| c < 200));
}

#[test]
fn one_lost_odrive_reply_makes_one_cycle_stale_and_the_run_goes_on() {
    let run = run(1000, PATIENT, 400..401, None);
    assert_eq!(run.lost_responses, 1);
    assert_eq!(run.lost_replies, 1, "the backend saw the loss");
    assert_eq!(run.outcome.timing.cycles, 1000);
    assert_eq!(
        run.outcome.tripped_cycles, 0,
        "one stale sample is not a trip"
    );
    assert_eq!(run.first_disabled, None);
    assert!(
        run.final_phi.abs() < 0.02,
        "still balancing: {}",
        run.final_phi
    );
}

#[test]
fn losing_a_boards_replies_trips_the_stale_sensor_watchdog_and_disables_the_motors() {
    let config = parse(DOGGO_TOML);
    let max_stale = config
        .sensors
        .iter()
        .filter_map(|s| s.max_stale_cycles)
        .min()
        .unwrap();
    let (from, to) = (200, 200 + u64::from(max_stale) + 10);
    // A short timeout around the losses keeps the lost cycles quick.
    let run = run(300, Duration::from_millis(20), from..to, None);
    assert!(
        run.lost_replies >= to - from,
        "{} lost replies seen",
        run.lost_replies
    );
    let trip = run
        .first_disabled
        .expect("the safety layer disabled the motors");
    assert!(
        trip > from && trip <= from + u64::from(max_stale) + 2,
        "losses from cycle {from}, stale limit {max_stale}, disabled at {trip}"
    );
    assert!(run.outcome.tripped_cycles > 0);
    assert!(run.idle, "every axis idle at the end");
}

#[test]
fn emulating_the_boards_prints_the_boards_and_the_mocap_terminal_and_stops_on_the_flag() {
    use std::io::Write;
    use std::sync::atomic::Ordering;
    use std::sync::{Arc, Mutex};

    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);
    impl Write for Shared {
        fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(bytes);
            Ok(bytes.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    let config = parse(DOGGO_TOML);
    let stop = Arc::new(AtomicBool::new(false));
    let out = Shared::default();
    let thread = {
        let (stop, mut out) = (Arc::clone(&stop), out.clone());
        std::thread::spawn(move || {
            // `upright emulate odrive --physics doggo`'s default radio: 50 ms, 2 % lost.
            let delivery = Some((0.05, 0.02));
            upright::app::emulate_robot::emulate_odrive_boards(&config, delivery, &stop, &mut out)
        })
    };
    let lines = loop {
        let text = String::from_utf8(out.0.lock().unwrap().clone()).unwrap();
        let lines: Vec<String> = text.lines().map(str::to_owned).collect();
        if lines.len() >= 3 || thread.is_finished() {
            break lines;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    assert_eq!(lines.len(), 3, "two boards and the MoCap stream: {lines:?}");
    for line in &lines {
        assert!(Path::new(line).exists(), "{line}");
    }
    // A client on board 0 sees an ODrive.
    let mut client = upright_drivers::odrive::Client::new(open(Path::new(&lines[0])), patient());
    client.connect().unwrap();
    assert_eq!(client.read("vbus_voltage").unwrap().as_f64(), 24.0);
    stop.store(true, Ordering::Release);
    let summary = thread.join().unwrap().unwrap();
    assert!(
        summary.starts_with("0 control periods simulated"),
        "nothing commanded the axes: {summary}"
    );
    assert!(!summary.contains("stopped"), "{summary}");
}
