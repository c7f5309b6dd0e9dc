//! Names of what a log holds, from the robot config: they become the JSON field names.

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
        let mut f = vec!["t".to_string()];
        match topic {
            "/sensors" => {
                f.extend(self.sensors.iter().cloned());
                f.extend(self.sensors.iter().map(|s| format!("{s}_fresh")));
            }
            "/estimate" => f.extend(self.states.iter().cloned()),
            "/command" => {
                f.extend(self.actuators.iter().map(|a| format!("requested_{a}")));
                f.extend(self.actuators.iter().map(|a| format!("applied_{a}")));
                f.push("enabled".into());
            }
            "/timing" => f.extend(
                [
                    "cycle",
                    "period_ns",
                    "compute_ns",
                    "overrun",
                    "rejected",
                    "readmitted",
                ]
                .map(String::from),
            ),
            "/safety" => f.extend(["cycle", "tripped", "reason"].map(String::from)),
            _ => {}
        }
        f
    }
}
