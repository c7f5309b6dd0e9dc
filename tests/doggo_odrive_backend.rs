#![cfg(unix)]
//! The generic ODrive backend (`FileOdrive`) on robots/doggo.toml's boards against emulated
//! ODrive boards in memory (no pseudo-terminal, no physics):
//! how encoder readings become sensor channels (order, units, each motor's encoder
//! direction), how currents become axis commands under each firmware's naming (0.4.x
//! `current_setpoint` in A, 0.5.x `input_torque` in N·m), what a corrupted MoCap packet and a
//! lost reply do to the channels, and the typed errors of bad configs, a board on the wrong
//! firmware and boards gone silent.

mod common_odrive;

use common_odrive::{connect_memory, device, links, mocap_packet, push, MemoryOdrive, Radio};
use std::f64::consts::TAU;
use std::path::Path;
use std::time::Duration;

use upright::backend::{emulated_boards, FileOdrive, FileOdriveBus, FileOdriveError};
use upright::config::RobotConfig;
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_drivers::odrive::firmware::{AXIS_STATE_CLOSED_LOOP_CONTROL, AXIS_STATE_IDLE};
use upright_drivers::odrive::mocap::RigidBodyPose;
use upright_drivers::odrive::{
    AxisSignal, ClientConfig, FirmwareVersion, Framing, Link, LoopbackTransport, OdriveError,
    Transport, Value,
};

const DOGGO_TOML: &str = include_str!("../robots/doggo.toml");
const AMPS_PER_NM: f64 = 39.5388;
/// doggo.toml's `hold_current` of the knee (A): the backend adds it to every enabled command.
const KNEE_HOLD: f64 = 10.2777;

type Backend = MemoryOdrive;

fn config_from(text: &str) -> RobotConfig {
    RobotConfig::from_str_at(text, Path::new("robots/doggo.toml")).unwrap()
}

fn config(firmware: FirmwareVersion) -> RobotConfig {
    let version = match firmware {
        FirmwareVersion::V0_4 => "0.4",
        FirmwareVersion::V0_5 => "0.5",
    };
    config_from(&DOGGO_TOML.replace("firmware = \"0.5\"", &format!("firmware = \"{version}\"")))
}

fn bus(config: &RobotConfig) -> FileOdriveBus {
    FileOdriveBus::from_robot(config).unwrap_or_else(|e| panic!("{e}"))
}

fn connect(firmware: FirmwareVersion) -> (FileOdriveBus, Backend) {
    let boards = bus(&config(firmware));
    (boards.clone(), connect_memory(boards))
}

fn read(backend: &mut Backend, sensors: &mut SensorFrame<5>) -> Result<(), FileOdriveError> {
    Hardware::<5, 2>::read(backend, sensors)
}

fn write(backend: &mut Backend, command: &CommandFrame<2>) -> Result<(), FileOdriveError> {
    Hardware::<5, 2>::write(backend, command)
}

fn name(firmware: FirmwareVersion, axis: usize, signal: AxisSignal) -> String {
    firmware.axis_path(axis, signal).unwrap()
}

#[test]
fn setup_arms_every_driven_axis_and_shutdown_idles_them() {
    for firmware in [FirmwareVersion::V0_4, FirmwareVersion::V0_5] {
        let (boards, mut backend) = connect(firmware);
        assert_eq!(boards.ports.len(), 2);
        assert_eq!(boards.axes.len(), 4);
        for board in 0..2 {
            for axis in 0..2 {
                let state = device(&mut backend, board).current_state(axis).unwrap();
                assert_eq!(
                    state, AXIS_STATE_CLOSED_LOOP_CONTROL,
                    "{firmware} {board}/{axis}"
                );
            }
        }
        write(
            &mut backend,
            &CommandFrame {
                values: [2.0, 2.0],
                enable: true,
            },
        )
        .unwrap();
        backend.shutdown().unwrap();
        for board in 0..2 {
            for axis in 0..2 {
                let device = device(&mut backend, board);
                assert_eq!(device.current_state(axis).unwrap(), AXIS_STATE_IDLE);
                let command = device
                    .value(&name(firmware, axis, AxisSignal::TorqueCommand))
                    .unwrap();
                assert_eq!(command, Value::Float(0.0), "{firmware} {board}/{axis}");
            }
        }
    }
}

