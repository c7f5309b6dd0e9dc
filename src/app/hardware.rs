//! The hardware node of a two-process run: owns the simulated Bbot, runs the safety layer last,
//! logs every cycle, and serves states to the controller node over iceoryx2.

use super::bbot_setup::{bbot_safety, bbot_scenario, start_bbot_log};
use super::error::AppError;
use super::progress::RunProgress;
use super::settings::{LoadedRobot, RunSettings};
use crate::log::LogSummary;
use crate::robot::BalanceStats;
use crate::runner::{realtime, RealtimeReport};
use crate::transport::{run_hardware_node, HardwareNodeOptions, HardwareNodeOutcome};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// The hardware node's settings beyond the run's.
#[derive(Clone, Debug, PartialEq)]
pub struct HardwareSettings {
    /// Pace, duration, seed, log directory.
    pub run: RunSettings,
    /// The session both nodes share.
    pub session: String,
    /// How long to wait for the controller's hello.
    pub connect_timeout: Duration,
    /// Lockstep: how long (wall clock) to wait for each command before counting it missing.
    pub command_timeout: Duration,
    /// How long (of run time) to keep running after the watchdog tripped.
    pub linger_after_trip: Duration,
}

/// What the hardware node reports.
#[derive(Clone, Debug, PartialEq)]
pub struct HardwareSummary {
    /// The node's own outcome: cycles, controller, watchdog.
    pub outcome: HardwareNodeOutcome,
    /// Pitch statistics.
    pub balance: BalanceStats,
    /// The log.
    pub log: LogSummary,
    /// Real-time priority, pinning and idle CPUs as granted for the node's loop.
    pub realtime: RealtimeReport,
}

/// Runs the hardware node of `settings.session` for `robot`.
pub fn run_hardware(
    robot: &LoadedRobot,
    settings: &HardwareSettings,
    stop: &AtomicBool,
) -> Result<HardwareSummary, AppError> {
    let mut bot = bbot_scenario(robot)?;
    let mut safety = bbot_safety(robot)?;
    let (mut log, _) = start_bbot_log(robot, &bot, &settings.run.log_dir)?;
    let options = HardwareNodeOptions {
        pace: robot.pace(settings.run.pace),
        period: robot.period(),
        cycles: robot.cycles(),
        connect_timeout: settings.connect_timeout,
        lockstep_command_timeout: settings.command_timeout,
        stop_after_trip: Some((settings.linger_after_trip.as_secs_f64() * robot.rate_hz()) as u64),
    };
    // On this thread, which runs the node's loop; held until the loop is done.
    let (realtime, _hold) = realtime::apply(settings.run.realtime);
    let progress = RunProgress::watch(robot.config.name.clone(), options.cycles, bot.counter());
    let outcome = run_hardware_node(
        &mut bot,
        &mut safety,
        &settings.session,
        &options,
        stop,
        Some(&mut log),
    );
    progress.finish();
    let log = log.finish()?;
    let outcome = outcome.map_err(|e| AppError::HardwareNode(e.to_string()))?;
    Ok(HardwareSummary {
        outcome,
        balance: bot.stats(),
        log,
        realtime,
    })
}

impl std::fmt::Display for HardwareSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let o = &self.outcome;
        writeln!(
            f,
            "hardware node: {} cycles in {:.2} s wall ({:.0} cycles/s), controller {}, {} commands ignored, {} tripped cycles{}",
            o.cycles,
            o.wall_s,
            o.cycles as f64 / o.wall_s.max(1e-9),
            o.controller_id,
            o.ignored_commands,
            o.tripped_cycles,
            if o.stopped { ", stopped by signal" } else { "" }
        )?;
        writeln!(f, "{}", self.balance)?;
        if self.realtime.any() {
            writeln!(f, "real time: {}", self.realtime)?;
            for warning in &self.realtime.warnings {
                writeln!(f, "warning: {warning}")?;
            }
        }
        let last = o
            .last_command_cycle
            .map_or("none".to_string(), |c| c.to_string());
        match o.watchdog_trip_cycle {
            Some(trip) => writeln!(
                f,
                "watchdog: tripped at cycle {trip}, last command at cycle {last}"
            )?,
            None => writeln!(f, "watchdog: not tripped, last command at cycle {last}")?,
        }
        write!(
            f,
            "log: {} ({} cycles, {} dropped)",
            self.log.path.display(),
            self.log.records,
            self.log.dropped
        )
    }
}
