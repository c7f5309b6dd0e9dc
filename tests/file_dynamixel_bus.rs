//! A two-wheeled balancer with an IMU and held leg servos on one Dynamixel bus, run from its
//! files alone: Bbot's robot file and URDF copied under another name (`wheelbot`), so that only
//! the generic Dynamixel backend (`FileDynamixel`) and its emulator (`FileBusPhysics` over the
//! generic simulation) serve it, no Bbot code. It balances through its push over the emulated
//! bus (in memory, and `upright emulate --robot` + `upright run --backend dynamixel` over a
//! pseudo-terminal), with figures close to the dedicated Bbot backend's it replaced; a
//! lost reply only makes one sample stale; `upright check` counts the IMU and the legs on the
//! wire; bad bus files are refused naming the file and the key.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use upright::app::file_controller::file_controller;
use upright::app::{LoadedRobot, RunSettings};
use upright::backend::{file_bus_devices, FileBus, FileBusPhysics, FileDynamixel};
use upright::config::RobotConfig;
use upright::runner::{run_loop, LoopController, Pace, RealtimeOptions, RunOptions};
use upright_core::Hardware;
use upright_drivers::dynamixel::control_table::address;
use upright_drivers::dynamixel::device::BusHook;
use upright_drivers::dynamixel::wire_time::LinkTiming;
use upright_drivers::dynamixel::{EmulatedTransport, Master};
use upright_sim::RobotSim;

#[cfg(unix)]
mod common_cli;
mod common_emulator;
use common_cli::{root, run as upright, text, Scratch};

/// A fresh folder for one test, removed when the test ends.
fn scratch(name: &str) -> Scratch {
    Scratch::new("file-dynamixel", name)
}

