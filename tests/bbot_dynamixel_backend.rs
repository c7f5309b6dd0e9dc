//! `BbotDynamixel` against the emulated bus in memory (no pseudo-terminal, no physics): what
//! setup writes to each device, how readings become sensor channels (order, units, motor
//! directions, IMU freshness), how commands become Goal PWM (limits, the safe command), and
//! the typed errors of bad configs, a wrong device and a silent one.

use std::path::Path;
use std::time::Duration;

use upright::backend::{bbot_bus, BbotBusConfig, BbotBusError, BbotDynamixel};
use upright::config::RobotConfig;
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_drivers::dynamixel::control_table::address;
use upright_drivers::dynamixel::device::{EmulatedBus, EmulatedServo};
use upright_drivers::dynamixel::units::velocity_to_rad_per_s;
use upright_drivers::dynamixel::wire_time::LinkTiming;
use upright_drivers::dynamixel::PresentState;
use upright_drivers::dynamixel::{imu_registers, EmulatedTransport, Error, ImuState, Master};

const BBOT_TOML: &str = include_str!("../robots/bbot.toml");

type Backend = BbotDynamixel<EmulatedTransport, 5>;

fn config_from(text: &str) -> RobotConfig {
    RobotConfig::from_str_at(text, Path::new("robots/bbot.toml")).unwrap()
}

fn config() -> RobotConfig {
    config_from(BBOT_TOML)
}

fn master(bus: EmulatedBus) -> Master<EmulatedTransport> {
    let link = LinkTiming {
        baud: 1_000_000,
        latency_timer: Duration::ZERO,
        return_delay: Duration::from_micros(500),
    };
    Master::new(EmulatedTransport::new(bus), link)
}

/// The right wheel mounted mirrored (direction -1), the legs at 1234 and 2345.
fn mirrored() -> (RobotConfig, BbotBusConfig, Backend) {
    let config = config();
    let mut bus = BbotBusConfig::from_robot(&config).unwrap();
    bus.directions = [1.0, -1.0];
    let mut emulated = bbot_bus(&bus);
    for (&id, position) in bus.leg_ids.iter().zip([1234, 2345]) {
        emulated.servo_mut(id).unwrap().set_present(PresentState {
            position,
            ..PresentState::default()
        });
    }
    let backend = Backend::connect_bus(master(emulated), &config, bus.clone()).unwrap();
    (config, bus, backend)
}

fn emulated(backend: &mut Backend) -> &EmulatedBus {
    backend.master().transport().bus()
}

#[test]
fn setup_puts_wheels_in_pwm_mode_and_legs_holding_position() {
    let (_, bus, mut backend) = mirrored();
    let emulated = emulated(&mut backend);
    for id in bus.wheel_ids {
        let servo = emulated.servo(id).unwrap();
        assert!(servo.torque_enabled(), "wheel {id}");
        assert_eq!(servo.value_at(address::OPERATING_MODE), Some(16));
        assert_eq!(servo.value_at(address::GOAL_PWM), Some(0));
        assert_eq!(servo.value_at(address::RETURN_DELAY_TIME), Some(0));
        assert_eq!(servo.value_at(address::BUS_WATCHDOG), Some(5));
    }
    for (&id, position) in bus.leg_ids.iter().zip([1234, 2345]) {
        let servo = emulated.servo(id).unwrap();
        assert!(servo.torque_enabled(), "leg {id}");
        assert_eq!(servo.value_at(address::OPERATING_MODE), Some(3));
        assert_eq!(servo.value_at(address::GOAL_POSITION), Some(position));
        assert_eq!(servo.value_at(address::GOAL_PWM), Some(885));
    }
    let imu = emulated.imu(bus.imu_id).unwrap();
    assert_eq!(imu.return_delay(), Duration::ZERO);
}

#[test]
fn readings_become_channels_in_config_order_with_directions() {
    let (_, bus, mut backend) = mirrored();
    let transport = bus_mut(&mut backend);
    for id in bus.wheel_ids {
        transport.servo_mut(id).unwrap().set_present(PresentState {
            velocity: 100,
            position: 1024,
            ..PresentState::default()
        });
    }
    let imu = ImuState::planar(0.1, 0.2, -0.3, 1);
    transport.imu_mut(bus.imu_id).unwrap().set_state(&imu);
    let mut sensors = SensorFrame::<5>::default();
    backend.read(&mut sensors).unwrap();
    let wheel = velocity_to_rad_per_s(100);
    let expected = [0.1, 0.2, -0.3, wheel, -wheel];
    for (i, (&got, want)) in sensors.values.iter().zip(expected).enumerate() {
        assert!((got - want).abs() < 1e-9, "channel {i}: {got} vs {want}");
    }
    assert_eq!(sensors.fresh, [true; 5]);
    assert_eq!(backend.present().len(), 4, "wheels and legs are read");

    // The same IMU sample again: its channels are stale, the wheels fresh.
    backend.read(&mut sensors).unwrap();
    assert_eq!(sensors.fresh, [false, false, false, true, true]);
}

