//! `/parameters`: a tuned parameter's value, logged at the cycle it took effect (the values a
//! run started with are logged at its first cycle), with the regulator gain in force after it.

use serde_json::{json, Value};

/// The topic parameter changes are logged on.
pub const PARAMETERS_TOPIC: &str = "/parameters";

/// One parameter's value from one cycle on.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterNote {
    /// The cycle it took effect at (before that cycle's command was computed).
    pub cycle: u64,
    /// That cycle's time stamp, ns.
    pub t_ns: u64,
    /// The parameter's name (`lqr.q_diag[1]`, `safety.tilt_limit`, `stop`).
    pub name: String,
    /// Its value from this cycle on (`stop`: 1 latched).
    pub value: f64,
    /// Its value before (the same at the first cycle).
    pub previous: f64,
    /// Who set it: `config` for the starting values, else the live client's address.
    pub source: String,
    /// The regulator gain in force from this cycle on, actuator by actuator (row-major, one row
    /// per actuator); empty when the controller has no LQR gain.
    pub gain: Vec<f64>,
}

impl ParameterNote {
    /// The note as its `/parameters` JSON message.
    pub fn to_json(&self) -> Value {
        json!({
            "t": self.t_ns as f64 * 1e-9, "cycle": self.cycle, "name": self.name,
            "value": finite(self.value), "previous": finite(self.previous),
            "source": self.source, "gain": self.gain.iter().map(|&g| finite(g)).collect::<Vec<_>>(),
        })
    }
}

/// JSON has no infinity or NaN: those are written as null.
fn finite(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// The JSON Schema of `/parameters` messages.
pub fn parameters_schema() -> String {
    json!({"type": "object", "properties": {
        "t": {"type": "number"}, "cycle": {"type": "number"}, "name": {"type": "string"},
        "value": {"type": ["number", "null"]}, "previous": {"type": ["number", "null"]},
        "source": {"type": "string"},
        "gain": {"type": "array", "items": {"type": ["number", "null"]}},
    }})
    .to_string()
}
