//! The fixed-size record the loop logs every cycle: copied into the queue, no allocation.

use upright_core::TripReason;

/// Most sensor channels or states a record carries.
pub const MAX_CHANNELS: usize = 16;
/// Most actuators a record carries.
pub const MAX_ACTUATORS: usize = 8;

/// Everything about one cycle. Unused tail entries are zero; the [`super::LogLayout`] says how
/// many are meaningful.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycleRecord {
    /// Cycle number from 0.
    pub cycle: u64,
    /// Time of the cycle's sensor sample, ns (sim time or monotonic clock).
    pub t_ns: u64,
    /// Sensor values.
    pub sensors: [f64; MAX_CHANNELS],
    /// Whether each sensor value was fresh.
    pub fresh: [bool; MAX_CHANNELS],
    /// State estimate.
    pub estimate: [f64; MAX_CHANNELS],
    /// Command before safety, actuator units.
    pub requested: [f64; MAX_ACTUATORS],
    /// Command after safety, as sent.
    pub applied: [f64; MAX_ACTUATORS],
    /// Whether the actuators were enabled.
    pub enabled: bool,
    /// Measured period since the previous cycle, ns.
    pub period_ns: u64,
    /// Time spent computing this cycle, ns.
    pub compute_ns: u64,
    /// Whether this cycle finished after its deadline.
    pub overrun: bool,
    /// The safety layer's latched trip, if any.
    pub trip: Option<TripReason>,
    /// Measurements the estimator's gate rejected this cycle.
    pub rejected: u32,
    /// Measurements outside the gate the estimator used anyway this cycle (re-admitted).
    pub readmitted: u32,
    /// The optimizing controller's solve this cycle (`None` for a fixed gain: no `/solver`).
    pub solver: Option<SolverSample>,
}

/// One cycle's solve of an optimizing controller (the MPC), as `/solver` logs it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolverSample {
    /// Iterations the solver ran.
    pub iterations: u32,
    /// Its final primal residual.
    pub primal_residual: f64,
    /// Its final dual residual.
    pub dual_residual: f64,
    /// Whether the cycle used the fallback controller (the solve failed or did not converge).
    pub fallback: bool,
}

impl Default for CycleRecord {
    fn default() -> Self {
        Self {
            cycle: 0,
            t_ns: 0,
            sensors: [0.0; MAX_CHANNELS],
            fresh: [false; MAX_CHANNELS],
            estimate: [0.0; MAX_CHANNELS],
            requested: [0.0; MAX_ACTUATORS],
            applied: [0.0; MAX_ACTUATORS],
            enabled: false,
            period_ns: 0,
            compute_ns: 0,
            overrun: false,
            trip: None,
            rejected: 0,
            readmitted: 0,
            solver: None,
        }
    }
}

/// Copies `src` into the front of `dst` (extra entries of either are ignored).
pub fn fill<T: Copy>(dst: &mut [T], src: &[T]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s;
    }
}

/// A short stable name for a trip reason, for logs and summaries.
pub(crate) fn trip_name(trip: &TripReason) -> String {
    match trip {
        TripReason::EStop => "estop".into(),
        TripReason::NonFiniteSensor { channel } => format!("non_finite_sensor[{channel}]"),
        TripReason::NonFiniteCommand { actuator } => format!("non_finite_command[{actuator}]"),
        TripReason::SensorOutOfWindow { channel, value } => {
            format!("sensor_out_of_window[{channel}]={value}")
        }
        TripReason::Tilt { angle } => format!("tilt={angle}"),
        TripReason::CommandTimeout { missed_cycles } => {
            format!("command_timeout: no command for {missed_cycles} cycles")
        }
        TripReason::Watchdog {
            channel,
            stale_cycles,
        } => format!("watchdog[{channel}] stale {stale_cycles} cycles"),
    }
}
