//! `upright check`: the bring-up report a team reads before a robot's first run. From the
//! robot's model, sensors, actuators and buses it says whether the loop can work as
//! configured: every unstable mode reachable by an actuator and seen by a sensor, the LQR's
//! closed loop, the cycle time the declared bus allows against the loop rate, and what the
//! LQR asks of each actuator for the configured tilt and push against its limit.
//!
//! The analysis here works on plain data ([`CheckInput`]); where the model and the post-push
//! state come from (the robot's simulation) is the caller's business.

mod bus_budget;
mod effort;
mod finding;
mod modes;
mod report;

pub use bus_budget::{bus_findings, DynamixelBus};
pub use effort::{effort_findings, ActuatorLimit, Disturbance};
pub use finding::{Finding, Severity};
pub use modes::{model_findings, ModelSummary};
pub use report::CheckReport;

use nalgebra::DMatrix;

/// Everything the check needs to know about a robot.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckInput {
    /// The robot's name.
    pub name: String,
    /// Loop rate (Hz).
    pub rate_hz: f64,
    /// Model state names, in state order.
    pub states: Vec<String>,
    /// Model inputs' names, in input order.
    pub inputs: Vec<String>,
    /// Discrete state matrix at the loop rate.
    pub ad: DMatrix<f64>,
    /// Discrete input matrix at the loop rate.
    pub bd: DMatrix<f64>,
    /// LQR state weights (diagonal).
    pub q_diag: Vec<f64>,
    /// LQR input weights (diagonal).
    pub r_diag: Vec<f64>,
    /// Each sensor: its name and the state it measures (`None`: logged only).
    pub sensors: Vec<(String, Option<usize>)>,
    /// Each actuator, with the model input it realizes and its limit.
    pub actuators: Vec<ActuatorLimit>,
    /// The disturbances to size the actuators for (a tilt, a push).
    pub disturbances: Vec<Disturbance>,
    /// The Dynamixel bus, when the robot has one.
    pub dynamixel: Option<DynamixelBus>,
    /// Buses the check cannot time, with why (e.g. ODrive boards over USB).
    pub untimed_buses: Vec<String>,
    /// Whether the run is on the hardware (a bus too slow for the loop fails it) or on the
    /// simulation (the bus is reported, as a warning).
    pub on_hardware: bool,
}

/// Runs every check on `input`.
pub fn check(input: &CheckInput) -> CheckReport {
    let (summary, mut findings) = model_findings(input);
    if let Some(k) = &summary.gain {
        findings.extend(effort_findings(input, k));
    }
    findings.extend(bus_findings(input));
    CheckReport {
        name: input.name.clone(),
        rate_hz: input.rate_hz,
        summary,
        findings,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(a: [[f64; 2]; 2], b: [f64; 2], sensors: &[Option<usize>]) -> CheckInput {
        CheckInput {
            name: "toy".into(),
            rate_hz: 100.0,
            states: vec!["x".into(), "y".into()],
            inputs: vec!["u".into()],
            ad: DMatrix::from_row_slice(2, 2, &[a[0][0], a[0][1], a[1][0], a[1][1]]),
            bd: DMatrix::from_column_slice(2, 1, &b),
            q_diag: vec![1.0, 1.0],
            r_diag: vec![1.0],
            sensors: sensors
                .iter()
                .enumerate()
                .map(|(i, s)| (format!("s{i}"), *s))
                .collect(),
            actuators: vec![ActuatorLimit {
                name: "motor".into(),
                model_input: 0,
                scale: 2.0,
                limit: 10.0,
                unit: "A".into(),
            }],
            disturbances: vec![Disturbance {
                label: "a kick".into(),
                x0: vec![1.0, 0.0],
            }],
            dynamixel: None,
            untimed_buses: vec![],
            on_hardware: false,
        }
    }

    fn failed(report: &CheckReport, topic: &str) -> bool {
        report.failures().any(|f| f.topic == topic)
    }

    #[test]
    fn an_unstable_mode_the_input_cannot_reach_fails_and_is_named() {
        let report = check(&input([[1.1, 0.0], [0.0, 0.5]], [0.0, 1.0], &[Some(0)]));
        assert!(failed(&report, "controllability"), "{report}");
        assert!(failed(&report, "LQR"), "no design is possible: {report}");
        let text = report.to_string();
        assert!(text.contains("mostly `x`"), "{text}");
        assert!(text.contains("9.53 rad/s"), "ln(1.1)·100 Hz: {text}");
    }

    #[test]
    fn an_unstable_mode_no_sensor_sees_fails_and_a_seen_one_passes() {
        let blind = check(&input([[1.1, 0.0], [0.0, 0.5]], [1.0, 0.0], &[Some(1)]));
        assert!(failed(&blind, "observability"), "{blind}");
        assert!(!failed(&blind, "controllability"), "{blind}");
        let seeing = check(&input([[1.1, 0.0], [0.0, 0.5]], [1.0, 0.0], &[Some(0)]));
        assert!(seeing.can_run(), "{seeing}");
    }

    #[test]
    fn the_peak_command_is_the_gain_times_the_kick_in_actuator_units() {
        // Decoupled scalar loop on x: the first command −k·x0 is the largest, since the closed
        // loop decays monotonically; in actuator units it is scaled by 2.
        let i = input([[1.1, 0.0], [0.0, 0.5]], [1.0, 0.0], &[Some(0)]);
        let report = check(&i);
        let k = report
            .summary
            .gain
            .as_ref()
            .map(|k| k[(0, 0)])
            .unwrap_or(f64::NAN);
        let expected = format!("{:.3} A", 2.0 * k);
        assert!(
            report.to_string().contains(&expected),
            "{expected}: {report}"
        );
        let mut small = i;
        small.actuators[0].limit = k; // half of what the kick asks
        let report = check(&small);
        assert!(report.to_string().contains("2.0× its"), "{report}");
        assert!(report.can_run(), "saturation is a warning: {report}");
    }
}
