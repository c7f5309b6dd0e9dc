//! The robot file against its URDF: the file can be read, every joint the TOML names is a
//! movable joint of the URDF, and the state vector covers every movable joint's position and
//! velocity (the simulation's linearization needs the whole state).

use super::checker::Checker;
use super::spans::Step::{Item, Key};
use super::{ConfigError, MotorModel, Quantity, RobotConfig};
use urdf_rs::JointType;

/// Checks `config` against the URDF it names (nothing to check without `urdf`).
pub(crate) fn check_urdf(c: &Checker<'_>, config: &RobotConfig) -> Result<(), ConfigError> {
    let Some(path) = config.urdf_path() else {
        return Ok(());
    };
    let urdf = Key("urdf");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        c.invalid(
            &[urdf],
            "urdf",
            format!("cannot read {}: {e}", path.display()),
        )
    })?;
    let robot = urdf_rs::read_from_string(&text).map_err(|e| {
        c.invalid(
            &[urdf],
            "urdf",
            format!("{} is not a URDF: {e}", path.display()),
        )
    })?;
    let movable = |name: &str| -> Result<Option<&urdf_rs::Joint>, String> {
        match robot.joints.iter().find(|j| j.name == name) {
            None => {
                let names: Vec<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
                Err(format!(
                    "`{name}` is not a joint of {}; its joints: {}",
                    path.display(),
                    names.join(", ")
                ))
            }
            Some(j) if one_dof(&j.joint_type) => Ok(Some(j)),
            Some(_) => Err(format!(
                "`{name}` is not a revolute, continuous or prismatic joint of {}",
                path.display()
            )),
        }
    };
    if config.states.is_empty() {
        let message = "a robot simulated from its URDF declares its [[states]] by name".into();
        return Err(c.invalid(&[urdf], "states", message));
    }
    for (i, s) in config.states.iter().enumerate() {
        if let Some(joint) = &s.joint {
            let at = [Key("states"), Item(i), Key("joint")];
            movable(joint).map_err(|m| c.invalid(&at, &format!("states.{}.joint", s.name), m))?;
        }
    }
    for (i, a) in config.actuators.iter().enumerate() {
        let Some(joint) = &a.joint else { continue };
        let at = [Key("actuators"), Item(i), Key("joint")];
        let key = format!("actuators.{}.joint", a.name);
        let j = movable(joint)
            .map_err(|m| c.invalid(&at, &key, m))?
            .filter(|j| j.joint_type == JointType::Prismatic);
        if j.is_some() && a.pulley_radius.is_none() && a.motor != Some(MotorModel::IdealTorque) {
            let message =
                format!("`{joint}` is prismatic: a motor drives it through a `pulley_radius` (m)");
            return Err(c.invalid(&at, &format!("actuators.{}.pulley_radius", a.name), message));
        }
    }
    check_coverage(c, config, &robot)
}

/// Every movable joint has a position and a velocity state; every XM430 in PWM mode a voltage.
fn check_coverage(
    c: &Checker<'_>,
    config: &RobotConfig,
    robot: &urdf_rs::Robot,
) -> Result<(), ConfigError> {
    let has = |joint: &str, q: Quantity| {
        config
            .states
            .iter()
            .any(|s| s.quantity == q && s.joint.as_deref() == Some(joint))
    };
    for j in robot.joints.iter().filter(|j| one_dof(&j.joint_type)) {
        for (q, what) in [
            (Quantity::Position, "position"),
            (Quantity::Velocity, "velocity"),
        ] {
            if !has(&j.name, q) {
                let message = format!(
                    "joint `{}` has no {what} state: the model needs every joint's position \
                     and velocity",
                    j.name
                );
                return Err(c.invalid(&[Key("states")], "states", message));
            }
        }
    }
    for a in &config.actuators {
        let voltage = config.states.iter().any(|s| {
            s.quantity == Quantity::Voltage && s.actuator.as_deref() == Some(a.name.as_str())
        });
        if a.motor == Some(MotorModel::Xm430Pwm) && !voltage {
            let message = format!(
                "actuator `{}` (xm430_pwm) has no voltage state: its 73.9 ms lag is part of \
                 the model",
                a.name
            );
            return Err(c.invalid(&[Key("states")], "states", message));
        }
    }
    Ok(())
}

/// A joint with one degree of freedom.
fn one_dof(t: &JointType) -> bool {
    matches!(
        t,
        JointType::Revolute | JointType::Continuous | JointType::Prismatic
    )
}
