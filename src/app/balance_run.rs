//! The one loop every in-process balancing run goes through, whatever the robot and backend:
//! the runner at the run's pace, the progress bar, the MCAP log, and the statistics of the
//! config's tilt channel (`safety.tilt_channel`) with the config's push and a one-second tail.

use super::error::AppError;
use super::progress::RunProgress;
use super::settings::{LoadedRobot, RunSettings};
use crate::config::RobotConfig;
use crate::live::{attach_live_tuned, Designer, LiveSummary, LiveTuned};
use crate::live::{Tunables, TuneTarget};
use crate::log::{LogHandle, LogSummary};
use crate::robot::BalanceStats;
use crate::runner::{run_loop, LoopController, RunOptions, RunOutcome};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use upright_core::Hardware;

/// What the loop of a balancing run did.
#[derive(Clone, Debug, PartialEq)]
pub struct BalanceRunOutcome {
    /// The runner's outcome: timing, safety events, whether it was stopped.
    pub outcome: RunOutcome,
    /// Statistics of the tilt channel.
    pub balance: BalanceStats,
    /// The finished log.
    pub log: LogSummary,
    /// What the live view did (`--live`).
    pub live: Option<LiveSummary>,
}

/// Runs `hardware` with `controller` for `robot` and `settings` until done or `stop` is raised,
/// logging to `log` (finished here, also when the loop fails). A live view offers the safety
/// limits and the stop latch as parameters.
pub fn run_balancing<H, C, const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    settings: &RunSettings,
    hardware: &mut H,
    controller: &mut C,
    log: LogHandle,
    stop: &AtomicBool,
) -> Result<BalanceRunOutcome, AppError>
where
    H: Hardware<NY, NU>,
    H::Error: std::fmt::Display,
    C: LoopController<NY, NU> + TuneTarget,
{
    run_balancing_tuned(robot, settings, hardware, controller, log, stop, None)
}

/// [`run_balancing`] with the LQR weights offered too, `designer` re-designing the gain.
pub fn run_balancing_tuned<H, C, const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    settings: &RunSettings,
    hardware: &mut H,
    controller: &mut C,
    mut log: LogHandle,
    stop: &AtomicBool,
    designer: Option<Designer>,
) -> Result<BalanceRunOutcome, AppError>
where
    H: Hardware<NY, NU>,
    H::Error: std::fmt::Display,
    C: LoopController<NY, NU> + TuneTarget,
{
    let tilt = tilt_index(robot)?;
    let options = RunOptions {
        pace: robot.pace(settings.pace),
        period: robot.period(),
        cycles: robot.cycles(),
        realtime: settings.realtime,
    };
    let (push, tail_start) = scenario_cycles(&robot.config, options.cycles);
    let counter = Arc::new(AtomicU64::new(0));
    let progress = RunProgress::watch(robot.config.name.clone(), options.cycles, counter.clone());
    let mut balance = BalanceStats::default();
    let running = controller.gain();
    let tunables = Tunables::of(&robot.config, designer, running.as_deref());
    let live_options = settings.live.map(|o| o.for_robot(&robot.config));
    let live = attach_live_tuned(
        live_options.as_ref(),
        &mut log,
        stop,
        "upright run",
        Some(tunables),
    )?;
    let (server, inbox) = live.unzip();
    let notes = log.take_notes();
    let mut observe = |cycle,
                       _: &mut H,
                       sensors: &upright_core::SensorFrame<NY>,
                       _: &upright_core::CommandFrame<NU>| {
        balance.add(cycle, sensors.values[tilt], push, tail_start);
        counter.fetch_add(1, Ordering::Relaxed);
    };
    let (outcome, stopped_at) = match inbox {
        Some(inbox) => {
            let mut tuned = LiveTuned::new(controller, inbox, notes);
            let log = Some(&mut log);
            let outcome = run_loop(hardware, &mut tuned, &options, stop, log, &mut observe);
            (outcome, tuned.stopped_at())
        }
        None => {
            let log = Some(&mut log);
            let outcome = run_loop(hardware, controller, &options, stop, log, &mut observe);
            (outcome, None)
        }
    };
    progress.finish();
    let log = log.finish()?;
    let live = server.map(|s| LiveSummary {
        stop_latched: stopped_at,
        ..s.finish()
    });
    let outcome = outcome.map_err(|e| AppError::Run(e.to_string()))?;
    Ok(BalanceRunOutcome {
        outcome,
        balance,
        log,
        live,
    })
}

/// The cycle of the config's push (if any) and the first cycle of the last second.
fn scenario_cycles(config: &RobotConfig, cycles: u64) -> (Option<u64>, u64) {
    let rate = *config.loop_.rate_hz.get_ref();
    let push = config.sim.push_at_s.map(|t| (t * rate).round() as u64);
    (push, cycles.saturating_sub(rate as u64))
}

/// The sensor index of the config's `safety.tilt_channel`.
pub fn tilt_index(robot: &LoadedRobot) -> Result<usize, AppError> {
    let config = &robot.config;
    let unsupported = |message: String| AppError::Unsupported {
        path: robot.path.clone(),
        message,
    };
    let name = config.safety.tilt_channel.as_ref().ok_or_else(|| {
        unsupported("safety.tilt_channel: missing; a balancing run measures that sensor".into())
    })?;
    config
        .sensors
        .iter()
        .position(|s| &s.name == name)
        .ok_or_else(|| unsupported(format!("safety.tilt_channel: no sensor is named `{name}`")))
}
