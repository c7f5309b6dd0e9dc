#![cfg(unix)]
//! The generic ODrive backend (`FileOdrive`) on a robot file with Doggo's boards: two boards,
//! each joint driven by a mirrored pair of motors (the right leg's motor and encoder directions
//! -1), the knee's `hold_current`, encoder velocities and the body's pitch from the MoCap radio.
//! Driven cycle by cycle against in-memory emulated boards, the robot of its files
//! (robots/doggo_report_conditions.toml with doggo.toml's boards) side by side with
//! robots/doggo.toml on the same readings, radio bytes, commands and lost replies, it gives
//! the same sensor channels (values and freshness), the same command on every axis, and gives
//! up on the same cycle when a board falls silent.
//! (Measured against the dedicated Doggo backend's own cycle in 9f76b99; that backend was
//! then this generic one on the boards of doggo.toml, and is gone: these tests hold the two
//! configs' readings of the same boards together.)

mod common_odrive;

use common_odrive::{client, connect_memory, device, links, mocap_packet, push, MemoryOdrive};
use std::f64::consts::TAU;
use std::path::Path;

use upright::backend::{emulated_boards, FileOdriveBus, FileOdriveError, OdriveSource};
use upright::config::RobotConfig;
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_drivers::odrive::{AxisSignal, EmulatedOdrive, FirmwareVersion, OdriveError, Value};

const DEDICATED: &str = include_str!("../robots/doggo.toml");
const FROM_FILES: &str = include_str!("../robots/doggo_report_conditions.toml");

/// robots/doggo.toml's boards (what the dedicated Doggo backend read) and the file's, both
/// in memory.
type Dedicated = MemoryOdrive;
type Generic = MemoryOdrive;

fn version(firmware: FirmwareVersion) -> &'static str {
    match firmware {
        FirmwareVersion::V0_4 => "0.4",
        FirmwareVersion::V0_5 => "0.5",
    }
}

/// Doggo's `[backend.odrive]` section (boards, motors, radio) from robots/doggo.toml.
fn odrive_section(firmware: FirmwareVersion) -> String {
    let start = DEDICATED
        .find("[backend.odrive]")
        .expect("doggo.toml has boards");
    let rest = &DEDICATED[start..];
    let end = rest.find("\n[[actuators]]").unwrap_or(rest.len());
    rest[..end].replace(
        "firmware = \"0.5\"",
        &format!("firmware = \"{}\"", version(firmware)),
    )
}

/// The robot from its files (URDF, named states) with Doggo's boards, the knee limited at
/// doggo.toml's 20 A (the report's conditions leave it 9.72 A about the hold).
fn files_config(firmware: FirmwareVersion) -> RobotConfig {
    let knee = "limit = 9.72\n";
    assert!(FROM_FILES.contains(knee), "the knee's limit moved");
    let text = format!(
        "{}\n{}",
        FROM_FILES.replacen(knee, "limit = 20.0\n", 1),
        odrive_section(firmware)
    );
    RobotConfig::from_str_at(&text, Path::new("robots/doggo_report_conditions.toml"))
        .unwrap_or_else(|e| panic!("{e}"))
}

fn dedicated_config(firmware: FirmwareVersion) -> RobotConfig {
    let text = DEDICATED.replace(
        "firmware = \"0.5\"",
        &format!("firmware = \"{}\"", version(firmware)),
    );
    RobotConfig::from_str_at(&text, Path::new("robots/doggo.toml")).unwrap()
}

fn connect(firmware: FirmwareVersion) -> (Dedicated, Generic) {
    let boards = FileOdriveBus::from_robot(&dedicated_config(firmware)).unwrap();
    let bus = FileOdriveBus::from_robot(&files_config(firmware)).unwrap();
    (connect_memory(boards), connect_memory(bus))
}

/// A deterministic sequence in [-1, 1) (a 64-bit LCG).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn command_value(device: &EmulatedOdrive, firmware: FirmwareVersion, axis: usize) -> f32 {
    let endpoint = firmware.axis_path(axis, AxisSignal::TorqueCommand).unwrap();
    match device.value(&endpoint).unwrap() {
        Value::Float(value) => value,
        other => panic!("{endpoint}: {other:?}"),
    }
}

#[test]
fn the_file_reads_its_boards_and_radio_as_the_dedicated_backend_does() {
    let bus = FileOdriveBus::from_robot(&files_config(FirmwareVersion::V0_5)).unwrap();
    assert_eq!(bus.ports.len(), 2);
    assert_eq!(bus.axes.len(), 4, "two mirrored motors per joint");
    assert_eq!(
        bus.sensors[0],
        OdriveSource::Mocap,
        "phi is the body's pitch"
    );
    for source in &bus.sensors[1..] {
        let OdriveSource::Encoders(axes, _) = source else {
            panic!("{source:?}");
        };
        assert_eq!(axes.len(), 2, "each joint reads both legs' encoders");
    }
    assert_eq!(bus.holds[0], 10.2777, "the knee's hold");
}

