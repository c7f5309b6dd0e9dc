//! The loop itself.

use super::cycle::{cycle_record, run_cycle, CycleError, CycleTiming};
use super::loop_controller::LoopController;
use super::pacer::{Pace, Pacer};
use super::realtime::{self, RealtimeOptions, RealtimeReport};
use super::stats::{Percentiles, TimingStats};
use crate::log::LogHandle;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use upright_core::{CommandFrame, Hardware, SensorFrame};

/// How to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunOptions {
    /// Real time or lockstep.
    pub pace: Pace,
    /// Nominal control period (lockstep: the sim time per cycle; real time: 1 / rate).
    pub period: Duration,
    /// How many cycles (the run also stops when the stop flag is raised).
    pub cycles: u64,
    /// Real-time priority and pinning.
    pub realtime: RealtimeOptions,
}

/// Why a run ended early.
#[derive(Debug, thiserror::Error)]
pub enum RunError<E: std::fmt::Debug + std::fmt::Display> {
    /// The hardware failed to read or write; the safe command was sent if possible.
    #[error("hardware error at cycle {cycle}: {error}")]
    Hardware {
        /// The cycle.
        cycle: u64,
        /// The backend's error.
        error: E,
    },
    /// The controller faulted.
    #[error("controller fault at cycle {cycle}: {message}")]
    Controller {
        /// The cycle.
        cycle: u64,
        /// What it said.
        message: String,
    },
}

/// What a run did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutcome {
    /// Timing.
    pub timing: TimingStats,
    /// Whether the stop flag ended the run.
    pub stopped: bool,
    /// What the OS granted.
    pub realtime: RealtimeReport,
    /// Cycles whose safety layer was tripped.
    pub tripped_cycles: u64,
    /// Measurements the estimator rejected.
    pub rejected: u64,
    /// Measurements outside the gate the estimator used anyway (re-admitted after a run of
    /// rejections or a jump on several channels).
    pub readmitted: u64,
    /// The optimizing controller's solves (`None` for a fixed gain).
    pub solver: Option<SolverTally>,
}

/// A run's solves of an optimizing controller, for its summary.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SolverTally {
    /// Cycles that fell back (the solve failed or did not converge).
    pub fallbacks: u64,
    /// The most iterations of any cycle's solve.
    pub max_iterations: u32,
}

impl SolverTally {
    /// Adds one cycle's solve.
    fn add(&mut self, s: &crate::log::SolverSample) {
        self.fallbacks += u64::from(s.fallback);
        self.max_iterations = self.max_iterations.max(s.iterations);
    }
}

/// Runs `controller` against `hardware`, logging every cycle to `log` when given. `observe` sees
/// every cycle after its command was written, with the hardware (e.g. to push a simulated robot).
pub fn run_loop<H, C, const NY: usize, const NU: usize>(
    hardware: &mut H,
    controller: &mut C,
    options: &RunOptions,
    stop: &AtomicBool,
    mut log: Option<&mut LogHandle>,
    mut observe: impl FnMut(u64, &mut H, &SensorFrame<NY>, &CommandFrame<NU>),
) -> Result<RunOutcome, RunError<H::Error>>
where
    H: Hardware<NY, NU>,
    H::Error: std::fmt::Display,
    C: LoopController<NY, NU>,
{
    let (granted, _hold) = realtime::apply(options.realtime);
    let mut pacer = Pacer::new(options.period);
    let mut sensors = SensorFrame::<NY>::default();
    let capacity = usize::try_from(options.cycles)
        .unwrap_or(usize::MAX)
        .min(10_000_000);
    let mut compute = Vec::with_capacity(capacity);
    let mut period_error = Vec::with_capacity(capacity);
    let mut stats = TimingStats::default();
    let (mut tripped_cycles, mut rejected, mut readmitted) = (0u64, 0u64, 0u64);
    let mut solver: Option<SolverTally> = None;
    let wall = Instant::now();
    let mut last_start = Instant::now();
    let mut stopped = false;
    for cycle in 0..options.cycles {
        if stop.load(Ordering::Relaxed) || controller.stop_requested() {
            stopped = true;
            break;
        }
        let (start, period, deadline) = match options.pace {
            Pace::RealTime { .. } => {
                let deadline = pacer.deadline();
                let tick = pacer.wait();
                stats.skipped += tick.skipped;
                if cycle > 0 {
                    period_error.push(abs_diff_ns(tick.period, options.period));
                }
                (tick.start, tick.period, Some(deadline))
            }
            Pace::Lockstep => {
                let now = Instant::now();
                let p = now - last_start;
                last_start = now;
                (now, p, None)
            }
        };
        let out = match run_cycle(hardware, &mut sensors, |s| controller.cycle(s)) {
            Ok(out) => out,
            Err(CycleError::Hardware(error)) => return Err(RunError::Hardware { cycle, error }),
            Err(CycleError::Decide(message)) => {
                return Err(RunError::Controller { cycle, message })
            }
        };
        let end = Instant::now();
        let compute_ns = duration_ns(end - start);
        compute.push(compute_ns);
        let overrun = deadline.is_some_and(|d| end > d);
        stats.overruns += u64::from(overrun);
        tripped_cycles += u64::from(out.trip.is_some());
        rejected += u64::from(out.rejected);
        readmitted += u64::from(out.readmitted);
        if let Some(s) = &out.solver {
            solver.get_or_insert_with(SolverTally::default).add(s);
        }
        observe(cycle, hardware, &sensors, &out.command);
        if let Some(log) = log.as_deref_mut() {
            let timing = CycleTiming {
                period_ns: duration_ns(period),
                compute_ns,
                overrun,
            };
            log.push(cycle_record(cycle, &sensors, &out, timing));
        }
        stats.cycles += 1;
    }
    let _ = hardware.write(&CommandFrame::SAFE);
    stats.wall_s = wall.elapsed().as_secs_f64();
    stats.compute_us = Percentiles::of_ns(&compute);
    stats.period_error_us = Percentiles::of_ns(&period_error);
    Ok(RunOutcome {
        timing: stats,
        stopped,
        realtime: granted,
        tripped_cycles,
        rejected,
        readmitted,
        solver,
    })
}

fn duration_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

fn abs_diff_ns(a: Duration, b: Duration) -> u64 {
    duration_ns(a.abs_diff(b))
}