#[test]
fn readings_become_channels_in_config_order_with_each_encoders_direction() {
    for firmware in [FirmwareVersion::V0_4, FirmwareVersion::V0_5] {
        let (_, mut backend) = connect(firmware);
        // Turns on 0.5.x, counts (8192 per turn) on 0.4.x.
        let unit = match firmware {
            FirmwareVersion::V0_4 => 8192.0,
            FirmwareVersion::V0_5 => 1.0,
        };
        // The right leg (board 1) is mirrored: its encoders count the other way.
        for (board, sign) in [(0, 1.0f32), (1, -1.0)] {
            let device = device(&mut backend, board);
            device
                .set_encoder(0, sign * 0.1 * unit, sign * 0.5 * unit)
                .unwrap();
            device
                .set_encoder(1, sign * -0.05 * unit, sign * 0.25 * unit)
                .unwrap();
        }
        push(&mut backend, &mocap_packet(0, 0.2));
        let mut sensors = SensorFrame::<5>::default();
        read(&mut backend, &mut sensors).unwrap();
        let expected = [0.2, 0.1 * TAU, -0.05 * TAU, 0.5 * TAU, 0.25 * TAU];
        for (i, (&got, want)) in sensors.values.iter().zip(expected).enumerate() {
            assert!(
                (got - want).abs() < 1e-4,
                "{firmware} channel {i}: {got} vs {want}"
            );
        }
        assert_eq!(sensors.fresh, [true; 5]);
        // No new MoCap sample: the body angle is stale and keeps its value.
        read(&mut backend, &mut sensors).unwrap();
        assert_eq!(sensors.fresh, [false, true, true, true, true]);
        assert!((sensors.values[0] - 0.2).abs() < 1e-6);
    }
}

#[test]
fn currents_become_each_firmwares_command_with_each_motors_direction() {
    for firmware in [FirmwareVersion::V0_4, FirmwareVersion::V0_5] {
        let (_, mut backend) = connect(firmware);
        let command = CommandFrame {
            values: [1.0, -0.5],
            enable: true,
        };
        write(&mut backend, &command).unwrap();
        let per_unit = match firmware {
            FirmwareVersion::V0_4 => 1.0,               // current_setpoint, A
            FirmwareVersion::V0_5 => 1.0 / AMPS_PER_NM, // input_torque, N·m
        };
        for (board, sign) in [(0, 1.0), (1, -1.0)] {
            let device = device(&mut backend, board);
            // The knee's axis carries its hold on top of the command; the hip has none.
            for (axis, current) in [(0, 1.0 + KNEE_HOLD), (1, -0.5)] {
                let endpoint = name(firmware, axis, AxisSignal::TorqueCommand);
                let Value::Float(value) = device.value(&endpoint).unwrap() else {
                    panic!("{endpoint} is a float");
                };
                let want = sign * current * per_unit;
                assert!(
                    (f64::from(value) - want).abs() < 1e-6,
                    "{firmware} board {board} {endpoint}: {value} vs {want}"
                );
                let drawn = f64::from(device.commanded_current(axis).unwrap());
                assert!(
                    (drawn - sign * current).abs() < 1e-4,
                    "{firmware}: {drawn} A"
                );
            }
        }
        // Clamped to the actuator's 20 A limit about the hold; NaN is the hold alone, the safe
        // (disabled) command zero current.
        write(
            &mut backend,
            &CommandFrame {
                values: [1000.0, f64::NAN],
                enable: true,
            },
        )
        .unwrap();
        let device0 = device(&mut backend, 0);
        let knee = f64::from(device0.commanded_current(0).unwrap());
        assert!((knee - 20.0 - KNEE_HOLD).abs() < 1e-3, "{knee}");
        assert_eq!(device0.commanded_current(1).unwrap(), 0.0);
        write(&mut backend, &CommandFrame::SAFE).unwrap();
        assert_eq!(device(&mut backend, 1).commanded_current(0).unwrap(), 0.0);
    }
}

