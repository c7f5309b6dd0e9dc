//! The state vector by name (`[[states]]`), what sensors measure by name, and the motor models
//! actuators declare: the part of a robot file that ties the model to the robot's joints.

use super::checker::Checker;
use super::range::Interval;
use super::spans::Step::{Item, Key};
use super::{ActuatorKind, ConfigError, RobotConfig};
use serde::Deserialize;

/// How the URDF's root link is held.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Base {
    /// Fixed to the world: a pivot, a rail, a foot pinned to the ground.
    Fixed,
    /// Free: a wheeled robot standing on the ground.
    #[default]
    Floating,
}

/// What a state is.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// A joint's coordinate (rad, or m for a prismatic joint), or a link's pitch (rad).
    Position,
    /// A joint's rate (rad/s, or m/s), or a link's pitch rate (rad/s).
    Velocity,
    /// A servo's applied voltage (V), the lagged state of an XM430 in PWM mode.
    Voltage,
}

/// A state as a sensor names it: its index in the state vector, or its name in `[[states]]`.
#[derive(Clone, Debug, Deserialize, PartialEq, Eq)]
#[serde(untagged)]
pub enum StateRef {
    /// Index in the state vector, from 0.
    Index(usize),
    /// Name of a `[[states]]` entry.
    Name(String),
}

/// One entry of the state vector (`[[states]]`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StateConfig {
    /// Name (what sensors, weights and logs call it).
    pub name: String,
    /// The URDF joint whose position or velocity this is.
    pub joint: Option<String>,
    /// Several URDF joints that move together, this state being their mean (two wheels on one
    /// axle driven by the same model input).
    pub joints: Option<Vec<String>>,
    /// The URDF link whose pitch (rad, its tilt about the world's y axis, positive when its z
    /// axis leans toward +x) or pitch rate this is: the root link of a floating base.
    pub link: Option<String>,
    /// The actuator whose internal state this is (`quantity = "voltage"`).
    pub actuator: Option<String>,
    /// Several actuators driven together, this state being their mean voltage.
    pub actuators: Option<Vec<String>>,
    /// What the state is.
    pub quantity: Quantity,
}

impl StateConfig {
    /// The joints this state reads (`joint` or `joints`; empty for a link or voltage state).
    pub fn joint_names(&self) -> Vec<&str> {
        names(&self.joint, &self.joints)
    }

    /// The actuators this state reads (`actuator` or `actuators`).
    pub fn actuator_names(&self) -> Vec<&str> {
        names(&self.actuator, &self.actuators)
    }
}

fn names<'a>(one: &'a Option<String>, many: &'a Option<Vec<String>>) -> Vec<&'a str> {
    let mut all: Vec<&str> = one.iter().map(String::as_str).collect();
    all.extend(many.iter().flatten().map(String::as_str));
    all
}

/// The motor behind an actuator's command, as the simulation models it.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum MotorModel {
    /// Dynamixel XM430-W210 in PWM mode: voltage through a 73.9 ms lag, back-EMF damping.
    Xm430Pwm,
    /// Dynamixel XM430-W210 in current mode: torque = k_t · I (A), clipped at the limit.
    Xm430Current,
    /// ODrive axis in current control: torque = I / 39.5388 A per N·m unless `torque_constant`.
    OdriveCurrent,
    /// The command is the joint torque (N·m) or force (N).
    IdealTorque,
}

impl MotorModel {
    /// The command unit this motor takes.
    pub fn kind(self) -> ActuatorKind {
        match self {
            Self::Xm430Pwm => ActuatorKind::Pwm,
            Self::Xm430Current | Self::OdriveCurrent => ActuatorKind::Current,
            Self::IdealTorque => ActuatorKind::Torque,
        }
    }

    /// The name as the TOML writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Xm430Pwm => "xm430_pwm",
            Self::Xm430Current => "xm430_current",
            Self::OdriveCurrent => "odrive_current",
            Self::IdealTorque => "ideal_torque",
        }
    }
}

/// Turns each sensor's `state` (an index or a name) into the index the estimator uses.
pub(crate) fn resolve_sensor_states(
    c: &Checker<'_>,
    config: &mut RobotConfig,
) -> Result<(), ConfigError> {
    for i in 0..config.sensors.len() {
        let index = match &config.sensors[i].state_ref {
            None => None,
            Some(StateRef::Index(j)) => Some(*j),
            Some(StateRef::Name(name)) => Some(config.state_index(name).ok_or_else(|| {
                let key = format!("sensors.{}.state", config.sensors[i].name);
                let message = format!("`{name}` is not a state; {}", names_of(config));
                c.invalid(&[Key("sensors"), Item(i), Key("state")], &key, message)
            })?),
        };
        config.sensors[i].state = index;
    }
    Ok(())
}

/// What `[[states]]` names, for error messages.
fn names_of(config: &RobotConfig) -> String {
    if config.states.is_empty() {
        return "the file has no [[states]], so states are named by index".into();
    }
    let names: Vec<&str> = config.states.iter().map(|s| s.name.as_str()).collect();
    format!("[[states]] names: {}", names.join(", "))
}

