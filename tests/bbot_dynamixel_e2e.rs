#![cfg(unix)]
//! Bbot balancing on Dynamixel Protocol 2.0 bytes: the simulated robot sits behind an emulated
//! bus (two wheel servos, two leg servos, the IMU) served on a pseudo-terminal by its own
//! thread, stepped by the host's Sync Write of Goal PWM; the loop runs in lockstep against
//! the Dynamixel backend of robot files (`FileDynamixel`, with the simulation built from
//! bbot.toml and bbot.urdf behind the bus) over a `SerialTransport` opened on the terminal's
//! path. One test balances
//! through a push; one loses a single status packet, which only makes one sample stale (the run
//! goes on balancing); one loses the servos' replies for longer than the sensors may be stale,
//! and checks that the safety layer's stale-sensor watchdog trips and the wheels are disabled,
//! without a panic.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use upright::backend::{file_bus_devices, FileBus, FileBusPhysics, FileDynamixel};
use upright::config::RobotConfig;
use upright::robot::build_controller_discrete;
use upright::runner::{run_loop, Pace, RealtimeOptions, RunOptions};
use upright_core::Controller;
use upright_drivers::dynamixel::control_table::address;
use upright_drivers::dynamixel::device::EmulatedBus;
use upright_drivers::dynamixel::{Master, PtyServer, SerialTransport};
use upright_sim::RobotSim;

const BBOT_TOML: &str = include_str!("../robots/bbot.toml");
/// Generous: the emulator thread shares two cores with builds, and only the injected loss
/// may time out. Timing is never asserted.
const MARGIN: Duration = Duration::from_millis(1000);
/// The longest bus watchdog, for the same reason.
const WATCHDOG: Duration = Duration::from_millis(2540);

type BbotController = Controller<nalgebra::U5, 2, 5>;

/// The robot config, the controller designed on the sampled linearization of the simulation
/// built from the robot's files (as `upright run` designs), and that simulation.
fn robot() -> (RobotConfig, BbotController, RobotSim) {
    let config = RobotConfig::from_str_at(BBOT_TOML, Path::new("robots/bbot.toml")).unwrap();
    let mut sim = RobotSim::new(&config).unwrap();
    let model = sim.linearize();
    let (controller, _) =
        build_controller_discrete::<nalgebra::U5, 2, 5>(&config, model.ad, model.bd).unwrap();
    (config, controller, sim)
}

/// The simulation coupled to the bus.
fn physics(config: &RobotConfig, sim: RobotSim, bus: &FileBus) -> FileBusPhysics {
    FileBusPhysics::new(sim, bus, config).unwrap()
}

/// The emulated bus with the physics, served on a pseudo-terminal by a thread.
struct Emulator {
    path: PathBuf,
    stop: Arc<AtomicBool>,
    thread: JoinHandle<(PtyServer, FileBusPhysics)>,
}

impl Emulator {
    fn start(bus: &FileBus, mut physics: FileBusPhysics) -> Self {
        let mut server = PtyServer::open(file_bus_devices(bus), None).unwrap();
        physics.publish(server.bus_mut());
        let path = server.path().to_path_buf();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = std::thread::spawn(move || {
            let served = server.serve_with(&flag, &mut physics);
            served.expect("the emulator serves until stopped");
            (server, physics)
        });
        Self { path, stop, thread }
    }

    fn master(&self, margin: Duration) -> Master<SerialTransport> {
        let transport = SerialTransport::open(&self.path.to_string_lossy(), 1_000_000).unwrap();
        let link = transport.link(Duration::from_micros(500));
        Master::new(transport, link).with_margin(margin)
    }

    fn stop(self) -> (EmulatedBus, FileBusPhysics) {
        self.stop.store(true, Ordering::Relaxed);
        let (server, physics) = self.thread.join().expect("the emulator thread ran");
        (server.into_bus(), physics)
    }
}

fn lockstep(config: &RobotConfig, cycles: u64) -> RunOptions {
    RunOptions {
        pace: Pace::Lockstep,
        period: Duration::from_secs_f64(1.0 / *config.loop_.rate_hz.get_ref()),
        cycles,
        realtime: RealtimeOptions::default(),
    }
}

