//! What the monitor shows, gathered from the samples: the loop's rate and period error over the
//! last second of run time, the pitch, the applied commands, the safety state, and the cycles
//! this view missed (gaps in `/timing`'s cycle numbers: messages the server dropped for it),
//! and for a controller that solves, its last solve's iterations and the fallbacks seen.

use super::source::Sample;
use serde_json::{Map, Value};
use std::collections::VecDeque;

/// Run time the rate and the period error are taken over (s).
const WINDOW_S: f64 = 1.0;

/// The monitor's state.
#[derive(Clone, Debug, Default)]
pub struct MonitorView {
    robot: String,
    pitch_field: Option<String>,
    /// Cycles between two `/timing` messages of a complete stream (0 taken as 1).
    stride: u64,
    /// (cycle, run time s, period ns) of the last [`WINDOW_S`].
    window: VecDeque<(u64, f64, f64)>,
    timing_messages: u64,
    last_cycle: Option<u64>,
    lost: u64,
    overruns: u64,
    pitch: Option<(String, f64)>,
    command: Map<String, Value>,
    safety: Option<Map<String, Value>>,
    solver: Option<SolverView>,
}

/// What `/solver` said: the last solve's iterations, and the solves that fell back.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SolverView {
    /// Iterations of the last solve seen.
    pub iterations: u64,
    /// Solves seen.
    pub solves: u64,
    /// Of them, the cycles that used the fallback controller.
    pub fallbacks: u64,
}

/// The view at one moment.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Snapshot {
    /// The robot.
    pub robot: String,
    /// The last cycle seen.
    pub cycle: Option<u64>,
    /// Its run time (s).
    pub t_s: Option<f64>,
    /// Cycles per second of run time over the last second.
    pub rate_hz: Option<f64>,
    /// The mean measured period over the last second (µs).
    pub period_us: Option<f64>,
    /// The largest distance of a period from the nominal one (1 / rate) over the last second
    /// (µs).
    pub period_error_us: Option<f64>,
    /// Overruns seen.
    pub overruns: u64,
    /// The pitch state's name and value (rad).
    pub pitch: Option<(String, f64)>,
    /// Each actuator's applied command, by name.
    pub commands: Vec<(String, f64)>,
    /// Whether the actuators were enabled.
    pub enabled: Option<bool>,
    /// `None`: armed; else the trip reason.
    pub tripped: Option<String>,
    /// Whether a `/safety` message was seen.
    pub safety_known: bool,
    /// `/timing` messages seen.
    pub timing_messages: u64,
    /// Cycles missed (gaps in the cycle numbers).
    pub lost: u64,
    /// The solver's, once a `/solver` message was seen (an LQR run has none).
    pub solver: Option<SolverView>,
}

impl MonitorView {
    /// A view of `robot`, showing `/estimate`'s field `pitch` (default: found by name).
    pub fn new(robot: String, pitch: Option<String>) -> Self {
        Self {
            robot,
            pitch_field: pitch,
            ..Self::default()
        }
    }

    /// A view of a stream that carries every `stride`th cycle (and, off that grid, the cycles
    /// whose safety state changed): only a missing cycle of the grid counts as lost.
    pub fn with_stride(mut self, stride: u64) -> Self {
        self.stride = stride.max(1);
        self
    }

    /// Takes one sample.
    pub fn add(&mut self, sample: &Sample) {
        let Some(m) = sample.message.as_object() else {
            return;
        };
        match sample.topic.as_str() {
            "/timing" => self.timing(m),
            "/estimate" => self.estimate(m),
            "/command" => self.command = m.clone(),
            "/safety" => self.safety = Some(m.clone()),
            "/solver" => self.solve(m),
            _ => {}
        }
    }

    fn timing(&mut self, m: &Map<String, Value>) {
        let (Some(cycle), Some(t)) = (m.get("cycle").and_then(Value::as_u64), number(m, "t"))
        else {
            return;
        };
        self.timing_messages += 1;
        if let Some(last) = self.last_cycle {
            // Grid cycles strictly between the last one seen and this one.
            let stride = self.stride.max(1);
            self.lost += (cycle.saturating_sub(1) / stride).saturating_sub(last / stride);
        }
        self.last_cycle = Some(cycle);
        self.overruns += u64::from(m.get("overrun").and_then(Value::as_bool) == Some(true));
        let period = number(m, "period_ns").unwrap_or(f64::NAN);
        self.window.push_back((cycle, t, period));
        while self
            .window
            .front()
            .is_some_and(|&(_, t0, _)| t - t0 > WINDOW_S)
        {
            self.window.pop_front();
        }
    }

    fn solve(&mut self, m: &Map<String, Value>) {
        let Some(iterations) = m.get("iterations").and_then(Value::as_u64) else {
            return;
        };
        let solver = self.solver.get_or_insert_with(SolverView::default);
        solver.iterations = iterations;
        solver.solves += 1;
        solver.fallbacks += u64::from(m.get("fallback").and_then(Value::as_bool) == Some(true));
    }

