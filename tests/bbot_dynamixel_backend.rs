//! Bbot's bus on the Dynamixel backend of robot files (`FileDynamixel`) against the emulated
//! bus in memory (no pseudo-terminal, no physics): what
//! setup writes to each device, how readings become sensor channels (order, units, motor
//! directions, IMU freshness), how commands become Goal PWM (limits, the safe command), and
//! the typed errors of bad configs, a wrong device and a silent one.

use std::path::Path;
use std::time::Duration;

use upright::backend::file_dynamixel::FileBusError;
use upright::backend::{file_bus_devices, FileBus, FileDynamixel};
use upright::config::RobotConfig;
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_drivers::dynamixel::control_table::address;
use upright_drivers::dynamixel::device::{EmulatedBus, EmulatedServo};
use upright_drivers::dynamixel::units::velocity_to_rad_per_s;
use upright_drivers::dynamixel::wire_time::LinkTiming;
use upright_drivers::dynamixel::PresentState;
use upright_drivers::dynamixel::{imu_registers, EmulatedTransport, Error, ImuState, Master};

const BBOT_TOML: &str = include_str!("../robots/bbot.toml");

type Backend = FileDynamixel<EmulatedTransport>;

/// One read of the loop's five channels.
fn read(backend: &mut Backend, sensors: &mut SensorFrame<5>) -> Result<(), FileBusError> {
    Hardware::<5, 2>::read(backend, sensors)
}

/// One write of the two wheels' command.
fn write(backend: &mut Backend, command: &CommandFrame<2>) -> Result<(), FileBusError> {
    Hardware::<5, 2>::write(backend, command)
}

/// The IMU's ID on `bus`.
fn imu_id(bus: &FileBus) -> u8 {
    bus.imu.as_ref().map(|imu| imu.id).unwrap()
}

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
fn mirrored() -> (RobotConfig, FileBus, Backend) {
    let config = config();
    let mut bus = FileBus::from_robot(&config).unwrap();
    bus.servos[1].direction = -1.0;
    let mut emulated = file_bus_devices(&bus);
    for (&id, position) in bus.held.iter().zip([1234, 2345]) {
        emulated.servo_mut(id).unwrap().set_present(PresentState {
            position,
            ..PresentState::default()
        });
    }
    let backend = Backend::connect(master(emulated), bus.clone()).unwrap();
    (config, bus, backend)
}

fn emulated(backend: &mut Backend) -> &EmulatedBus {
    backend.master().transport().bus()
}

#[test]
fn setup_puts_wheels_in_pwm_mode_and_legs_holding_position() {
    let (_, bus, mut backend) = mirrored();
    let emulated = emulated(&mut backend);
    for id in bus.drive_ids() {
        let servo = emulated.servo(id).unwrap();
        assert!(servo.torque_enabled(), "wheel {id}");
        assert_eq!(servo.value_at(address::OPERATING_MODE), Some(16));
        assert_eq!(servo.value_at(address::GOAL_PWM), Some(0));
        assert_eq!(servo.value_at(address::RETURN_DELAY_TIME), Some(0));
        assert_eq!(servo.value_at(address::BUS_WATCHDOG), Some(5));
    }
    for (&id, position) in bus.held.iter().zip([1234, 2345]) {
        let servo = emulated.servo(id).unwrap();
        assert!(servo.torque_enabled(), "leg {id}");
        assert_eq!(servo.value_at(address::OPERATING_MODE), Some(3));
        assert_eq!(servo.value_at(address::GOAL_POSITION), Some(position));
        assert_eq!(servo.value_at(address::GOAL_PWM), Some(885));
    }
    let imu = emulated.imu(imu_id(&bus)).unwrap();
    assert_eq!(imu.return_delay(), Duration::ZERO);
}

#[test]
fn readings_become_channels_in_config_order_with_directions() {
    let (_, bus, mut backend) = mirrored();
    let transport = bus_mut(&mut backend);
    for id in bus.drive_ids() {
        transport.servo_mut(id).unwrap().set_present(PresentState {
            velocity: 100,
            position: 1024,
            ..PresentState::default()
        });
    }
    let imu = ImuState::planar(0.1, 0.2, -0.3, 1);
    transport.imu_mut(imu_id(&bus)).unwrap().set_state(&imu);
    let mut sensors = SensorFrame::<5>::default();
    read(&mut backend, &mut sensors).unwrap();
    let wheel = velocity_to_rad_per_s(100);
    let expected = [0.1, 0.2, -0.3, wheel, -wheel];
    for (i, (&got, want)) in sensors.values.iter().zip(expected).enumerate() {
        assert!((got - want).abs() < 1e-9, "channel {i}: {got} vs {want}");
    }
    assert_eq!(sensors.fresh, [true; 5]);
    assert_eq!(backend.present().len(), 4, "wheels and legs are read");

    // The same IMU sample again: its channels are stale, the wheels fresh.
    read(&mut backend, &mut sensors).unwrap();
    assert_eq!(sensors.fresh, [false, false, false, true, true]);
}

