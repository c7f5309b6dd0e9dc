//! The server's side of live tuning: answers `getParameters` and `setParameters`, checks each
//! value as its config key is checked, re-designs the gain on this (the server's) thread when a
//! weight changes, and queues the accepted change for the loop, which applies it between
//! cycles. A request is taken whole or refused whole, with a status message saying why.

use super::client::lock;
use super::parameters::{Asked, Knob, Parameter, ParameterTable};
use super::tuning::{Change, Designer, Inbox, Tunables, Update};
use foxglove::ws_protocol::parameter::{Parameter as WsParameter, ParameterValue};
use foxglove::ws_protocol::server::{ParameterValues, Status};
use foxglove::ws_protocol::JsonMessage;
use std::sync::Mutex;
use tokio_tungstenite::tungstenite::Message;

/// Changes the loop's queue holds before a set is refused as "not taken yet".
const CHANGE_QUEUE: usize = 64;

/// Live tuning as the server holds it.
pub(crate) struct ParameterService {
    /// `--live-read-only`: no parameters capability, every request refused.
    read_only: bool,
    state: Mutex<State>,
}

struct State {
    table: ParameterTable,
    designer: Option<Designer>,
    changes: rtrb::Producer<Change>,
    latched: bool,
}

impl ParameterService {
    /// The service of `tunables` (none: a run with nothing to tune), and the loop's inbox.
    pub(crate) fn new(tunables: Option<Tunables>, read_only: bool) -> (Self, Inbox) {
        let Tunables {
            lqr,
            tilt_limit,
            actuator_limits,
        } = tunables.unwrap_or_default();
        let mut entries = Vec::new();
        let mut designer = None;
        if let Some((q, r, design)) = lqr {
            for (i, &v) in q.iter().enumerate() {
                entries.push(entry(format!("lqr.q_diag[{i}]"), Knob::Q(i), v));
            }
            for (i, &v) in r.iter().enumerate() {
                entries.push(entry(format!("lqr.r_diag[{i}]"), Knob::R(i), v));
            }
            designer = Some(design);
        }
        if let Some(t) = tilt_limit {
            entries.push(entry("safety.tilt_limit".into(), Knob::Tilt(t), t));
        }
        for (i, (name, limit)) in actuator_limits.into_iter().enumerate() {
            entries.push(entry(
                format!("actuators.{name}.limit"),
                Knob::Limit(i, limit),
                limit,
            ));
        }
        entries.push(entry("stop".into(), Knob::Stop, 0.0));
        let (changes, consumer) = rtrb::RingBuffer::new(CHANGE_QUEUE);
        let initial = entries.iter().map(|p| (p.name.clone(), p.value)).collect();
        let state = State {
            table: ParameterTable { entries },
            designer,
            changes,
            latched: false,
        };
        let inbox = Inbox {
            changes: consumer,
            initial,
        };
        let service = Self {
            read_only,
            state: Mutex::new(state),
        };
        (service, inbox)
    }

    /// Whether clients may get and set parameters (the `parameters` capability).
    pub(crate) fn writable(&self) -> bool {
        !self.read_only
    }

    /// The answer to `getParameters` for `names` (empty: all).
    pub(crate) fn get(&self, names: &[String], id: Option<String>) -> Message {
        if self.read_only {
            return refusal();
        }
        let state = lock(&self.state);
        let all = &state.table.entries;
        let chosen: Vec<&Parameter> = if names.is_empty() {
            all.iter().collect()
        } else {
            all.iter().filter(|p| names.contains(&p.name)).collect()
        };
        values(chosen, id)
    }

    /// The answer to `setParameters` from `source`: the new values, or why nothing was set.
    pub(crate) fn set(&self, asked: &[WsParameter], id: Option<String>, source: &str) -> Message {
        if self.read_only {
            return refusal();
        }
        let mut state = lock(&self.state);
        match state.accept(asked, source) {
            Ok(()) => {
                let names: Vec<&str> = asked.iter().map(|p| p.name.as_str()).collect();
                let set = state
                    .table
                    .entries
                    .iter()
                    .filter(|p| names.contains(&p.name.as_str()))
                    .collect();
                values(set, id)
            }
            Err(why) => text(Status::error(format!("setParameters refused: {why}"))),
        }
    }
}

impl State {
    /// Checks every asked value, re-designs if a weight changes, queues the change and updates
    /// the table; on any error nothing changes.
    fn accept(&mut self, asked: &[WsParameter], source: &str) -> Result<(), String> {
        let mut candidate = self.table.clone();
        let mut change = Change {
            updates: Vec::new(),
            values: Vec::new(),
            source: source.to_string(),
        };
        let mut weights = false;
        for p in asked {
            let param = candidate.find(&p.name).ok_or_else(|| {
                format!(
                    "no parameter `{}` (parameters: {})",
                    p.name,
                    self.table.names()
                )
            })?;
            let knob = param.knob;
            let previous = param.value;
            let value = knob.check(&p.name, asked_value(p.value.as_ref()), self.latched)?;
            candidate.set(&p.name, value);
            change.values.push((p.name.clone(), value, previous));
            match knob {
                Knob::Q(_) | Knob::R(_) => weights = true,
                Knob::Tilt(_) => change.updates.push(Update::Tilt(value)),
                Knob::Limit(i, _) => change.updates.push(Update::Limit(i, value)),
                Knob::Stop if value > 0.0 => change.updates.push(Update::Stop),
                Knob::Stop => {}
            }
        }
        if weights {
            let (q, r) = candidate.weights();
            let design = self.designer.as_mut().ok_or("no designer")?;
            let gain = design(&q, &r).map_err(|e| format!("the LQR re-design failed: {e}"))?;
            change.updates.insert(0, Update::Gain(gain));
        }
        if self.changes.is_full() {
            return Err("the loop has not taken the previous changes yet; try again".into());
        }
        let stop = change.updates.contains(&Update::Stop);
        if self.changes.push(change).is_err() {
            return Err("the loop's queue is full".into());
        }
        self.latched |= stop;
        self.table = candidate;
        Ok(())
    }
}

fn entry(name: String, knob: Knob, value: f64) -> Parameter {
    Parameter { name, knob, value }
}

fn asked_value(value: Option<&ParameterValue>) -> Asked {
    match value {
        Some(ParameterValue::Float64(v)) => Asked::Number(*v),
        Some(ParameterValue::Integer(v)) => Asked::Number(*v as f64),
        Some(ParameterValue::Bool(b)) => Asked::Bool(*b),
        _ => Asked::Other,
    }
}

fn values(params: Vec<&Parameter>, id: Option<String>) -> Message {
    let list = params.into_iter().map(|p| match p.knob {
        Knob::Stop => WsParameter::bool(p.name.clone(), p.value > 0.0),
        _ => WsParameter::float64(p.name.clone(), p.value),
    });
    let message = ParameterValues::new(list);
    text(match id {
        Some(id) => message.with_id(id),
        None => message,
    })
}

fn refusal() -> Message {
    text(Status::error(
        "this live server is read-only (--live-read-only, the robot file's [live] read_only = true, or a run with nothing to tune): parameters cannot be read or set",
    ))
}

fn text(message: impl JsonMessage) -> Message {
    Message::text(JsonMessage::to_string(&message))
}
