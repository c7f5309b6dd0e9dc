//! What an in-process run reports, whatever the robot and backend: the tilt statistics, whether
//! it recovered, the loop's timing, the safety events and the log; and how it reads.

use super::balance_run::BalanceRunOutcome;
use super::settings::{LoadedRobot, PaceKind, RunSettings};
use crate::log::LogSummary;
use crate::robot::BalanceStats;
use crate::runner::TimingStats;

/// What an in-process run reports.
#[derive(Clone, Debug, PartialEq)]
pub struct InprocSummary {
    /// The robot ("Bbot", "Doggo").
    pub robot: String,
    /// Statistics of the tilt channel (`safety.tilt_channel`).
    pub balance: BalanceStats,
    /// The tail settled and the safety layer never tripped.
    pub recovered: bool,
    /// Loop timing.
    pub timing: TimingStats,
    /// The pace the loop kept.
    pub pace: PaceKind,
    /// Whether SIGINT/SIGTERM (the stop flag) ended the run early.
    pub stopped: bool,
    /// Cycles the safety layer was tripped.
    pub tripped_cycles: u64,
    /// Estimator rejections.
    pub rejected: u64,
    /// Measurements outside the gate the estimator used anyway.
    pub readmitted: u64,
    /// The MPC's fallbacks and most iterations (`None` for the LQR).
    pub solver: Option<crate::runner::SolverTally>,
    /// The log.
    pub log: LogSummary,
    /// What the live view did (`--live`).
    pub live: Option<crate::live::LiveSummary>,
    /// Closed-loop spectral radius of the design.
    pub spectral_radius: f64,
    /// What ran the robot ("simulated", "on the Dynamixel bus at /dev/ttyUSB0").
    pub backend: String,
    /// Real-time priority and pinning as granted (warnings for what was refused).
    pub realtime: crate::runner::RealtimeReport,
}

impl InprocSummary {
    /// The summary of `run`, a run of `robot` with `settings` on `backend` (e.g. "simulated"),
    /// its controller's closed loop having spectral radius `spectral_radius`.
    pub fn new(
        robot: &LoadedRobot,
        settings: &RunSettings,
        run: BalanceRunOutcome,
        spectral_radius: f64,
        backend: String,
    ) -> Self {
        let BalanceRunOutcome {
            outcome,
            balance,
            log,
            live,
        } = run;
        Self {
            robot: robot.title(),
            balance,
            recovered: balance.settled() && outcome.tripped_cycles == 0 && !outcome.stopped,
            timing: outcome.timing,
            pace: settings.pace,
            stopped: outcome.stopped,
            tripped_cycles: outcome.tripped_cycles,
            rejected: outcome.rejected,
            readmitted: outcome.readmitted,
            solver: outcome.solver,
            log,
            live,
            spectral_radius,
            backend,
            realtime: outcome.realtime,
        }
    }
}

/// Why a run that ended by itself did not do its work (it exits non-zero).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RunFailure {
    /// The loop ran no cycle at all.
    #[error("the run did no cycle")]
    NoCycles,
    /// The safety layer was tripped on every cycle: the robot was never driven.
    #[error("the safety layer was tripped on all {cycles} cycles: the robot was never driven (see the safety events above and in the log)")]
    TrippedThroughout {
        /// Cycles run.
        cycles: u64,
    },
}

impl InprocSummary {
    /// `None` when the run did its work, or was stopped by a signal (which has its own exit
    /// status); otherwise why it did not.
    pub fn failure(&self) -> Option<RunFailure> {
        run_failure(self.timing.cycles, self.tripped_cycles, self.stopped)
    }
}

/// Whether a run of `cycles` cycles, `tripped` of them with the safety layer tripped, did no
/// work; a run `stopped` by a signal is not judged.
pub fn run_failure(cycles: u64, tripped: u64, stopped: bool) -> Option<RunFailure> {
    match (stopped, cycles) {
        (true, _) => None,
        (false, 0) => Some(RunFailure::NoCycles),
        (false, c) if tripped >= c => Some(RunFailure::TrippedThroughout { cycles: c }),
        _ => None,
    }
}

impl std::fmt::Display for InprocSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let t = &self.timing;
        // An MPC run plans on the same LQR: its gain is the plan when no constraint binds and
        // the fallback when a solve does not converge, so its spectral radius is still the one
        // to quote.
        let controller = match self.solver {
            Some(_) => "MPC on the LQR",
            None => "LQR",
        };
        writeln!(
            f,
            "{}, {}, {controller} (closed-loop spectral radius {:.5})",
            self.robot, self.backend, self.spectral_radius
        )?;
        writeln!(f, "{}", self.balance)?;
        writeln!(
            f,
            "  recovered            {}",
            if self.recovered { "yes" } else { "no" }
        )?;
        let pace = match self.pace {
            PaceKind::Lockstep => "lockstep".to_string(),
            PaceKind::Realtime => {
                format!("real time, {} overruns, {} skipped", t.overruns, t.skipped)
            }
        };
        writeln!(
            f,
            "  cycles               {} in {:.2} s wall ({:.0} cycles/s, {pace}){}",
            t.cycles,
            t.wall_s,
            t.cycles as f64 / t.wall_s.max(1e-9),
            match (
                self.stopped,
                self.live.as_ref().and_then(|l| l.stop_latched)
            ) {
                (true, Some(_)) => ", stopped by the live stop parameter",
                (true, None) => ", stopped by signal",
                (false, _) => "",
            }
        )?;
        writeln!(f, "  compute per cycle    {}", t.compute_us)?;
        if self.pace == PaceKind::Realtime {
            writeln!(f, "  period error         {}", t.period_error_us)?;
        }
        if self.pace == PaceKind::Realtime || self.realtime.any() {
            writeln!(f, "  real time            {}", self.realtime)?;
            for warning in &self.realtime.warnings {
                writeln!(f, "  warning              {warning}")?;
            }
        }
        writeln!(
            f,
            "  safety events        {} tripped cycles; {} estimator rejections, {} re-admitted",
            self.tripped_cycles, self.rejected, self.readmitted
        )?;
        if let Some(s) = &self.solver {
            writeln!(
                f,
                "  solver               {} fallbacks to the saturated LQR, at most {} iterations",
                s.fallbacks, s.max_iterations
            )?;
        }
        write!(
            f,
            "  log                  {} ({} cycles, {} dropped, {})",
            self.log.path.display(),
            self.log.records,
            self.log.dropped,
            self.log.size_text()
        )?;
        if let Some(live) = &self.live {
            write!(f, "\n  live                 {live}")?;
        }
        match self.log.warning() {
            Some(warning) => write!(f, "\n  warning              {warning}"),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{run_failure, RunFailure};

    #[test]
    fn a_run_did_its_work_unless_it_ran_nothing_or_was_tripped_throughout() {
        assert_eq!(run_failure(1000, 0, false), None);
        assert_eq!(run_failure(1000, 999, false), None);
        assert_eq!(
            run_failure(1000, 1000, false),
            Some(RunFailure::TrippedThroughout { cycles: 1000 })
        );
        assert_eq!(run_failure(0, 0, false), Some(RunFailure::NoCycles));
        // A signal has its own exit status (130), whatever the loop did.
        assert_eq!(run_failure(0, 0, true), None);
        assert_eq!(run_failure(5, 5, true), None);
    }
}
