//! What each logged channel carries: its topic, its JSON schema and the JSON of a cycle record.
//! The MCAP writer and any live view encode through here, so a Foxglove layout made on a log
//! fits the live channels field for field.

use super::layout::LogLayout;
use super::record::{trip_name, CycleRecord, SolverSample};
use serde_json::{json, Map, Value};

/// The per-cycle topics, in channel-id order (`/safety` only on a change of safety state).
pub const TOPICS: [&str; 5] = ["/sensors", "/estimate", "/command", "/timing", "/safety"];

/// A channel's JSON schema: its name (`upright.sensors` for `/sensors`) and its text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelSchema {
    /// The schema name.
    pub name: String,
    /// The JSON Schema (`jsonschema` encoding) naming every field with its type.
    pub text: String,
}

/// The schema of `topic` whose messages have `fields` (what Foxglove needs to plot).
pub fn channel_schema(topic: &str, fields: &[String]) -> ChannelSchema {
    let properties: Map<String, Value> = fields
        .iter()
        .map(|f| (f.clone(), json!({ "type": field_type(f) })))
        .collect();
    let schema = json!({"type": "object", "properties": properties});
    ChannelSchema {
        name: format!("upright{}", topic.replace('/', ".")),
        text: schema.to_string(),
    }
}

fn field_type(field: &str) -> &'static str {
    if field.ends_with("_fresh") || matches!(field, "enabled" | "overrun" | "tripped" | "fallback")
    {
        "boolean"
    } else if field == "reason" {
        "string"
    } else {
        "number"
    }
}

/// Turns cycle records into their channels' JSON messages. Keeps the safety state last
/// encoded: `/safety` gets a message on the first record and on every change only.
#[derive(Clone, Debug)]
pub struct RecordJson {
    layout: LogLayout,
    /// `None` before the first record: that one always gives a `/safety` message.
    last_trip: Option<Option<String>>,
}

impl RecordJson {
    /// An encoder for records of `layout`.
    pub fn new(layout: LogLayout) -> Self {
        Self {
            layout,
            last_trip: None,
        }
    }

    /// The layout the records follow.
    pub fn layout(&self) -> &LogLayout {
        &self.layout
    }

    /// Forgets the safety state last encoded: the next record gives a `/safety` message whatever
    /// its state (for a viewer that was not there for the last change).
    pub fn restart_safety(&mut self) {
        self.last_trip = None;
    }

    /// Calls `emit(index into TOPICS, message)` for each message of `r`, in topic order.
    pub fn encode<E>(
        &mut self,
        r: &CycleRecord,
        mut emit: impl FnMut(usize, &Value) -> Result<(), E>,
    ) -> Result<(), E> {
        let t = r.t_ns as f64 * 1e-9;
        let l = &self.layout;
        let mut sensors = object(t);
        for (i, name) in l.sensors.iter().enumerate() {
            sensors.insert(name.clone(), json!(r.sensors[i]));
            sensors.insert(format!("{name}_fresh"), json!(r.fresh[i]));
        }
        let mut estimate = object(t);
        for (i, name) in l.states.iter().enumerate() {
            estimate.insert(name.clone(), json!(r.estimate[i]));
        }
        let mut command = object(t);
        for (i, name) in l.actuators.iter().enumerate() {
            command.insert(format!("requested_{name}"), json!(r.requested[i]));
            command.insert(format!("applied_{name}"), json!(r.applied[i]));
        }
        command.insert("enabled".into(), json!(r.enabled));
        let timing = json!({
            "t": t, "cycle": r.cycle, "period_ns": r.period_ns, "compute_ns": r.compute_ns,
            "overrun": r.overrun, "rejected": r.rejected, "readmitted": r.readmitted,
        });
        emit(0, &Value::Object(sensors))?;
        emit(1, &Value::Object(estimate))?;
        emit(2, &Value::Object(command))?;
        emit(3, &timing)?;
        let trip = r.trip.as_ref().map(trip_name);
        if self.last_trip.as_ref() != Some(&trip) {
            let event = json!({"t": t, "cycle": r.cycle, "tripped": trip.is_some(), "reason": trip.clone().unwrap_or_default()});
            emit(4, &event)?;
            self.last_trip = Some(trip);
        }
        Ok(())
    }
}

/// The `/solver` message of the solve of cycle `cycle` stamped `t_ns`: what the log's JSON
/// encoding writes and what the live view and the Zenoh telemetry send.
pub fn solver_json(t_ns: u64, cycle: u64, s: &SolverSample) -> Value {
    json!({
        "t": t_ns as f64 * 1e-9, "cycle": cycle, "iterations": s.iterations,
        "primal_residual": s.primal_residual, "dual_residual": s.dual_residual,
        "fallback": s.fallback,
    })
}

fn object(t: f64) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("t".into(), json!(t));
    m
}

#[cfg(test)]
mod tests {
    use super::{channel_schema, RecordJson, TOPICS};
    use crate::{CycleRecord, LogLayout};
    use upright_core::TripReason;

    fn topics_of(json: &mut RecordJson, r: &CycleRecord) -> Vec<&'static str> {
        let mut topics = Vec::new();
        let _ = json.encode(r, |i, _| -> Result<(), ()> {
            topics.push(TOPICS[i]);
            Ok(())
        });
        topics
    }

    #[test]
    fn safety_is_encoded_on_the_first_record_on_each_change_and_after_a_restart() {
        let mut json = RecordJson::new(LogLayout::default());
        let calm = CycleRecord::default();
        let tripped = CycleRecord {
            trip: Some(TripReason::EStop),
            ..calm
        };
        let safety = |t: &[&str]| t.contains(&"/safety");
        assert!(safety(&topics_of(&mut json, &calm)));
        assert!(!safety(&topics_of(&mut json, &calm)));
        assert!(safety(&topics_of(&mut json, &tripped)));
        assert!(!safety(&topics_of(&mut json, &tripped)));
        json.restart_safety();
        assert_eq!(topics_of(&mut json, &tripped), TOPICS);
    }

    #[test]
    fn a_schema_names_every_field_with_its_type() {
        let fields = ["t", "pitch_fresh", "reason", "cycle"].map(String::from);
        let s = channel_schema("/safety", &fields);
        assert_eq!(s.name, "upright.safety");
        let v: serde_json::Value = serde_json::from_str(&s.text).expect("json");
        let p = &v["properties"];
        assert_eq!(p["t"]["type"], "number");
        assert_eq!(p["pitch_fresh"]["type"], "boolean");
        assert_eq!(p["reason"]["type"], "string");
        assert_eq!(p["cycle"]["type"], "number");
    }
}