#[test]
fn a_corrupted_or_foreign_mocap_packet_leaves_the_body_angle_stale() {
    let (_, mut backend) = connect(FirmwareVersion::V0_5);
    let mut sensors = SensorFrame::<5>::default();
    push(&mut backend, &mocap_packet(0, 0.1));
    read(&mut backend, &mut sensors).unwrap();
    assert!(sensors.fresh[0]);
    let mut corrupt = mocap_packet(1, 0.3);
    corrupt[12] ^= 0x10;
    push(&mut backend, &corrupt);
    read(&mut backend, &mut sensors).unwrap();
    assert!(!sensors.fresh[0], "a corrupted packet is no sample");
    assert!(
        (sensors.values[0] - 0.1).abs() < 1e-6,
        "the last value is kept"
    );
    let mut foreign = RigidBodyPose::decode(&mocap_packet(2, 0.3)).unwrap();
    foreign.body_id = 7;
    push(&mut backend, &foreign.encode());
    read(&mut backend, &mut sensors).unwrap();
    assert!(!sensors.fresh[0], "another rigid body is not Doggo");
    push(&mut backend, &mocap_packet(4, 0.25));
    read(&mut backend, &mut sensors).unwrap();
    assert!(sensors.fresh[0]);
    assert!((sensors.values[0] - 0.25).abs() < 1e-6);
    let stats = backend.mocap_stats().unwrap();
    assert!(stats.corrupted >= 1, "{stats:?}");
    let gaps = "body 1 saw 0 then 4: 1 (corrupted), 2 (another body's), 3 (lost)";
    assert_eq!(stats.missed, 3, "{gaps}: {stats:?}");
}

#[test]
fn a_lost_reply_makes_the_boards_channels_stale_and_the_next_read_recovers() {
    let (_, mut backend) = connect(FirmwareVersion::V0_5);
    let mut sensors = SensorFrame::<5>::default();
    read(&mut backend, &mut sensors).unwrap();
    assert_eq!(sensors.fresh[1..], [true; 4]);
    backend.client_mut(1).unwrap().transport_mut().lose_reads = 1;
    read(&mut backend, &mut sensors).expect("a lost reply is not an error");
    assert_eq!(backend.lost_replies(), 1);
    assert_eq!(
        sensors.fresh[1..],
        [false; 4],
        "board 1 has a motor of every joint"
    );
    read(&mut backend, &mut sensors).expect("the next read recovers");
    assert_eq!(sensors.fresh[1..], [true; 4]);
}

#[test]
fn replies_lost_on_too_many_cycles_in_a_row_end_the_run_with_boards_silent() {
    let (boards, mut backend) = connect(FirmwareVersion::V0_5);
    let mut sensors = SensorFrame::<5>::default();
    backend.client_mut(0).unwrap().transport_mut().lose_reads = u32::MAX;
    for cycle in 1..boards.lost_reply_limit {
        read(&mut backend, &mut sensors)
            .unwrap_or_else(|e| panic!("cycle {cycle} is within the limit: {e}"));
    }
    let error = read(&mut backend, &mut sensors).unwrap_err();
    let FileOdriveError::BoardsSilent {
        cycles,
        limit,
        last,
    } = &error
    else {
        panic!("{error:?}");
    };
    assert_eq!(
        (*cycles, *limit),
        (boards.lost_reply_limit, boards.lost_reply_limit)
    );
    assert!(last.is_lost_reply(), "{last}");
    assert!(
        matches!(
            **last,
            FileOdriveError::Board {
                board: 0,
                source: OdriveError::Timeout { .. },
                ..
            }
        ),
        "{last:?}"
    );
    assert!(error.to_string().contains("consecutive cycles"), "{error}");
}