/// Bbot's robot file as `wheelbot.toml` in `dir`, its URDF copied beside it, with `edits`
/// (`from`, `to`) applied to the text.
fn wheelbot(dir: &Path, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(root().join("robots/bbot.toml")).unwrap();
    text = text.replacen("name = \"bbot\"", "name = \"wheelbot\"", 1);
    for (from, to) in edits {
        assert!(text.contains(from), "the file has `{from}`");
        text = text.replacen(from, to, 1);
    }
    std::fs::copy(root().join("robots/bbot.urdf"), dir.join("bbot.urdf")).unwrap();
    let path = dir.join("wheelbot.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn link() -> LinkTiming {
    LinkTiming {
        baud: 1_000_000,
        latency_timer: Duration::ZERO,
        return_delay: Duration::from_micros(500),
    }
}

fn lockstep(cycles: u64, rate: f64) -> RunOptions {
    RunOptions {
        pace: Pace::Lockstep,
        period: Duration::from_secs_f64(1.0 / rate),
        cycles,
        realtime: RealtimeOptions::default(),
    }
}

/// The figures of one balancing run: pitch RMS, peak after the push, peak of the last second.
#[derive(Debug, Clone, Copy)]
struct Figures {
    rms: f64,
    peak_after_push: f64,
    tail_peak: f64,
    tripped: u64,
}

/// Runs `cycles` lockstep cycles of `controller` on `hardware`, pitch in sensor channel 0.
fn balance<H, C>(hardware: &mut H, controller: &mut C, cycles: u64, rate: f64, push: u64) -> Figures
where
    H: Hardware<5, 2>,
    H::Error: std::fmt::Display,
    C: LoopController<5, 2>,
{
    let (mut sum_sq, mut peak, mut tail) = (0.0, 0.0f64, 0.0f64);
    let tail_start = cycles - rate as u64;
    let outcome = run_loop(
        hardware,
        controller,
        &lockstep(cycles, rate),
        &AtomicBool::new(false),
        None,
        |cycle, _, sensors, _| {
            let pitch = sensors.values[0];
            sum_sq += pitch * pitch;
            if cycle > push {
                peak = peak.max(pitch.abs());
            }
            if cycle >= tail_start {
                tail = tail.max(pitch.abs());
            }
        },
    )
    .unwrap_or_else(|e| panic!("no bus error in the whole run: {e}"));
    assert_eq!(outcome.timing.cycles, cycles);
    Figures {
        rms: (sum_sq / cycles as f64).sqrt(),
        peak_after_push: peak,
        tail_peak: tail,
        tripped: outcome.tripped_cycles,
    }
}

/// The robot file's bus and simulation, coupled in memory behind the generic backend.
fn file_backend(
    robot: &LoadedRobot,
    physics: impl FnOnce(FileBusPhysics) -> FileBusPhysics,
) -> FileDynamixel<EmulatedTransport<FileBusPhysics>> {
    let bus = FileBus::from_robot(&robot.config).unwrap();
    let sim = RobotSim::new(&robot.config).unwrap();
    let physics = physics(FileBusPhysics::new(sim, &bus, &robot.config).unwrap());
    let mut transport = EmulatedTransport::with_hook(file_bus_devices(&bus), physics);
    let (emulated, physics) = transport.parts_mut();
    physics.publish(emulated);
    FileDynamixel::connect(Master::new(transport, link()), bus).unwrap()
}

fn load(path: &Path) -> LoadedRobot {
    LoadedRobot::from_path(path, &RunSettings::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// Bbot's figures on its dedicated backend and simulation (`BbotDynamixel` and
/// `BbotBusPhysics`, since removed), over the same in-memory bus with the same push, measured
/// with this test's `balance` when the generic bus first carried an IMU (commit 1828798).
const DEDICATED: Figures = Figures {
    rms: 0.013949,
    peak_after_push: 0.0738,
    tail_peak: 0.0003,
    tripped: 0,
};

#[test]
fn a_renamed_bbot_balances_through_its_imu_and_wheel_servos_on_the_generic_bus() {
    let dir = scratch("balance");
    let robot = load(&wheelbot(&dir, &[]));
    assert_eq!(robot.title(), "Wheelbot");
    let (rate, cycles) = (robot.rate_hz(), robot.cycles());
    let push = (robot.config.sim.push_at_s.unwrap() * rate).round() as u64;
    let mut hardware = file_backend(&robot, |p| p);
    let (mut controller, _) =
        file_controller::<5, 2>(&robot, &mut RobotSim::new(&robot.config).unwrap()).unwrap();
    let files = balance(&mut hardware, &mut controller, cycles, rate, push);
    hardware.shutdown().expect("torque off on every servo");

    let physics = hardware.master().transport().hook();
    assert!(physics.failure().is_none(), "{:?}", physics.failure());
    // One step per Sync Write of Goal PWM: every cycle's, and the runner's final safe command.
    assert_eq!(physics.steps(), cycles + 1);
    let truth = physics.sim().plant().state();
    let emulated = hardware.master().transport().bus();
    for id in [1, 2, 3, 4] {
        let servo = emulated.servo(id).unwrap();
        assert!(!servo.torque_enabled(), "servo {id} torque off at the end");
    }
    for id in [3, 4] {
        let leg = emulated.servo(id).unwrap();
        assert_eq!(leg.value_at(address::OPERATING_MODE), Some(3), "leg {id}");
    }

    let dedicated = DEDICATED;
    println!("files on the generic bus: {files:?}\ndedicated Bbot backend:   {dedicated:?}");
    assert_eq!(files.tripped, 0, "the safety layer never tripped");
    assert!(files.peak_after_push > 0.01, "the push moved the robot");
    assert!(files.peak_after_push < 0.3, "pitch stays bounded");
    assert!(
        files.tail_peak < 0.02,
        "pitch recovers ({})",
        files.tail_peak
    );
    assert!(truth[1].abs() < 0.02, "true pitch {}", truth[1]);
    // The files' design model agrees with the dedicated one within 0.5 % (crates/sim's
    // robot_files test), so the two runs over the bus do too: 0.0737 against 0.0738 rad peak,
    // 0.01393 against 0.01395 rad RMS.
    let ratio = files.peak_after_push / dedicated.peak_after_push;
    assert!((0.97..1.03).contains(&ratio), "peak ratio {ratio}");
    let ratio = files.rms / dedicated.rms;
    assert!((0.97..1.03).contains(&ratio), "RMS ratio {ratio}");
    assert!(
        (files.tail_peak - dedicated.tail_peak).abs() < 1e-3,
        "last second {} against {}",
        files.tail_peak,
        dedicated.tail_peak
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_lost_reply_makes_one_sample_stale_and_the_run_goes_on() {
    let dir = scratch("loss");
    let robot = load(&wheelbot(&dir, &[]));
    let rate = robot.rate_hz();
    let mut hardware = file_backend(&robot, |p| p.drop_reply_at(200));
    let (mut controller, _) =
        file_controller::<5, 2>(&robot, &mut RobotSim::new(&robot.config).unwrap()).unwrap();
    let figures = balance(&mut hardware, &mut controller, 1000, rate, 1000);
    assert_eq!(hardware.lost_replies(), 1, "the backend saw the loss");
    assert_eq!(hardware.master().transport().bus().dropped_replies(), 1);
    assert_eq!(figures.tripped, 0, "one stale sample is not a trip");
    let truth = hardware.master().transport().hook().sim().plant().state();
    assert!(truth[1].abs() < 0.05, "still balancing: pitch {}", truth[1]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The number after `label` on the summary line that has it.
fn figure(summary: &str, label: &str) -> f64 {
    let line = summary.lines().find(|l| l.contains(label)).expect(label);
    let rest = line.split(label).nth(1).unwrap_or_default();
    rest.split_whitespace()
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("a number in `{line}`"))
}

#[cfg(unix)]
#[test]
fn upright_emulate_and_run_balance_it_over_a_pseudo_terminal() {
    let dir = scratch("cli");
    let path = wheelbot(&dir, &[]);
    let file = path.display().to_string();
    let (emulator, pty) = common_emulator::start(&["--robot", &file]);
    let log = dir.display().to_string();
    let out = upright(&[
        "run",
        "--robot",
        &file,
        "--backend",
        "dynamixel",
        "--port",
        &pty,
        "--log",
        &log,
    ]);
    let emulated = common_emulator::stop(emulator);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", text(&out.stderr));
    assert!(stdout.contains("on the Dynamixel bus at"), "{stdout}");
    assert!(stdout.contains("recovered            yes"), "{stdout}");
    assert!(stdout.contains("0 tripped cycles"), "{stdout}");
    let said = text(&emulated.stderr);
    assert!(emulated.status.success(), "{said}");
    assert!(said.contains("10001 control periods simulated"), "{said}");
    // The same loop on the same bytes as in memory: the same run, whatever the pty's timing.
    let robot = load(&path);
    let push = (robot.config.sim.push_at_s.unwrap() * robot.rate_hz()).round() as u64;
    let mut hardware = file_backend(&robot, |p| p);
    let (mut controller, _) =
        file_controller::<5, 2>(&robot, &mut RobotSim::new(&robot.config).unwrap()).unwrap();
    let memory = balance(
        &mut hardware,
        &mut controller,
        robot.cycles(),
        robot.rate_hz(),
        push,
    );
    let peak = figure(&stdout, "peak after the push");
    assert!(
        (peak - memory.peak_after_push).abs() < 1e-3,
        "pty {peak} vs in memory {}",
        memory.peak_after_push
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn upright_check_times_the_imu_and_the_leg_servos_on_the_wire() {
    let dir = scratch("check");
    let whole = wheelbot(&dir, &[]);
    let out = upright(&["check", "--robot", &whole.display().to_string()]);
    let report = text(&out.stdout);
    assert!(report.contains("4 servos and an IMU"), "{report}");
    let with = figure(&report, "an IMU: ");
    let bare_dir = scratch("check-bare");
    let bare = wheelbot(&bare_dir, &[("leg_ids = [3, 4]", "leg_ids = []")]);
    let out = upright(&["check", "--robot", &bare.display().to_string()]);
    let report = text(&out.stdout);
    assert!(report.contains("2 servos and an IMU"), "{report}");
    let without = figure(&report, "an IMU: ");
    // Two more servos in the Fast Sync Read cost wire time, and so does the IMU's Bulk Read.
    assert!(with > without, "{with} with the legs, {without} without");
    let blind_dir = scratch("check-blind");
    let blind = wheelbot(&blind_dir, &[("imu_id = 100", "")]);
    let out = upright(&["check", "--robot", &blind.display().to_string()]);
    let report = text(&out.stdout);
    assert!(report.contains("4 servos and no IMU"), "{report}");
    let no_imu = figure(&report, "no IMU: ");
    assert!(with > no_imu, "{with} with the IMU, {no_imu} without");
    std::fs::remove_dir_all(&blind_dir).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&bare_dir).unwrap();
}

/// The error reading a `wheelbot` file with `edits`, as text.
fn refused(edits: &[(&str, &str)]) -> String {
    let dir = scratch("bad");
    let path = wheelbot(&dir, edits);
    let error = RobotConfig::from_path(&path)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_else(|| {
            let config = RobotConfig::from_path(&path).unwrap();
            FileBus::from_robot(&config).err().unwrap_or_default()
        });
    std::fs::remove_dir_all(&dir).unwrap();
    error
}

#[test]
fn bad_bus_files_are_refused_naming_the_file_and_the_key() {
    let leg_on_a_wheel = refused(&[("leg_ids = [3, 4]", "leg_ids = [3, 2]")]);
    assert!(
        leg_on_a_wheel.contains("wheelbot.toml:")
            && leg_on_a_wheel.contains("key `backend.leg_ids[1]`")
            && leg_on_a_wheel.contains("Dynamixel ID 2 is also the servo of actuator `pwm_right`"),
        "{leg_on_a_wheel}"
    );
    let imu_on_a_wheel = refused(&[("imu_id = 100", "imu_id = 1")]);
    assert!(
        imu_on_a_wheel.contains("key `backend.imu_id`")
            && imu_on_a_wheel.contains("Dynamixel ID 1 is also the servo of actuator `pwm_left`"),
        "{imu_on_a_wheel}"
    );
    let broadcast = refused(&[("imu_id = 100", "imu_id = 254")]);
    assert!(
        broadcast.contains("key `backend.imu_id` = 254: expected a unicast Dynamixel ID"),
        "{broadcast}"
    );
    let two_ids = refused(&[("limit = 885.0", "limit = 885.0\ndynamixel_id = 7")]);
    assert!(
        two_ids.contains("key `backend.ids[0]`") && two_ids.contains("dynamixel_id = 7"),
        "{two_ids}"
    );
    let not_its_joint = refused(&[(
        "joint = \"wheel_left_joint\"   #",
        "joint = \"no_such_joint\"   #",
    )]);
    assert!(
        not_its_joint.contains("key `sensors.wheel_velocity_left.joint`")
            && not_its_joint.contains("not one of the joints of state `wheel_rate`"),
        "{not_its_joint}"
    );
    // Without its joint a wheel's reading could be either servo: the bus says which key to add.
    let which_wheel = refused(&[("joint = \"wheel_left_joint\"   #", "#")]);
    assert!(
        which_wheel.starts_with("sensors.wheel_velocity_left.joint: state `wheel_rate` is the mean of joints wheel_left_joint, wheel_right_joint"),
        "{which_wheel}"
    );
    let no_imu = refused(&[("imu_id = 100", "")]);
    assert!(
        no_imu.starts_with("backend.imu_id: sensor `pitch` reads link `body`"),
        "{no_imu}"
    );
}

/// A hook that steps nothing: the bus's devices as they were set.
struct Still;

impl BusHook for Still {
    fn after_packet(
        &mut self,
        _: &mut upright_drivers::dynamixel::device::EmulatedBus,
        _: &upright_drivers::dynamixel::InstructionPacket<'_>,
    ) {
    }
}

#[test]
fn the_backend_reads_each_wheel_from_its_own_servo_and_the_imu_in_si_units() {
    use upright_core::SensorFrame;
    use upright_drivers::dynamixel::units::{rad_to_position, rpm_to_velocity};
    use upright_drivers::dynamixel::{ImuState, PresentState};
    let dir = scratch("channels");
    let robot = load(&wheelbot(&dir, &[]));
    let bus = FileBus::from_robot(&robot.config).unwrap();
    let mut emulated = file_bus_devices(&bus);
    for (id, rpm) in [(1, 10.0), (2, -20.0)] {
        emulated.servo_mut(id).unwrap().set_present(PresentState {
            velocity: rpm_to_velocity(rpm),
            position: rad_to_position(0.5),
            ..PresentState::default()
        });
    }
    let imu = ImuState::of_body(0.1234, [0.5, -1.25, 0.75], 9);
    emulated.imu_mut(100).unwrap().set_state(&imu);
    let transport = EmulatedTransport::with_hook(emulated, Still);
    let mut hardware = FileDynamixel::connect(Master::new(transport, link()), bus).unwrap();
    let mut frame = SensorFrame::<5>::default();
    Hardware::<5, 2>::read(&mut hardware, &mut frame).unwrap();
    let rad_per_s = |rpm: f64| rpm * std::f64::consts::TAU / 60.0;
    // pitch, pitch_rate, yaw_rate, wheel_velocity_left, wheel_velocity_right
    let expected = [0.1234, -1.25, 0.75, rad_per_s(10.0), rad_per_s(-20.0)];
    for (i, (got, want)) in frame.values.iter().zip(expected).enumerate() {
        // Within one raw unit: 0.1 mrad, 1 mrad/s, 0.229 rpm.
        assert!((got - want).abs() < 0.025, "channel {i}: {got} vs {want}");
        assert!(frame.fresh[i], "channel {i} fresh");
    }
    // The IMU's Sample Count did not move: its channels are stale, the servos' fresh.
    Hardware::<5, 2>::read(&mut hardware, &mut frame).unwrap();
    assert_eq!(frame.fresh, [false, false, false, true, true]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A transport whose replies have the byte at `flip` (counted over every reply byte read)
/// XORed with its mask.
struct Corrupting<T> {
    inner: T,
    flip: (usize, u8),
    at: usize,
}

impl<T: upright_drivers::dynamixel::Transport> upright_drivers::dynamixel::Transport
    for Corrupting<T>
{
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), upright_drivers::dynamixel::Error> {
        self.inner.write_all(bytes)
    }

    fn read_until(
        &mut self,
        buf: &mut [u8],
        deadline: std::time::Instant,
    ) -> Result<usize, upright_drivers::dynamixel::Error> {
        let n = self.inner.read_until(buf, deadline)?;
        let (at, mask) = self.flip;
        if let Some(byte) = at.checked_sub(self.at).and_then(|i| buf[..n].get_mut(i)) {
            *byte ^= mask;
        }
        self.at += n;
        Ok(n)
    }

    fn discard_input(&mut self) -> Result<(), upright_drivers::dynamixel::Error> {
        self.inner.discard_input()
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    /// One changed byte anywhere in a cycle's replies (the servos' Fast Sync Read, the IMU's
    /// Bulk Read) never panics the backend and never reaches the loop: CRC-16 catches it, the
    /// channels of that reply go stale (or the read is a typed error), every fresh channel holds
    /// the value the intact replies give.
    #[test]
    fn a_corrupted_reply_byte_makes_its_channels_stale_never_wrong(
        at in 0usize..160,
        mask in 1u8..=255,
    ) {
        use upright_core::SensorFrame;
        use upright_drivers::dynamixel::ImuState;
        let dir = scratch(&format!("corrupt-{at}-{mask}"));
        let robot = load(&wheelbot(&dir, &[]));
        let bus = FileBus::from_robot(&robot.config).unwrap();
        let devices = || {
            let mut emulated = file_bus_devices(&bus);
            let imu = ImuState::of_body(0.05, [0.1, -0.2, 0.3], 1);
            emulated.imu_mut(100).unwrap().set_state(&imu);
            emulated
        };
        let transport = || Corrupting {
            inner: EmulatedTransport::with_hook(devices(), Still),
            flip: (usize::MAX, 0),
            at: 0,
        };
        let connect = || FileDynamixel::connect(Master::new(transport(), link()), bus.clone());
        let mut clean = connect().unwrap();
        let setup = clean.master().transport().at;
        let mut truth = SensorFrame::<5>::default();
        Hardware::<5, 2>::read(&mut clean, &mut truth).unwrap();
        let cycle_bytes = clean.master().transport().at - setup;
        let mut hardware = connect().unwrap();
        // Corrupt only the cycle's replies, not the setup's.
        hardware.master_mut().transport_mut().flip = (setup + at, mask);
        let mut frame = SensorFrame::<5>::default();
        match Hardware::<5, 2>::read(&mut hardware, &mut frame) {
            Ok(()) => {
                for i in 0..5 {
                    if frame.fresh[i] {
                        proptest::prop_assert_eq!(frame.values[i], truth.values[i]);
                    }
                }
                // A byte of the replies changed: some channel went stale.
                let all_fresh = frame.fresh.iter().all(|&f| f);
                proptest::prop_assert_eq!(all_fresh, at >= cycle_bytes);
            }
            Err(error) => proptest::prop_assert!(at < cycle_bytes, "{}", error),
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
