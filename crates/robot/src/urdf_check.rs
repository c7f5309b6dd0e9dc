//! The robot file against its URDF: the file can be read, every joint the TOML names is a
//! movable joint of the URDF, and the state vector covers every movable joint's position and
//! velocity (the simulation's linearization needs the whole state).

use super::chain::{link_chain, root_link};
use super::checker::Checker;
use super::spans::Step::{Item, Key};
use super::{Base, ConfigError, MotorModel, Quantity, RobotConfig};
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
        let field = if s.joints.is_some() {
            "joints"
        } else {
            "joint"
        };
        let at = [Key("states"), Item(i), Key(field)];
        for joint in s.joint_names() {
            movable(joint).map_err(|m| c.invalid(&at, &format!("states.{}.{field}", s.name), m))?;
        }
        if let Some(link) = &s.link {
            check_link_state(c, config, &robot, i, link)?;
        }
    }
    check_gyros(c, config, &robot)?;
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
    let by_link: Vec<&str> = match config.base {
        Base::Fixed => config
            .states
            .iter()
            .filter_map(|s| s.link.as_deref())
            .filter_map(|l| link_chain(config, robot, l).ok())
            .map(|chain| chain.solved)
            .collect(),
        Base::Floating => Vec::new(),
    };
    let has = |joint: &str, q: Quantity| {
        by_link.contains(&joint)
            || config
                .states
                .iter()
                .any(|s| s.quantity == q && s.joint_names().contains(&joint))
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
    let pitch = config.states.iter().any(|s| s.link.is_some());
    if config.base == Base::Floating && !pitch {
        let message = format!(
            "base = \"floating\" (the default): the model needs the pitch of the root link{} \
             as a state (`link = ...`, position and velocity), or the file says base = \"fixed\"",
            root_link(robot)
                .map(|r| format!(" `{r}`"))
                .unwrap_or_default()
        );
        return Err(c.invalid(&[Key("states")], "states", message));
    }
    for a in &config.actuators {
        let voltage = config.states.iter().any(|s| {
            s.quantity == Quantity::Voltage && s.actuator_names().contains(&a.name.as_str())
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

/// A link state is the pitch (or pitch rate) of a floating base's root link, which then needs
/// both; a fixed base's links move only through its joints.
fn check_link_state(
    c: &Checker<'_>,
    config: &RobotConfig,
    robot: &urdf_rs::Robot,
    i: usize,
    link: &str,
) -> Result<(), ConfigError> {
    let at = [Key("states"), Item(i), Key("link")];
    let key = format!("states.{}.link", config.states[i].name);
    let root = root_link(robot);
    if !robot.links.iter().any(|l| l.name == link) {
        return Err(c.invalid(&at, &key, format!("`{link}` is not a link of the URDF")));
    }
    if let Some(other) = config
        .states
        .iter()
        .find_map(|s| s.link.as_deref().filter(|l| *l != link))
    {
        let message = format!("`{link}` and `{other}`: the states name one link's pitch at most");
        return Err(c.invalid(&at, &key, message));
    }
    if config.base == Base::Fixed {
        link_chain(config, robot, link).map_err(|m| c.invalid(&at, &key, m))?;
    } else if root != Some(link) {
        let message = format!(
            "`{link}` is not the URDF's root link{}: a floating base's pitch is its root's",
            root.map(|r| format!(" (`{r}`)")).unwrap_or_default()
        );
        return Err(c.invalid(&at, &key, message));
    }
    for q in [Quantity::Position, Quantity::Velocity] {
        let both = config
            .states
            .iter()
            .any(|s| s.quantity == q && s.link.as_deref() == Some(link));
        if !both {
            let message = format!("the base `{link}` needs both a pitch and a pitch-rate state");
            return Err(c.invalid(&at, &key, message));
        }
    }
    Ok(())
}

/// A gyro sensor names a link of the URDF and an axis, and measures no state besides.
fn check_gyros(
    c: &Checker<'_>,
    config: &RobotConfig,
    robot: &urdf_rs::Robot,
) -> Result<(), ConfigError> {
    for (i, s) in config.sensors.iter().enumerate() {
        let at = |f| [Key("sensors"), Item(i), Key(f)];
        let key = |f: &str| format!("sensors.{}.{f}", s.name);
        match (&s.link, s.gyro_axis) {
            (None, None) => continue,
            (Some(_), None) | (None, Some(_)) => {
                let message = "a gyro names both its `link` and its `gyro_axis`".into();
                return Err(c.invalid(&at("name"), &key("gyro_axis"), message));
            }
            (Some(link), Some(_)) => {
                if !robot.links.iter().any(|l| &l.name == link) {
                    let message = format!("`{link}` is not a link of the URDF");
                    return Err(c.invalid(&at("link"), &key("link"), message));
                }
                if s.state.is_some() {
                    let message = "a gyro measures its link's rate, not a state: drop one".into();
                    return Err(c.invalid(&at("state"), &key("state"), message));
                }
            }
        }
    }
    Ok(())
}

/// A joint with one degree of freedom.
pub(crate) fn one_dof(t: &JointType) -> bool {
    matches!(
        t,
        JointType::Revolute | JointType::Continuous | JointType::Prismatic
    )
}