    fn estimate(&mut self, m: &Map<String, Value>) {
        if self.pitch_field.is_none() {
            let states: Vec<&String> = m.keys().filter(|k| k.as_str() != "t").collect();
            self.pitch_field = states
                .iter()
                .find(|k| k.as_str() == "pitch")
                .or_else(|| states.iter().find(|k| k.contains("pitch")))
                .or_else(|| states.iter().find(|k| k.contains("angle")))
                .map(|k| k.to_string());
        }
        if let Some(field) = &self.pitch_field {
            if let Some(v) = number(m, field) {
                self.pitch = Some((field.clone(), v));
            }
        }
    }

    /// The view now.
    pub fn snapshot(&self) -> Snapshot {
        let (rate_hz, period_us, period_error_us) = self.rates();
        let commands = self
            .command
            .iter()
            .filter_map(|(k, v)| Some((k.strip_prefix("applied_")?.to_string(), v.as_f64()?)))
            .collect();
        let tripped = self.safety.as_ref().and_then(|s| {
            (s.get("tripped").and_then(Value::as_bool) == Some(true)).then(|| {
                let reason = s.get("reason").and_then(Value::as_str).unwrap_or_default();
                reason.to_string()
            })
        });
        Snapshot {
            robot: self.robot.clone(),
            cycle: self.last_cycle,
            t_s: self.window.back().map(|w| w.1),
            rate_hz,
            period_us,
            period_error_us,
            overruns: self.overruns,
            pitch: self.pitch.clone(),
            commands,
            enabled: self.command.get("enabled").and_then(Value::as_bool),
            tripped,
            safety_known: self.safety.is_some(),
            timing_messages: self.timing_messages,
            lost: self.lost,
            solver: self.solver,
        }
    }

    /// Rate (cycles per second of run time), mean period and largest period error (µs).
    fn rates(&self) -> (Option<f64>, Option<f64>, Option<f64>) {
        let (Some(first), Some(last)) = (self.window.front(), self.window.back()) else {
            return (None, None, None);
        };
        let span = last.1 - first.1;
        if last.0 <= first.0 || span <= 0.0 {
            return (None, None, None);
        }
        let rate = (last.0 - first.0) as f64 / span;
        let periods: Vec<f64> = self.window.iter().skip(1).map(|w| w.2).collect();
        let mean = periods.iter().sum::<f64>() / periods.len().max(1) as f64;
        let nominal = 1e9 / rate;
        let error = periods
            .iter()
            .map(|p| (p - nominal).abs())
            .fold(0.0, f64::max);
        (Some(rate), Some(mean * 1e-3), Some(error * 1e-3))
    }
}

fn number(m: &Map<String, Value>, key: &str) -> Option<f64> {
    m.get(key).and_then(Value::as_f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn sample(topic: &str, message: Value) -> Sample {
        Sample {
            topic: topic.into(),
            message,
        }
    }

    #[test]
    fn the_rate_is_cycles_over_run_time_and_a_gap_counts_as_lost() {
        let mut view = MonitorView::new("cartpole".into(), None);
        for cycle in (0..200).filter(|c| !(50..53).contains(c)) {
            let t = cycle as f64 * 0.005;
            let period = if cycle == 100 { 5_300_000 } else { 5_000_000 };
            view.add(&sample(
                "/timing",
                json!({"t": t, "cycle": cycle, "period_ns": period, "overrun": false}),
            ));
        }
        view.add(&sample(
            "/estimate",
            json!({"t": 1.0, "cart_position": 0.1, "pole_angle": -0.02}),
        ));
        view.add(&sample(
            "/command",
            json!({"t": 1.0, "requested_belt": 0.5, "applied_belt": 0.4, "enabled": true}),
        ));
        view.add(&sample(
            "/safety",
            json!({"t": 0.0, "cycle": 0, "tripped": false, "reason": ""}),
        ));
        let s = view.snapshot();
        assert_eq!(s.cycle, Some(199));
        assert_eq!(s.lost, 3);
        assert_eq!(s.timing_messages, 197);
        assert!((s.rate_hz.expect("rate") - 200.0).abs() < 1e-6, "{s:?}");
        assert!(
            (s.period_error_us.expect("error") - 300.0).abs() < 1e-6,
            "{s:?}"
        );
        assert_eq!(s.pitch, Some(("pole_angle".into(), -0.02)));
        assert_eq!(s.commands, vec![("belt".to_string(), 0.4)]);
        assert_eq!(
            (s.enabled, s.tripped, s.safety_known),
            (Some(true), None, true)
        );
    }

    #[test]
    fn a_decimated_stream_counts_only_missing_grid_cycles_as_lost() {
        let mut view = MonitorView::new("bbot".into(), None).with_stride(10);
        // Every 10th cycle, 40 missing, and 437 off the grid (a safety change).
        for cycle in [0u64, 10, 20, 30, 50, 60, 430, 437, 440] {
            let t = cycle as f64 * 0.001;
            view.add(&sample(
                "/timing",
                json!({"t": t, "cycle": cycle, "period_ns": 1_000_000, "overrun": false}),
            ));
        }
        let s = view.snapshot();
        // 40, and 70 to 420 (36 cycles).
        assert_eq!(s.lost, 1 + 36);
        assert_eq!(s.timing_messages, 9);
        assert_eq!(s.cycle, Some(440));
    }
}
