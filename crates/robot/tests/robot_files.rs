//! The robot files in `robots/` read, and their states resolve by name.

use std::path::Path;
use upright_robot::{Base, RobotConfig, StateRef};

fn load(name: &str) -> RobotConfig {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(name);
    RobotConfig::from_path(&path).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_new_robots_read_with_states_by_name() {
    for file in ["reaction_wheel.toml", "cartpole.toml"] {
        let config = load(file);
        assert_eq!(config.base, Base::Fixed);
        assert!(config.urdf_path().unwrap().is_file(), "{file}");
        for s in &config.sensors {
            let state = s.state.expect("every sensor measures a state");
            let Some(StateRef::Name(name)) = &s.state_ref else {
                panic!("{file}: {} names its state", s.name)
            };
            assert_eq!(&config.states[state].name, name);
        }
    }
}

/// `robots/cartpole.toml` with `from` replaced by `to`, read beside a copy of its URDF; the
/// error's text.
fn cartpole_error(from: &str, to: &str) -> String {
    let robots = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots");
    let text = std::fs::read_to_string(robots.join("cartpole.toml")).unwrap();
    assert!(text.contains(from), "{from}");
    let dir = std::env::temp_dir().join(format!(
        "upright-robot-{}-{}",
        std::process::id(),
        from.len()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(robots.join("cartpole.urdf"), dir.join("cartpole.urdf")).unwrap();
    let path = dir.join("cartpole.toml");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    let error = RobotConfig::from_path(&path).expect_err(to).to_string();
    std::fs::remove_dir_all(&dir).unwrap();
    error
}

#[test]
fn a_bad_robot_file_names_the_file_the_line_and_the_key() {
    let cases = [
        // A joint the URDF lacks.
        (
            "joint = \"cart\"\nmotor",
            "joint = \"carriage\"\nmotor",
            "actuators.belt_current.joint",
            "`carriage` is not a joint",
        ),
        // A sensor mapped to an unknown state.
        (
            "state = \"pole_rate\"",
            "state = \"pole_speed\"",
            "sensors.pole_rate.state",
            "`pole_speed` is not a state",
        ),
        // A movable joint without its velocity state.
        (
            "name = \"pole_rate\"\njoint = \"pole\"",
            "name = \"pole_rate\"\njoint = \"cart\"",
            "states",
            "joint `pole` has no velocity state",
        ),
        // A motor that does not take the actuator's kind of command.
        (
            "motor = \"xm430_current\"",
            "motor = \"xm430_pwm\"",
            "actuators.belt_current.motor",
            "takes pwm commands",
        ),
        // A belt without its pulley.
        (
            "pulley_radius = 0.05",
            "",
            "actuators.belt_current.pulley_radius",
            "is prismatic",
        ),
        // Two devices on one Dynamixel ID.
        (
            "dynamixel_id = 2",
            "dynamixel_id = 1",
            "backend.encoders.pole_servo.dynamixel_id",
            "Dynamixel ID 1 is also the servo of actuator `belt_current`",
        ),
        // A URDF that is not there.
        (
            "urdf = \"cartpole.urdf\"",
            "urdf = \"missing.urdf\"",
            "urdf",
            "cannot read",
        ),
    ];
    for (from, to, key, says) in cases {
        let error = cartpole_error(from, to);
        assert!(error.contains("cartpole.toml:"), "{error}");
        assert!(error.contains(&format!("key `{key}`")), "{key}: {error}");
        assert!(error.contains(says), "{says}: {error}");
    }
}

#[test]
fn an_odrive_motor_on_a_board_the_file_does_not_have_is_refused_at_load() {
    let robots = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots");
    let text = std::fs::read_to_string(robots.join("reaction_wheel.toml")).unwrap();
    let from = "name = \"wheel_motor\"\nboard = 0";
    assert!(text.contains(from));
    let bad = text.replacen(from, "name = \"wheel_motor\"\nboard = 3", 1);
    let error = RobotConfig::from_str_at(&bad, &robots.join("reaction_wheel.toml"))
        .expect_err("board 3 of 1")
        .to_string();
    assert!(
        error.contains("key `backend.odrive.motors.wheel_motor.board` = 3"),
        "{error}"
    );
    assert!(error.contains("below 1"), "{error}");
}
