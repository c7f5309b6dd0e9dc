//! Names of what a log holds, from the robot config: they become the messages' field names
//! (JSON keys, protobuf fields).

use super::record::{MAX_ACTUATORS, MAX_CHANNELS};

/// Channel names of a run.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct LogLayout {
    /// Robot name.
    pub robot: String,
    /// Sensor channel names, in frame order.
    pub sensors: Vec<String>,
    /// State names, in estimate order.
    pub states: Vec<String>,
    /// Actuator names, in command order.
    pub actuators: Vec<String>,
}

/// A layout that does not fit a [`super::CycleRecord`].
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("log layout: {what} has {count} entries, at most {max} fit a cycle record")]
pub struct LayoutError {
    /// `"sensors"`, `"states"` or `"actuators"`.
    pub what: &'static str,
    /// How many were given.
    pub count: usize,
    /// The capacity.
    pub max: usize,
}

impl LogLayout {
    /// Checks the layout fits a record.
    pub fn validate(&self) -> Result<(), LayoutError> {
        for (what, count, max) in [
            ("sensors", self.sensors.len(), MAX_CHANNELS),
            ("states", self.states.len(), MAX_CHANNELS),
            ("actuators", self.actuators.len(), MAX_ACTUATORS),
        ] {
            if count > max {
                return Err(LayoutError { what, count, max });
            }
        }
        Ok(())
    }

    /// Field names of each channel, `t` first.
    pub fn fields(&self, topic: &str) -> Vec<String> {
        self.typed_fields(topic)
            .into_iter()
            .map(|(f, _)| f)
            .collect()
    }

    /// Field names of each channel with what each holds, `t` first, in message order (a
    /// protobuf schema numbers them from 1 in this order). `/log_stats` and `/solver` included.
    pub fn typed_fields(&self, topic: &str) -> Vec<(String, FieldKind)> {
        use FieldKind::{Bool, Double, Text, UInt};
        let named = |names: &[String], kind: FieldKind, pre: &str, post: &str| {
            names
                .iter()
                .map(|n| (format!("{pre}{n}{post}"), kind))
                .collect::<Vec<_>>()
        };
        let fixed = |list: &[(&str, FieldKind)]| {
            list.iter()
                .map(|(n, k)| (n.to_string(), *k))
                .collect::<Vec<_>>()
        };
        let mut f = vec![("t".to_string(), Double)];
        match topic {
            "/sensors" => {
                f.extend(named(&self.sensors, Double, "", ""));
                f.extend(named(&self.sensors, Bool, "", "_fresh"));
            }
            "/estimate" => f.extend(named(&self.states, Double, "", "")),
            "/command" => {
                f.extend(named(&self.actuators, Double, "requested_", ""));
                f.extend(named(&self.actuators, Double, "applied_", ""));
                f.push(("enabled".into(), Bool));
            }
            "/timing" => f.extend(fixed(&[
                ("cycle", UInt),
                ("period_ns", UInt),
                ("compute_ns", UInt),
                ("overrun", Bool),
                ("rejected", UInt),
                ("readmitted", UInt),
            ])),
            "/safety" => f.extend(fixed(&[
                ("cycle", UInt),
                ("tripped", Bool),
                ("reason", Text),
            ])),
            "/solver" => f.extend(fixed(&[
                ("cycle", UInt),
                ("iterations", UInt),
                ("primal_residual", Double),
                ("dual_residual", Double),
                ("fallback", Bool),
            ])),
            "/log_stats" => f.extend(fixed(&[("records", UInt), ("dropped", UInt)])),
            _ => {}
        }
        f
    }
}

/// What a logged field holds (JSON has numbers, booleans and text; protobuf tells doubles from
/// counts).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldKind {
    /// A double: a time in s, a sensor value, a state, a command.
    Double,
    /// A count: a cycle number, nanoseconds, estimator rejections.
    UInt,
    /// A flag.
    Bool,
    /// Text (the safety trip's reason).
    Text,
}
