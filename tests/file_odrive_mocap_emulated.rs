#![cfg(unix)]
//! A robot file whose body pitch comes from the MoCap radio (Doggo's bent leg from its files,
//! with Doggo's two boards of mirrored motors) through the generic emulator (`upright emulate
//! --robot FILE`'s `FileOdriveEmulator`: the boards and the radio on pseudo-terminals) and the
//! generic ODrive backend, in lockstep: the radio samples at the sensor's 100 Hz under the
//! 200 Hz loop, delivers each packet the declared 50 ms (10 cycles) late and loses some of
//! them, and the backend reads exactly the packets the radio delivered.

use std::path::Path;
use std::time::Duration;

use upright::backend::{FileOdrive, FileOdriveBus, FileOdriveEmulator};
use upright::config::RobotConfig;
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_drivers::odrive::serial_transport::DEFAULT_BAUD_RATE;
use upright_drivers::odrive::{ClientConfig, Framing, SerialTransport};
use upright_sim::RobotSim;

const DEDICATED: &str = include_str!("../robots/doggo.toml");
const FROM_FILES: &str = include_str!("../robots/doggo_report_conditions.toml");

/// The robot from its files with Doggo's `[backend.odrive]` (boards, motors, radio).
fn config() -> RobotConfig {
    let start = DEDICATED
        .find("[backend.odrive]")
        .expect("doggo.toml has boards");
    let rest = &DEDICATED[start..];
    let end = rest.find("\n[[actuators]]").unwrap_or(rest.len());
    let text = format!("{FROM_FILES}\n{}", &rest[..end]);
    RobotConfig::from_str_at(&text, Path::new("robots/doggo_report_conditions.toml"))
        .unwrap_or_else(|e| panic!("{e}"))
}

fn open(path: &Path) -> SerialTransport {
    SerialTransport::open(&path.display().to_string(), DEFAULT_BAUD_RATE).unwrap()
}

#[test]
fn the_emulated_radio_delivers_late_and_lossy_and_the_backend_reads_every_packet() {
    let config = config();
    let sensor = &config.sensors[0];
    assert_eq!(
        (sensor.name.as_str(), sensor.rate_hz, sensor.latency_s),
        ("phi", Some(100.0), Some(0.05)),
        "the file's MoCap sensor"
    );
    let bus = FileOdriveBus::from_robot(&config).unwrap();
    let emulator = FileOdriveEmulator::start(RobotSim::new(&config).unwrap(), &bus, &config)
        .unwrap_or_else(|e| panic!("{e}"));
    let boards: Vec<SerialTransport> = (0..2)
        .map(|b| open(emulator.board_path(b).unwrap()))
        .collect();
    let radio = open(emulator.mocap_path().expect("a terminal for the radio"));
    let client = ClientConfig {
        response_timeout: Duration::from_secs(5),
        ..ClientConfig::new(Framing::Stream)
    };
    let mut backend = FileOdrive::connect_with_mocap(boards, Some(radio), bus, &client).unwrap();
    let hold_still = CommandFrame {
        values: [0.0, 0.0],
        enable: true,
    };
    let mut sensors = SensorFrame::<5>::default();
    let mut fresh_cycles = Vec::new();
    let cycles = 60;
    for cycle in 0..=cycles {
        Hardware::<5, 2>::read(&mut backend, &mut sensors).unwrap();
        assert_eq!(sensors.fresh[1..], [true; 4], "cycle {cycle}: encoders");
        if sensors.fresh[0] {
            fresh_cycles.push(cycle);
            // Open loop (zero command about the hold) it starts to tip, slowly this early.
            assert!(sensors.values[0].abs() < 0.2, "cycle {cycle}: {sensors:?}");
        }
        if cycle < cycles {
            Hardware::<5, 2>::write(&mut backend, &hold_still).unwrap();
        }
    }
    let radio = emulator.mocap_stats().unwrap();
    let read = backend.mocap_stats().unwrap();
    backend.shutdown().unwrap();
    let (steps, failure) = emulator.stop().unwrap();
    // The shutdown's zero commands may step it once more.
    assert!(
        failure.is_none() && (60..=61).contains(&steps),
        "{steps} {failure:?}"
    );
    // Sampled at steps 0, 2, ..., 60; those of steps 0-50 were due by the last read, the
    // last five are still on the air.
    assert_eq!(radio.sampled, 31, "{radio:?}");
    assert!(radio.delivered <= 26, "{radio:?}");
    assert!(radio.delivered + radio.lost >= 26, "{radio:?}");
    assert_eq!(read.packets, radio.delivered, "{read:?} {radio:?}");
    assert_eq!(
        fresh_cycles.len() as u64,
        radio.delivered,
        "{fresh_cycles:?}"
    );
    // 50 ms late: nothing before cycle 10, then only on the radio's even steps.
    assert!(
        fresh_cycles.iter().all(|&c| c >= 10 && c % 2 == 0),
        "{fresh_cycles:?}"
    );
    assert!(radio.lost < 4, "1.5 % of 31: {radio:?}");
}