/// `[[states]]` and the actuators' motor keys: one state per LQR weight, unique names, joint
/// states with a joint, voltage states on an XM430 in PWM mode, motors matching their `kind`.
pub(crate) fn check_states(c: &Checker<'_>, config: &RobotConfig) -> Result<(), ConfigError> {
    check_motors(c, config)?;
    let states = &config.states;
    if states.is_empty() {
        return Ok(());
    }
    let weights = config.lqr.q_diag.get_ref().len();
    if states.len() != weights {
        let message = format!(
            "{} state(s), but lqr.q_diag has {weights} weight(s): one per state",
            states.len()
        );
        return Err(c.invalid(&[Key("states")], "states", message));
    }
    for (i, s) in states.iter().enumerate() {
        let at = |f| [Key("states"), Item(i), Key(f)];
        if s.name.is_empty() {
            return Err(c.invalid(&at("name"), &format!("states[{i}].name"), "is empty".into()));
        }
        if let Some(first) = states[..i].iter().position(|o| o.name == s.name) {
            let message = format!("`{}` is also the name of states[{first}]", s.name);
            return Err(c.invalid(&at("name"), &format!("states[{i}].name"), message));
        }
        match s.quantity {
            Quantity::Position | Quantity::Velocity => check_motion_state(c, s, i)?,
            Quantity::Voltage => check_voltage_state(c, config, i)?,
        }
    }
    Ok(())
}

/// A position or velocity state reads exactly one of: a `joint`, a list of `joints` (their
/// mean, each named once), or a `link`'s pitch.
fn check_motion_state(c: &Checker<'_>, s: &StateConfig, i: usize) -> Result<(), ConfigError> {
    let at = |f| [Key("states"), Item(i), Key(f)];
    let key = |f: &str| format!("states.{}.{f}", s.name);
    let given = [s.joint.is_some(), s.joints.is_some(), s.link.is_some()];
    if given.iter().filter(|&&g| g).count() != 1 {
        let message = "a position or velocity state names exactly one of its URDF `joint`, \
                       the `joints` it is the mean of, or the `link` whose pitch it is"
            .into();
        return Err(c.invalid(&at("quantity"), &key("joint"), message));
    }
    if s.actuator.is_some() || s.actuators.is_some() {
        let message = "only a voltage state belongs to an actuator".into();
        return Err(c.invalid(&at("quantity"), &key("actuator"), message));
    }
    if let Some(list) = &s.joints {
        check_list(c, list, &at("joints"), &key("joints"))?;
    }
    Ok(())
}

/// A list of names is not empty and names each entry once.
fn check_list(
    c: &Checker<'_>,
    list: &[String],
    at: &[super::spans::Step<'_>],
    key: &str,
) -> Result<(), ConfigError> {
    if list.is_empty() {
        return Err(c.invalid(at, key, "is empty".into()));
    }
    for (j, name) in list.iter().enumerate() {
        if list[..j].contains(name) {
            return Err(c.invalid(at, key, format!("names `{name}` twice")));
        }
    }
    Ok(())
}

/// A voltage state belongs to one or more actuators of the file whose motor is `xm430_pwm`.
fn check_voltage_state(c: &Checker<'_>, config: &RobotConfig, i: usize) -> Result<(), ConfigError> {
    let s = &config.states[i];
    let field = if s.actuators.is_some() {
        "actuators"
    } else {
        "actuator"
    };
    let at = [Key("states"), Item(i), Key(field)];
    let key = format!("states.{}.{field}", s.name);
    if s.joint.is_some() || s.joints.is_some() || s.link.is_some() {
        let message = "a voltage state names the `actuator` it belongs to, not a joint or link";
        return Err(c.invalid(
            &[Key("states"), Item(i), Key("quantity")],
            &key,
            message.into(),
        ));
    }
    let names = s.actuator_names();
    if names.is_empty() || (s.actuator.is_some() && s.actuators.is_some()) {
        let message = "a voltage state names the `actuator` (or `actuators`) it belongs to".into();
        return Err(c.invalid(&[Key("states"), Item(i), Key("quantity")], &key, message));
    }
    if let Some(list) = &s.actuators {
        check_list(c, list, &at, &key)?;
    }
    for name in names {
        match config.actuators.iter().find(|a| a.name == name) {
            None => return Err(c.invalid(&at, &key, format!("`{name}` is not an actuator"))),
            Some(a) if a.motor != Some(MotorModel::Xm430Pwm) => {
                let message =
                    format!("`{name}` has no voltage state: only `motor = \"xm430_pwm\"` has");
                return Err(c.invalid(&at, &key, message));
            }
            Some(_) => {}
        }
    }
    Ok(())
}

/// Each actuator's motor matches its `kind`; pulley radius and torque constant are in range.
fn check_motors(c: &Checker<'_>, config: &RobotConfig) -> Result<(), ConfigError> {
    for (i, a) in config.actuators.iter().enumerate() {
        let at = |f| [Key("actuators"), Item(i), Key(f)];
        let key = |f: &str| format!("actuators.{}.{f}", a.name);
        if let Some(motor) = a.motor.filter(|m| m.kind() != a.kind) {
            let message = format!(
                "`{}` takes {} commands, but kind = \"{}\"",
                motor.as_str(),
                motor.kind(),
                a.kind
            );
            return Err(c.invalid(&at("motor"), &key("motor"), message));
        }
        let radius = Interval::positive_up_to(10.0, "m");
        c.optional(
            &at("pulley_radius"),
            &key("pulley_radius"),
            a.pulley_radius,
            radius,
        )?;
        let kt = Interval::positive_up_to(100.0, "N·m/A");
        c.optional(
            &at("torque_constant"),
            &key("torque_constant"),
            a.torque_constant,
            kt,
        )?;
        if config.urdf.is_some() && (a.joint.is_none() || a.motor.is_none()) {
            let message =
                "a robot simulated from its URDF names each actuator's `joint` and `motor`";
            return Err(c.invalid(&at("name"), &key("joint"), message.into()));
        }
    }
    Ok(())
}