#[test]
fn mirrored_pairs_hold_and_mocap_match_the_dedicated_backend_cycle_by_cycle() {
    for firmware in [FirmwareVersion::V0_4, FirmwareVersion::V0_5] {
        let (mut dedicated, mut generic) = connect(firmware);
        let unit = match firmware {
            FirmwareVersion::V0_4 => 8192.0,
            FirmwareVersion::V0_5 => 1.0,
        };
        let mut random = Lcg(7);
        let (mut a, mut b) = (SensorFrame::<5>::default(), SensorFrame::<5>::default());
        for cycle in 0..60u8 {
            // Both legs' encoders, the right one mirrored and a little apart from the left;
            // per axis (knee, hip) the sum of both legs' angle and rate (turns, turns/s).
            let mut sums = [[0.0; 2]; 2];
            for board in 0..2 {
                let sign = if board == 0 { 1.0 } else { -1.0 };
                for (axis, sum) in sums.iter_mut().enumerate() {
                    let (p, v) = (0.2 * random.next(), 3.0 * random.next());
                    sum[0] += f64::from((p * unit) as f32) / unit;
                    sum[1] += f64::from((v * unit) as f32) / unit;
                    let (p, v) = ((sign * p * unit) as f32, (sign * v * unit) as f32);
                    device(&mut dedicated, board)
                        .set_encoder(axis, p, v)
                        .unwrap();
                    device(&mut generic, board).set_encoder(axis, p, v).unwrap();
                }
            }
            if cycle % 3 == 0 {
                let packet = mocap_packet(cycle, (0.3 * random.next()) as f32);
                push(&mut dedicated, &packet);
                push(&mut generic, &packet);
            }
            if cycle % 17 == 5 {
                dedicated.client_mut(1).unwrap().transport_mut().lose_reads = 1;
                generic.client_mut(1).unwrap().transport_mut().lose_reads = 1;
            }
            Hardware::<5, 2>::read(&mut dedicated, &mut a).unwrap();
            Hardware::<5, 2>::read(&mut generic, &mut b).unwrap();
            assert_eq!(a.fresh, b.fresh, "{firmware} cycle {cycle}");
            // Each joint's channels are the mean of its two legs' readings in rad, rad/s.
            if b.fresh[1] {
                let mean = |axis: usize, rate: usize| sums[axis][rate] / 2.0 * TAU;
                let want = [mean(0, 0), mean(1, 0), mean(0, 1), mean(1, 1)];
                for (i, want) in want.into_iter().enumerate() {
                    let got = b.values[i + 1];
                    assert!(
                        (got - want).abs() < 1e-4 * want.abs().max(1.0),
                        "{firmware} cycle {cycle} channel {}: {got} vs {want}",
                        i + 1
                    );
                }
            }
            for i in 0..5 {
                assert!(
                    (a.values[i] - b.values[i]).abs() < 1e-12,
                    "{firmware} cycle {cycle} channel {i}: {} vs {}",
                    a.values[i],
                    b.values[i]
                );
            }
            let values = match cycle % 10 {
                7 => [f64::NAN, 500.0],
                _ => [25.0 * random.next(), 25.0 * random.next()],
            };
            let command = CommandFrame {
                values,
                enable: cycle % 13 != 4,
            };
            Hardware::<5, 2>::write(&mut dedicated, &command).unwrap();
            Hardware::<5, 2>::write(&mut generic, &command).unwrap();
            for board in 0..2 {
                for axis in 0..2 {
                    let want = command_value(device(&mut dedicated, board), firmware, axis);
                    let got = command_value(device(&mut generic, board), firmware, axis);
                    assert!(
                        (want - got).abs() <= 1e-6 * want.abs().max(1.0),
                        "{firmware} cycle {cycle} board {board} axis {axis}: {got} vs {want}"
                    );
                }
            }
        }
        assert_eq!(dedicated.lost_replies(), generic.lost_replies());
        assert_eq!(dedicated.lost_replies(), 4, "cycles 5, 22, 39, 56");
        assert_eq!(
            dedicated.mocap_stats().unwrap().packets,
            generic.mocap_stats().unwrap().packets
        );
        dedicated.shutdown().unwrap();
        generic.shutdown().unwrap();
    }
}

#[test]
fn a_silent_board_ends_both_on_the_same_cycle() {
    let (mut dedicated, mut generic) = connect(FirmwareVersion::V0_5);
    dedicated.client_mut(0).unwrap().transport_mut().lose_reads = u32::MAX;
    generic.client_mut(0).unwrap().transport_mut().lose_reads = u32::MAX;
    let mut sensors = SensorFrame::<5>::default();
    let limit = generic.bus().lost_reply_limit;
    assert_eq!(limit, dedicated.bus().lost_reply_limit);
    for cycle in 1..limit {
        Hardware::<5, 2>::read(&mut dedicated, &mut sensors)
            .unwrap_or_else(|e| panic!("cycle {cycle}: {e}"));
        Hardware::<5, 2>::read(&mut generic, &mut sensors)
            .unwrap_or_else(|e| panic!("cycle {cycle}: {e}"));
    }
    assert!(Hardware::<5, 2>::read(&mut dedicated, &mut sensors).is_err());
    let error = Hardware::<5, 2>::read(&mut generic, &mut sensors).unwrap_err();
    let FileOdriveError::BoardsSilent {
        cycles,
        limit: given,
        last,
    } = &error
    else {
        panic!("{error:?}");
    };
    assert_eq!((*cycles, *given), (limit, limit));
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
}

#[test]
fn a_sensor_of_the_pitch_needs_the_radio() {
    let bus = FileOdriveBus::from_robot(&files_config(FirmwareVersion::V0_5)).unwrap();
    let devices = emulated_boards(&bus).unwrap();
    let result = Generic::connect_with_mocap(links(devices), None, bus, &client());
    let Err(FileOdriveError::Size(message)) = result else {
        panic!("connected without the radio");
    };
    assert!(message.contains("mocap"), "{message}");
}
