//! The checks of the `[[sensors]]` and `[[actuators]]` lists: named, unique, within the model's
//! sizes, and every number in range. Keys in errors are `sensors.<name>.<field>`.

use super::checker::Checker;
use super::range::Interval;
use super::spans::Step::{self, Item, Key};
use super::{ActuatorConfig, ConfigError, SensorConfig, MAX_CHANNELS};

/// What `[min, max]` windows must be.
const WINDOW: &str = "[min, max], two finite numbers with min < max";

/// Every `[[<list>]]` entry has a name no other entry has.
fn check_names<'n>(
    c: &Checker<'_>,
    list: &'static str,
    names: impl Iterator<Item = &'n str>,
) -> Result<(), ConfigError> {
    let names: Vec<&str> = names.collect();
    c.count(&[Key(list)], list, names.len(), MAX_CHANNELS)?;
    for (i, name) in names.iter().enumerate() {
        let at = [Key(list), Item(i), Key("name")];
        let key = format!("{list}[{i}].name");
        if name.is_empty() {
            return Err(c.invalid(&at, &key, "is empty".into()));
        }
        if let Some(first) = names[..i].iter().position(|n| n == name) {
            let message = format!("`{name}` is also the name of {list}[{first}]");
            return Err(c.invalid(&at, &key, message));
        }
    }
    Ok(())
}

/// The path of `field` of entry `i` of `list`.
fn field<'s>(list: &'s str, i: usize, field: &'s str) -> [Step<'s>; 3] {
    [Key(list), Item(i), Key(field)]
}

/// `[[sensors]]`: the measured state exists, the noise variance is positive, the window is
/// `[min, max]` of finite numbers with min < max.
pub(crate) fn check_sensors(
    c: &Checker<'_>,
    sensors: &[SensorConfig],
    states: usize,
) -> Result<(), ConfigError> {
    check_names(c, "sensors", sensors.iter().map(|s| s.name.as_str()))?;
    for (i, s) in sensors.iter().enumerate() {
        let key = |f: &str| format!("sensors.{}.{f}", s.name);
        if let Some(state) = s.state.filter(|&j| j >= states) {
            let message = format!(
                "{state}, but lqr.q_diag gives the model {states} state(s), numbered from 0"
            );
            return Err(c.invalid(&field("sensors", i, "state"), &key("state"), message));
        }
        let at = field("sensors", i, "noise_variance");
        c.number(
            &at,
            &key("noise_variance"),
            s.noise_variance,
            Interval::POSITIVE,
        )?;
        check_window(c, &field("sensors", i, "window"), &key("window"), s.window)?;
        let rate = Interval::positive_up_to(super::MAX_RATE_HZ, "Hz");
        c.optional(
            &field("sensors", i, "rate_hz"),
            &key("rate_hz"),
            s.rate_hz,
            rate,
        )?;
        let latency = Interval {
            lo: Some(0.0),
            lo_closed: true,
            hi: Some(1.0),
            unit: "s",
        };
        c.optional(
            &field("sensors", i, "latency_s"),
            &key("latency_s"),
            s.latency_s,
            latency,
        )?;
        let loss = Interval {
            lo: Some(0.0),
            lo_closed: true,
            hi: Some(0.5),
            unit: "",
        };
        c.optional(&field("sensors", i, "loss"), &key("loss"), s.loss, loss)?;
    }
    Ok(())
}

/// A sensor window: exactly two entries in the file (serde would drop a third), finite, ordered.
fn check_window(
    c: &Checker<'_>,
    at: &[Step<'_>],
    key: &str,
    window: Option<[f64; 2]>,
) -> Result<(), ConfigError> {
    let Some([min, max]) = window else {
        return Ok(());
    };
    let two = c.tree().array_len(at).is_none_or(|n| n == 2);
    if two && min.is_finite() && max.is_finite() && min < max {
        Ok(())
    } else {
        Err(c.out_of_range(at, key, format!("[{min}, {max}]"), WINDOW.into()))
    }
}

/// `[[actuators]]`: a ±1 direction, an existing model input, and a positive scale, limit and
/// rate limit; a deadband compensation within [0, limit).
pub(crate) fn check_actuators(
    c: &Checker<'_>,
    actuators: &[ActuatorConfig],
    inputs: usize,
) -> Result<(), ConfigError> {
    check_names(c, "actuators", actuators.iter().map(|a| a.name.as_str()))?;
    for (i, a) in actuators.iter().enumerate() {
        let key = |f: &str| format!("actuators.{}.{f}", a.name);
        let d = *a.direction.get_ref();
        if d != 1 && d != -1 {
            let at = field("actuators", i, "direction");
            return Err(c.out_of_range(&at, &key("direction"), d.to_string(), "1 or -1".into()));
        }
        if a.model_input >= inputs {
            let message = format!(
                "{}, but lqr.r_diag gives the model {inputs} input(s), numbered from 0",
                a.model_input
            );
            let at = field("actuators", i, "model_input");
            return Err(c.invalid(&at, &key("model_input"), message));
        }
        let positive = [("scale", a.scale), ("limit", a.limit)];
        for (name, value) in positive {
            c.number(
                &field("actuators", i, name),
                &key(name),
                value,
                Interval::POSITIVE,
            )?;
        }
        let at = field("actuators", i, "rate_limit");
        c.optional(&at, &key("rate_limit"), a.rate_limit, Interval::POSITIVE)?;
        check_deadband(c, i, a, &key("deadband_compensation"))?;
        check_hold(c, i, a, &key("hold_current"))?;
    }
    Ok(())
}

/// Largest |hold_current| (A).
const MAX_HOLD_A: f64 = 100.0;

/// A hold current is finite, within ±100 A (an ODrive v3's reach), and only on a current
/// actuator no Dynamixel drives (the Dynamixel backend does not add it).
fn check_hold(c: &Checker<'_>, i: usize, a: &ActuatorConfig, key: &str) -> Result<(), ConfigError> {
    let h = a.hold_current;
    let at = field("actuators", i, "hold_current");
    if h == 0.0 {
        return Ok(());
    }
    let dynamixel = matches!(
        a.motor,
        Some(super::MotorModel::Xm430Current | super::MotorModel::Xm430Pwm)
    );
    if a.kind != super::ActuatorKind::Current || dynamixel {
        let message = format!(
            "{h} on a `{}` actuator: a hold current needs kind = \"current\" on an ODrive \
             (or ideal) motor",
            a.kind
        );
        return Err(c.invalid(&at, key, message));
    }
    if h.is_finite() && h.abs() <= MAX_HOLD_A {
        return Ok(());
    }
    let allowed = format!("a finite number in [-{MAX_HOLD_A}, {MAX_HOLD_A}] A");
    Err(c.out_of_range(&at, key, h.to_string(), allowed))
}

/// A deadband compensation is >= 0 and below the limit (at the limit it would be all there is).
fn check_deadband(
    c: &Checker<'_>,
    i: usize,
    a: &ActuatorConfig,
    key: &str,
) -> Result<(), ConfigError> {
    let d = a.deadband_compensation;
    if d.is_finite() && (0.0..a.limit).contains(&d) {
        return Ok(());
    }
    let allowed = format!("a finite number in [0, {}) (below the limit)", a.limit);
    let at = field("actuators", i, "deadband_compensation");
    Err(c.out_of_range(&at, key, d.to_string(), allowed))
}