#[test]
fn bbot_balances_through_a_push_over_the_pty() {
    let (config, mut controller, sim) = robot();
    let bus = FileBus::from_robot(&config)
        .unwrap()
        .with_watchdog(WATCHDOG)
        .unwrap();
    let rate = *config.loop_.rate_hz.get_ref();
    // 10 s of sim time at the config's 1 kHz: the whole demo scenario, push at 3 s (the
    // simulation applies the file's push).
    let cycles = (config.loop_.duration_s * rate).round() as u64;
    let push_step = (config.sim.push_at_s.unwrap() * rate).round() as u64;
    let emulator = Emulator::start(&bus, physics(&config, sim, &bus));
    let mut hardware = FileDynamixel::connect(emulator.master(MARGIN), bus.clone()).unwrap();

    let (mut sum_sq, mut peak_after_push, mut tail_peak) = (0.0, 0.0f64, 0.0f64);
    let tail_start = cycles - rate as u64;
    let outcome = run_loop(
        &mut hardware,
        &mut controller,
        &lockstep(&config, cycles),
        &AtomicBool::new(false),
        None,
        |cycle, _, sensors, _| {
            let pitch = sensors.values[0];
            sum_sq += pitch * pitch;
            if cycle > push_step {
                peak_after_push = peak_after_push.max(pitch.abs());
            }
            if cycle >= tail_start {
                tail_peak = tail_peak.max(pitch.abs());
            }
        },
    )
    .expect("no bus error in the whole run");
    hardware.shutdown().expect("torque off on every servo");
    let (emulated, physics) = emulator.stop();

    let rms = (sum_sq / cycles as f64).sqrt();
    let wall = outcome.timing.wall_s;
    eprintln!(
        "{cycles} cycles over the pty in {wall:.2} s ({:.0} cycles/s); pitch RMS {rms:.4} rad, \
         peak after the push {peak_after_push:.4} rad, last second {tail_peak:.4} rad",
        cycles as f64 / wall.max(1e-9)
    );
    assert_eq!(outcome.timing.cycles, cycles);
    assert_eq!(outcome.tripped_cycles, 0, "the safety layer never tripped");
    assert!(physics.failure().is_none(), "{:?}", physics.failure());
    // One step per Sync Write of Goal PWM: every cycle's, and the runner's final safe command.
    assert_eq!(physics.steps(), cycles + 1);
    assert!(
        peak_after_push > 0.01,
        "the push moved the robot ({peak_after_push})"
    );
    assert!(
        peak_after_push < 0.3,
        "pitch stays bounded ({peak_after_push})"
    );
    assert!(tail_peak < 0.02, "pitch recovers ({tail_peak})");
    let pitch = physics.sim().plant().state()[1];
    assert!(pitch.abs() < 0.02, "true pitch {pitch}");
    for id in bus.ids() {
        let servo = emulated.servo(id).unwrap();
        assert!(!servo.torque_enabled(), "servo {id} torque off at the end");
    }
}

/// Runs `cycles` lockstep cycles with the servos' reply dropped at each step of `lost`;
/// returns the outcome, the first cycle whose command was disabled, the backend's count of
/// lost replies, and the emulator's state.
fn run_with_losses(
    lost: std::ops::Range<u64>,
    cycles: u64,
    margin: Duration,
) -> (
    upright::runner::RunOutcome,
    Option<u64>,
    u64,
    EmulatedBus,
    FileBusPhysics,
    FileBus,
) {
    let (config, mut controller, sim) = robot();
    let bus = FileBus::from_robot(&config)
        .unwrap()
        .with_watchdog(WATCHDOG)
        .unwrap();
    let (short_from, short_to) = (lost.start.saturating_sub(2), lost.end + 1);
    let physics = lost.fold(physics(&config, sim, &bus), FileBusPhysics::drop_reply_at);
    let emulator = Emulator::start(&bus, physics);
    // Setup and every cycle outside the losses wait the generous margin, so a host or an
    // emulator descheduled on a loaded machine loses nothing there; only around the injected
    // losses is the margin `margin`, to keep them quick (a spurious timeout there is one more
    // loss inside the window, which changes nothing).
    let mut hardware = FileDynamixel::connect(emulator.master(MARGIN), bus.clone()).unwrap();

    let mut first_disabled = None;
    let outcome = run_loop(
        &mut hardware,
        &mut controller,
        &lockstep(&config, cycles),
        &AtomicBool::new(false),
        None,
        |cycle, hw: &mut FileDynamixel<_>, _, command| {
            if !command.enable && first_disabled.is_none() {
                first_disabled = Some(cycle);
            }
            if cycle == short_from {
                hw.master_mut().set_margin(margin);
            } else if cycle == short_to {
                hw.master_mut().set_margin(MARGIN);
            }
        },
    )
    .expect("lost replies are not a run error below the limit");
    let lost_replies = hardware.lost_replies();
    drop(hardware); // turns torque off on every servo, as shutdown does
    let (emulated, physics) = emulator.stop();
    (
        outcome,
        first_disabled,
        lost_replies,
        emulated,
        physics,
        bus,
    )
}