#[test]
fn commands_are_clamped_and_the_safe_command_floats_the_wheels() {
    let (_, bus, mut backend) = mirrored();
    let goal = |backend: &mut Backend, id| {
        let servo = emulated(backend).servo(id).unwrap();
        (servo.torque_enabled(), servo.goal_pwm())
    };
    let [left, right] = bus.wheel_ids;
    let command = CommandFrame {
        values: [1000.0, -50.4],
        enable: true,
    };
    backend.write(&command).unwrap();
    assert_eq!(goal(&mut backend, left), (true, 885));
    assert_eq!(goal(&mut backend, right), (true, -50));
    backend.write(&CommandFrame::SAFE).unwrap();
    assert_eq!(goal(&mut backend, left), (false, 0));
    assert_eq!(goal(&mut backend, right), (false, 0));
    let nan = CommandFrame {
        values: [f64::NAN, 10.0],
        enable: true,
    };
    backend.write(&nan).unwrap();
    assert_eq!(
        goal(&mut backend, left),
        (true, 0),
        "torque back on, NaN is 0"
    );
    assert_eq!(goal(&mut backend, right), (true, 10));
    backend.shutdown().unwrap();
    for id in bus.servo_ids() {
        assert!(!emulated(&mut backend).servo(id).unwrap().torque_enabled());
    }
}

#[test]
fn configs_the_bus_cannot_serve_are_typed_errors() {
    let unknown = BBOT_TOML.replace("name = \"yaw_rate\"", "name = \"heading\"");
    let unknown = config_from(&unknown);
    let bus = BbotBusConfig::from_robot(&unknown).unwrap();
    let result = Backend::connect_bus(master(bbot_bus(&bus)), &unknown, bus);
    assert_eq!(
        result.err(),
        Some(BbotBusError::UnknownSensor {
            index: 2,
            name: "heading".into()
        })
    );
    let no_imu = config_from(&BBOT_TOML.replace("imu_id = 100", ""));
    assert!(matches!(
        BbotBusConfig::from_robot(&no_imu),
        Err(BbotBusError::Config {
            field: "backend.imu_id",
            ..
        })
    ));
    // An ID used twice is refused when the file is read, naming the key.
    let twice = BBOT_TOML.replace("leg_ids = [3, 4]", "leg_ids = [3, 2]");
    let error = RobotConfig::from_str_at(&twice, Path::new("robots/bbot.toml")).unwrap_err();
    assert!(
        error.to_string().contains("Dynamixel ID 2 is also"),
        "{error}"
    );
    let current = config_from(
        &BBOT_TOML
            .replacen("kind = \"pwm\"", "kind = \"current\"", 1)
            .replacen("motor = \"xm430_pwm\"", "motor = \"xm430_current\"", 1)
            .replacen("[\"pwm_left\", \"pwm_right\"]", "[\"pwm_right\"]", 1),
    );
    assert!(matches!(
        BbotBusConfig::from_robot(&current),
        Err(BbotBusError::Config {
            field: "actuators.kind",
            ..
        })
    ));
    assert!(BbotBusConfig::from_robot(&config())
        .unwrap()
        .with_watchdog(Duration::from_secs(3))
        .is_err());
}

#[test]
fn a_servo_at_the_imu_id_and_a_silent_imu_fail_setup() {
    let config = config();
    let bus = BbotBusConfig::from_robot(&config).unwrap();
    let mut wrong = EmulatedBus::with_ids(&bus.servo_ids());
    wrong.add(EmulatedServo::new(bus.imu_id));
    let error = Backend::connect_bus(master(wrong), &config, bus.clone())
        .err()
        .unwrap();
    assert_eq!(
        error,
        BbotBusError::Setup {
            what: "IMU",
            ids: vec![bus.imu_id],
            source: Error::ModelMismatch {
                id: bus.imu_id,
                expected: imu_registers::MODEL_NUMBER,
                actual: 1030
            }
        }
    );
    let silent = EmulatedBus::with_ids(&bus.servo_ids());
    let error = Backend::connect_bus(master(silent), &config, bus)
        .err()
        .unwrap();
    assert!(error.is_timeout(), "{error}");
}

#[test]
fn a_lost_reply_makes_the_servo_channels_stale_and_the_next_read_recovers() {
    let (_, _, mut backend) = mirrored();
    let mut sensors = SensorFrame::<5>::default();
    backend.read(&mut sensors).expect("a first read");
    // The servos' combined reply is lost: no error, the servo channels go stale.
    bus_mut(&mut backend).drop_replies(1);
    backend
        .read(&mut sensors)
        .expect("a lost reply is not an error");
    assert_eq!(backend.lost_replies(), 1);
    let servo_channels: Vec<bool> = sensors.fresh[3..].to_vec();
    assert_eq!(servo_channels, [false, false], "wheel channels stale");
    backend.read(&mut sensors).expect("the next read recovers");
    assert!(sensors.fresh[3..].iter().all(|&f| f), "{:?}", sensors.fresh);
}

#[test]
fn replies_lost_on_too_many_cycles_in_a_row_end_the_run_with_bus_silent() {
    let (_, bus, mut backend) = mirrored();
    let mut sensors = SensorFrame::<5>::default();
    bus_mut(&mut backend).drop_replies(10_000);
    for cycle in 1..bus.lost_reply_limit {
        backend
            .read(&mut sensors)
            .unwrap_or_else(|e| panic!("cycle {cycle} is within the limit: {e}"));
    }
    let error = backend.read(&mut sensors).unwrap_err();
    let BbotBusError::BusSilent {
        cycles,
        limit,
        last,
    } = &error
    else {
        panic!("{error:?}");
    };
    assert_eq!(
        (*cycles, *limit),
        (bus.lost_reply_limit, bus.lost_reply_limit)
    );
    assert!(last.is_lost_reply(), "{last}");
    assert!(error.to_string().contains("consecutive cycles"), "{error}");
}

fn bus_mut(backend: &mut Backend) -> &mut EmulatedBus {
    backend.master_mut().transport_mut().bus_mut()
}