#[test]
fn commands_are_clamped_and_the_safe_command_floats_the_wheels() {
    let (_, bus, mut backend) = mirrored();
    let goal = |backend: &mut Backend, id| {
        let servo = emulated(backend).servo(id).unwrap();
        (servo.torque_enabled(), servo.goal_pwm())
    };
    let (left, right) = (bus.drive_ids()[0], bus.drive_ids()[1]);
    let command = CommandFrame {
        values: [1000.0, -50.4],
        enable: true,
    };
    write(&mut backend, &command).unwrap();
    assert_eq!(goal(&mut backend, left), (true, 885));
    assert_eq!(goal(&mut backend, right), (true, -50));
    write(&mut backend, &CommandFrame::SAFE).unwrap();
    assert_eq!(goal(&mut backend, left), (false, 0));
    assert_eq!(goal(&mut backend, right), (false, 0));
    let nan = CommandFrame {
        values: [f64::NAN, 10.0],
        enable: true,
    };
    write(&mut backend, &nan).unwrap();
    assert_eq!(
        goal(&mut backend, left),
        (true, 0),
        "torque back on, NaN is 0"
    );
    assert_eq!(goal(&mut backend, right), (true, 10));
    backend.shutdown().unwrap();
    for id in bus.ids() {
        assert!(!emulated(&mut backend).servo(id).unwrap().torque_enabled());
    }
}

#[test]
fn configs_the_bus_cannot_serve_are_typed_errors() {
    // A channel the bus does not measure: no register holds the servos' voltage state.
    let unknown = BBOT_TOML.replacen(
        "link = \"body\"         # the IMU's gyro about the body's z axis\ngyro_axis = \"z\"",
        "state = \"voltage\"",
        1,
    );
    let error = FileBus::from_robot(&config_from(&unknown)).unwrap_err();
    assert!(error.starts_with("sensors.yaw_rate.state:"), "{error}");
    let no_imu = config_from(&BBOT_TOML.replace("imu_id = 100", ""));
    let error = FileBus::from_robot(&no_imu).unwrap_err();
    assert!(error.starts_with("backend.imu_id:"), "{error}");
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
    let error = FileBus::from_robot(&current).unwrap_err();
    assert!(
        error.starts_with("actuators.pwm_right.motor: every servo of the bus runs in one mode"),
        "{error}"
    );
    assert!(FileBus::from_robot(&config())
        .unwrap()
        .with_watchdog(Duration::from_secs(3))
        .is_err());
}

#[test]
fn a_servo_at_the_imu_id_and_a_silent_imu_fail_setup() {
    let config = config();
    let bus = FileBus::from_robot(&config).unwrap();
    let imu = imu_id(&bus);
    let mut wrong = EmulatedBus::with_ids(&bus.ids());
    wrong.add(EmulatedServo::new(imu));
    let error = Backend::connect(master(wrong), bus.clone()).err().unwrap();
    assert!(
        matches!(
            &error,
            FileBusError::Bus {
                during: "setting up the IMU",
                ids,
                source: Error::ModelMismatch {
                    id,
                    expected: imu_registers::MODEL_NUMBER,
                    actual: 1030
                }
            } if ids == &vec![imu] && *id == imu
        ),
        "{error:?}"
    );
    let silent = EmulatedBus::with_ids(&bus.ids());
    let error = Backend::connect(master(silent), bus).err().unwrap();
    assert!(error.is_timeout(), "{error}");
}

#[test]
fn a_lost_reply_makes_the_servo_channels_stale_and_the_next_read_recovers() {
    let (_, _, mut backend) = mirrored();
    let mut sensors = SensorFrame::<5>::default();
    read(&mut backend, &mut sensors).expect("a first read");
    // The servos' combined reply is lost: no error, the servo channels go stale.
    bus_mut(&mut backend).drop_replies(1);
    read(&mut backend, &mut sensors).expect("a lost reply is not an error");
    assert_eq!(backend.lost_replies(), 1);
    let servo_channels: Vec<bool> = sensors.fresh[3..].to_vec();
    assert_eq!(servo_channels, [false, false], "wheel channels stale");
    read(&mut backend, &mut sensors).expect("the next read recovers");
    assert!(sensors.fresh[3..].iter().all(|&f| f), "{:?}", sensors.fresh);
}

#[test]
fn replies_lost_on_too_many_cycles_in_a_row_end_the_run_with_bus_silent() {
    let (_, bus, mut backend) = mirrored();
    let mut sensors = SensorFrame::<5>::default();
    bus_mut(&mut backend).drop_replies(10_000);
    for cycle in 1..bus.lost_reply_limit {
        read(&mut backend, &mut sensors)
            .unwrap_or_else(|e| panic!("cycle {cycle} is within the limit: {e}"));
    }
    let error = read(&mut backend, &mut sensors).unwrap_err();
    let FileBusError::BusSilent {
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
    let last = last.as_ref().expect("the last loss");
    assert!(last.is_lost_reply(), "{last}");
    assert!(error.to_string().contains("consecutive cycles"), "{error}");
}

fn bus_mut(backend: &mut Backend) -> &mut EmulatedBus {
    backend.master_mut().transport_mut().bus_mut()
}