#[test]
fn one_lost_status_packet_makes_one_sample_stale_and_the_run_goes_on() {
    let cycles = 1000;
    let (outcome, first_disabled, lost, emulated, physics, _) =
        run_with_losses(200..201, cycles, MARGIN);
    assert_eq!(emulated.dropped_replies(), 1);
    assert_eq!(lost, 1, "the backend saw the loss");
    assert_eq!(outcome.timing.cycles, cycles);
    assert_eq!(outcome.tripped_cycles, 0, "one stale sample is not a trip");
    assert_eq!(first_disabled, None);
    let pitch = physics.sim().plant().state()[1];
    assert!(pitch.abs() < 0.05, "still balancing: pitch {pitch}");
}

#[test]
fn losing_the_servos_replies_trips_the_stale_sensor_watchdog_and_disables_the_wheels() {
    let config = RobotConfig::from_str_at(BBOT_TOML, Path::new("robots/bbot.toml")).unwrap();
    let max_stale = config
        .sensors
        .iter()
        .filter_map(|s| s.max_stale_cycles)
        .min()
        .unwrap();
    let (from, to) = (200, 200 + u64::from(max_stale) + 10);
    // A short reply margin around the losses keeps the lost cycles quick.
    let (outcome, first_disabled, lost, emulated, physics, bus) =
        run_with_losses(from..to, 400, Duration::from_millis(20));
    assert!(lost >= to - from, "{lost} lost replies seen");
    let trip = first_disabled.expect("the safety layer disabled the wheels");
    assert!(
        trip > from && trip <= from + u64::from(max_stale) + 1,
        "losses from cycle {from}, stale limit {max_stale}, disabled at {trip}"
    );
    assert!(outcome.tripped_cycles > 0);
    // The trip latches: every later step ran with the wheels off, and they end off.
    assert!(
        !physics.last_enabled(),
        "the last step ran with the wheels off"
    );
    for id in bus.drive_ids() {
        let servo = emulated.servo(id).unwrap();
        assert!(!servo.torque_enabled(), "wheel {id} torque off");
        assert_eq!(
            servo.value_at(address::GOAL_PWM),
            Some(0),
            "wheel {id} Goal PWM"
        );
    }
}

/// The emulated servos coupled to the simulation keep sim time: a host silent for three times
/// the default Bus Watchdog (100 ms) by the wall clock, as a host descheduled on a loaded
/// machine is, has missed no period in sim time, so the watchdog must not trip and the next
/// command must still drive the wheels. (It tripped: the servos' clocks ran on the wall clock,
/// and a loaded CI machine made `upright run --backend dynamixel` on the emulator fall.)
#[test]
fn the_emulated_servos_bus_watchdog_runs_in_sim_time() {
    use upright_core::{CommandFrame, Hardware, SensorFrame};
    use upright_drivers::dynamixel::control_table::item;
    let (config, _, sim) = robot();
    let bus = FileBus::from_robot(&config).unwrap(); // the default 100 ms watchdog
    let emulator = Emulator::start(&bus, physics(&config, sim, &bus));
    let mut hardware = FileDynamixel::connect(emulator.master(MARGIN), bus.clone()).unwrap();
    let watchdog = item("bus watchdog").unwrap();
    let command = CommandFrame {
        values: [100.0, 100.0],
        enable: true,
    };
    let mut sensors = SensorFrame::<5>::default();
    for _ in 0..5 {
        Hardware::<5, 2>::read(&mut hardware, &mut sensors).unwrap();
        Hardware::<5, 2>::write(&mut hardware, &command).unwrap();
    }
    std::thread::sleep(Duration::from_millis(300));
    let setting = hardware
        .master_mut()
        .read_item(bus.drive_ids()[0], watchdog);
    assert_eq!(
        setting.ok(),
        Some(5),
        "the bus watchdog tripped in wall-clock time"
    );
    drop(hardware);
    emulator.stop();
}