#[test]
fn configs_and_boards_the_backend_cannot_serve_are_typed_errors() {
    // The generic backend reads each sensor from the state it measures, not by its name: a
    // sensor of a state the boards and the radio do not give (the body's rate) is refused.
    let rate = DOGGO_TOML.replacen(
        "name = \"theta2_rate\"\nstate = 4",
        "name = \"theta2_rate\"\nstate = 5",
        1,
    );
    assert_ne!(rate, DOGGO_TOML);
    let error = FileOdriveBus::from_robot(&config_from(&rate)).unwrap_err();
    assert!(
        error.starts_with("sensors.theta2_rate.state:") && error.contains("not its rate"),
        "{error}"
    );
    let mirrored = DOGGO_TOML.replacen(
        "direction = -1\nencoder_direction",
        "direction = 2\nencoder_direction",
        1,
    );
    // A sign, not a gain: refused when the file is read, at its line.
    let line = mirrored[..mirrored.find("direction = 2").unwrap()]
        .matches('\n')
        .count()
        + 1;
    let error = RobotConfig::from_str_at(&mirrored, Path::new("robots/doggo.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        error.contains(&format!(
            "robots/doggo.toml:{line}: key `backend.odrive.motors.right_knee.direction`"
        )) && error.contains("1 or -1"),
        "{error}"
    );
    let unsigned = DOGGO_TOML.replacen("encoder_direction = -1", "encoder_direction = 0", 1);
    assert_ne!(unsigned, DOGGO_TOML);
    let error = RobotConfig::from_str_at(&unsigned, Path::new("robots/doggo.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("encoder_direction`") && error.contains("1 or -1"),
        "{error}"
    );
    let twice = DOGGO_TOML.replacen("board = 1\naxis = 1", "board = 1\naxis = 0", 1);
    let error = FileOdriveBus::from_robot(&config_from(&twice)).unwrap_err();
    assert!(
        error.contains("board 1 axis 0 already drives motor `right_knee`"),
        "{error}"
    );
    let cut = DOGGO_TOML.split("[backend.odrive]").next().unwrap();
    let error = FileOdriveBus::from_robot(&config_from(cut)).unwrap_err();
    assert!(error.starts_with("backend.odrive:"), "{error}");
    // The config says 0.4.x, the boards run 0.5.x.
    let boards_04 = bus(&config(FirmwareVersion::V0_4));
    let devices = emulated_boards(&bus(&config(FirmwareVersion::V0_5))).unwrap();
    let client = ClientConfig::new(Framing::Stream);
    let result =
        Backend::connect_with_mocap(links(devices), Some(Radio::default()), boards_04, &client);
    let error = result.err().expect("the firmware differs");
    assert!(
        matches!(
            &error,
            FileOdriveError::Firmware { board: 0, actual, expected }
                if actual == "0.5.x" && expected == "0.4.x"
        ),
        "{error:?}"
    );
}

/// A board link the test keeps a handle on, to look at the device after the backend is gone.
#[derive(Clone)]
struct Kept(std::rc::Rc<std::cell::RefCell<LoopbackTransport>>);

impl Transport for Kept {
    fn write(&mut self, bytes: &[u8]) -> Result<(), OdriveError> {
        self.0.borrow_mut().write(bytes)
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, OdriveError> {
        self.0.borrow_mut().read(buf, timeout)
    }
}

#[test]
fn a_board_that_fails_setup_leaves_the_boards_already_armed_idle() {
    let boards = bus(&config(FirmwareVersion::V0_5));
    // Board 1 runs 0.4.x: its setup fails after board 0 was armed.
    let old = bus(&config(FirmwareVersion::V0_4));
    let devices = [
        emulated_boards(&boards).unwrap().remove(0),
        emulated_boards(&old).unwrap().remove(1),
    ];
    let links: Vec<Kept> = devices
        .into_iter()
        .map(|device| {
            let link = LoopbackTransport::new(device, Link::Stream);
            Kept(std::rc::Rc::new(std::cell::RefCell::new(link)))
        })
        .collect();
    let client = ClientConfig::new(Framing::Stream);
    let result = FileOdrive::<Kept, Radio>::connect_with_mocap(
        links.clone(),
        Some(Radio::default()),
        boards,
        &client,
    );
    assert!(
        matches!(result, Err(FileOdriveError::Firmware { board: 1, .. })),
        "{:?}",
        result.err()
    );
    let board0 = links[0].0.borrow();
    for axis in 0..2 {
        assert_eq!(
            board0.device().current_state(axis).unwrap(),
            AXIS_STATE_IDLE,
            "board 0 axis {axis}"
        );
    }
}
