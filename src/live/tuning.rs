//! The loop's side of live tuning: what a run offers ([`Tunables`]), the changes the server
//! hands it ([`Change`]), and [`LiveTuned`], the controller wrapper that applies them before a
//! cycle (never during one) and logs each on `/parameters`.

use crate::log::{NoteSender, ParameterNote};
use crate::runner::{CycleOutput, LoopController};
use upright_core::SensorFrame;

/// Re-designs the regulator's gain for the weights `(q, r)` (the config's `lqr.q_diag` and
/// `lqr.r_diag`): the gain per actuator, row-major (one row per actuator). Runs on the live
/// server's thread, never the loop's.
pub type Designer = Box<dyn FnMut(&[f64], &[f64]) -> Result<Vec<f64>, String> + Send>;

/// What a run lets a live client tune.
#[derive(Default)]
pub struct Tunables {
    /// The LQR weights the gain was designed with, and how to re-design it (no weights are
    /// offered without a designer).
    pub lqr: Option<(Vec<f64>, Vec<f64>, Designer)>,
    /// The tilt cutoff (`safety.tilt_limit`), if the run has one.
    pub tilt_limit: Option<f64>,
    /// Each actuator's name and command bound (`actuators.NAME.limit`).
    pub actuator_limits: Vec<(String, f64)>,
}

/// One change for the loop.
#[derive(Clone, Debug, PartialEq)]
pub enum Update {
    /// The re-designed gain, per actuator, row-major.
    Gain(Vec<f64>),
    /// A new tilt cutoff (rad).
    Tilt(f64),
    /// A new command bound of an actuator.
    Limit(usize, f64),
    /// The stop latch: trip the safety layer and end the run.
    Stop,
}

/// What one accepted request changes, applied at once before one cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct Change {
    /// The changes.
    pub updates: Vec<Update>,
    /// `(name, value, previous)` of each parameter set.
    pub values: Vec<(String, f64, f64)>,
    /// Who asked (the client's address).
    pub source: String,
}

/// The loop's end of the server's changes, and the values the run starts with.
pub struct Inbox {
    pub(crate) changes: rtrb::Consumer<Change>,
    /// Every parameter's starting value, logged at the first cycle.
    pub(crate) initial: Vec<(String, f64)>,
}

/// What a controller lets the live view change; the defaults change nothing.
pub trait TuneTarget {
    /// The regulator's gain per actuator, row-major, if it has one that can be replaced.
    fn gain(&self) -> Option<Vec<f64>> {
        None
    }
    /// Replaces the gain (row-major); `false` if it cannot.
    fn set_gain(&mut self, _gain: &[f64]) -> bool {
        false
    }
    /// Changes the tilt cutoff or actuator `Some(i)`'s command bound; `false` if it cannot.
    fn set_limit(&mut self, _actuator: Option<usize>, _limit: f64) -> bool {
        false
    }
    /// Trips the safety layer (the stop latch).
    fn estop(&mut self) {}
}

/// The loop's side of the changes: takes what the server sent, applies it to a
/// [`TuneTarget`] before a cycle, and logs each on `/parameters`. [`LiveTuned`] runs it for a
/// controller; the hardware node runs it for its safety layer.
pub struct Tuner {
    inbox: Inbox,
    notes: Option<NoteSender>,
    cycle: u64,
    stopped_at: Option<u64>,
}

impl Tuner {
    /// Takes changes from `inbox` and logs them to `notes`.
    pub fn new(inbox: Inbox, notes: Option<NoteSender>) -> Self {
        Self {
            inbox,
            notes,
            cycle: 0,
            stopped_at: None,
        }
    }

    /// The cycle at which the stop latch was applied, if it was.
    pub fn stopped_at(&self) -> Option<u64> {
        self.stopped_at
    }

    fn note<T: TuneTarget>(
        &mut self,
        target: &T,
        t_ns: u64,
        (name, value, previous): (String, f64, f64),
        source: &str,
    ) {
        let gain = target.gain().unwrap_or_default();
        if let Some(notes) = self.notes.as_mut() {
            let _ = notes.send(ParameterNote {
                cycle: self.cycle,
                t_ns,
                name,
                value,
                previous,
                source: source.to_string(),
                gain,
            });
        }
    }

    /// Applies to `target` what the server sent since the last cycle (the starting values are
    /// logged at the first), then counts the cycle; `t_ns` is the cycle's sensor time.
    pub fn before_cycle<T: TuneTarget>(&mut self, target: &mut T, t_ns: u64) {
        if self.cycle == 0 {
            for (name, value) in std::mem::take(&mut self.inbox.initial) {
                self.note(target, t_ns, (name, value, value), "config");
            }
        }
        while let Ok(change) = self.inbox.changes.pop() {
            for update in &change.updates {
                match update {
                    Update::Gain(g) => drop(target.set_gain(g)),
                    Update::Tilt(l) => drop(target.set_limit(None, *l)),
                    Update::Limit(i, l) => drop(target.set_limit(Some(*i), *l)),
                    Update::Stop => {
                        target.estop();
                        self.stopped_at.get_or_insert(self.cycle);
                    }
                }
            }
            for value in change.values {
                self.note(target, t_ns, value, &change.source);
            }
        }
        self.cycle += 1;
    }
}

/// A controller run with live tuning: before each cycle it takes the server's changes, applies
/// them and logs them; once the stop latch is set the run ends before the next cycle.
pub struct LiveTuned<'c, C> {
    inner: &'c mut C,
    tuner: Tuner,
}

impl<'c, C: TuneTarget> LiveTuned<'c, C> {
    /// Wraps `inner`, taking changes from `inbox` and logging them to `notes`.
    pub fn new(inner: &'c mut C, inbox: Inbox, notes: Option<NoteSender>) -> Self {
        Self {
            inner,
            tuner: Tuner::new(inbox, notes),
        }
    }

    /// The cycle at which the stop latch was applied, if it was.
    pub fn stopped_at(&self) -> Option<u64> {
        self.tuner.stopped_at()
    }
}

impl<C, const NY: usize, const NU: usize> LoopController<NY, NU> for LiveTuned<'_, C>
where
    C: LoopController<NY, NU> + TuneTarget,
{
    fn cycle(&mut self, sensors: &SensorFrame<NY>) -> Result<CycleOutput<NU>, String> {
        self.tuner.before_cycle(&mut *self.inner, sensors.stamp_ns);
        self.inner.cycle(sensors)
    }

    fn stop_requested(&self) -> bool {
        self.tuner.stopped_at().is_some()
    }
}
