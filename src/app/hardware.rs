//! The hardware node of a two-process run: owns the simulated robot (the simulation of its
//! files: Bbot, Doggo, or a robot that is files only), runs the safety layer last,
//! logs every cycle, and serves states to the controller node over iceoryx2.

use super::error::AppError;
use super::file_robot_run::refuse_what_check_fails;
use super::progress::RunProgress;
use super::robot_size::with_robot_size;
use super::run_log::start_run_log;
use super::settings::{LoadedRobot, RunSettings};
use crate::log::{LogHandle, LogSummary};
use crate::robot::{safety_limits, BalanceStats, RunWatch, Watched};
use crate::runner::{realtime, RealtimeReport};
use crate::transport::{run_hardware_node_tuned, HardwareNodeOptions, HardwareNodeOutcome};
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use upright_core::{Hardware, Safety};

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
    /// `--transport zenoh`: its endpoints and telemetry; `None` for shared memory.
    pub zenoh: Option<super::zenoh_nodes::ZenohHardwareSettings>,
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
    /// What the live view did (`--live`).
    pub live: Option<crate::live::LiveSummary>,
    /// Real-time priority, pinning and idle CPUs as granted for the node's loop.
    pub realtime: RealtimeReport,
    /// What the Zenoh telemetry did (`--transport zenoh` with telemetry on).
    pub telemetry: Option<crate::transport::zenoh_link::TelemetrySummary>,
}

/// Runs the hardware node of `settings.session` for `robot` (Bbot, Doggo, or a robot that is
/// files only: the simulation of its files).
pub fn run_hardware(
    robot: &LoadedRobot,
    settings: &HardwareSettings,
    stop: &AtomicBool,
) -> Result<HardwareSummary, AppError> {
    refuse_hardware_backends(robot, &settings.run.backend)?;
    with_robot_size!(robot, run_file_robot_hardware(robot, settings, stop))
}

/// The node owns the simulation of the files only: a `--backend` of real (or emulated) hardware
/// is refused rather than quietly simulated.
fn refuse_hardware_backends(
    robot: &LoadedRobot,
    backend: &super::settings::Backend,
) -> Result<(), AppError> {
    let name = match backend {
        super::settings::Backend::Sim => return Ok(()),
        super::settings::Backend::Dynamixel { .. } => "dynamixel",
        super::settings::Backend::Odrive { .. } => "odrive",
    };
    Err(AppError::Unsupported {
        path: robot.path.clone(),
        message: format!(
            "upright node hardware runs the simulation of the robot's files only (--backend \
             sim), not --backend {name}: run the robot's own hardware with `upright run \
             --backend {name}` in one process"
        ),
    })
}

/// The index of the config's tilt channel among its sensors (0 when it names none).
fn tilt_sensor(config: &crate::config::RobotConfig) -> usize {
    config
        .sensors
        .iter()
        .position(|s| Some(&s.name) == config.safety.tilt_channel.as_ref())
        .unwrap_or(0)
}

/// The hardware node of a robot simulated from its files (Bbot, Doggo, or one that is files only):
/// its simulation, the safety layer from its file, and a log named after its states.
fn run_file_robot_hardware<const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    settings: &HardwareSettings,
    stop: &AtomicBool,
) -> Result<HardwareSummary, AppError> {
    refuse_what_check_fails(robot)?;
    let config = &robot.config;
    let sim = crate::robot::setup_stop::robot_sim(config)?;
    let effects = crate::robot::effects_log::records_json(sim.records());
    let mut bot = Watched::new(sim, config, tilt_sensor(config), robot.cycles());
    let mut safety = Safety::new(safety_limits::<NY, NU>(config))
        .map_err(|e| AppError::Build(crate::robot::BuildError::Limits(e)))?;
    let states: Vec<&str> = config.states.iter().map(|s| s.name.as_str()).collect();
    let (log, _) = start_run_log(robot, &states, &effects, &settings.run.log_dir)?;
    run_node(robot, settings, stop, &mut bot, &mut safety, log)
}

/// The node's loop over `bot` with `safety` last, logging to `log` (finished here), with the
/// progress bar on `bot`'s counter; the summary with `bot`'s tilt statistics.
fn run_node<H, const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    settings: &HardwareSettings,
    stop: &AtomicBool,
    bot: &mut H,
    safety: &mut Safety<NY, NU>,
    mut log: LogHandle,
) -> Result<HardwareSummary, AppError>
where
    H: Hardware<NY, NU> + RunWatch,
    H::Error: std::fmt::Display,
{
    let options = HardwareNodeOptions {
        pace: robot.pace(settings.run.pace),
        period: robot.period(),
        cycles: robot.cycles(),
        connect_timeout: settings.connect_timeout,
        lockstep_command_timeout: settings.command_timeout,
        stop_after_trip: Some((settings.linger_after_trip.as_secs_f64() * robot.rate_hz()) as u64),
    };
    // The safety limits and the stop latch are the hardware node's (the gain is the
    // controller node's): tuned here, between cycles.
    let live_options = settings.run.live.map(|o| o.for_robot(&robot.config));
    let live = crate::live::attach_live_tuned(
        live_options.as_ref(),
        &mut log,
        stop,
        "upright node hardware",
        Some(crate::live::Tunables::of(&robot.config, None, None)),
    )?;
    let (live, inbox) = live.unzip();
    let mut tuner = inbox.map(|inbox| crate::live::Tuner::new(inbox, log.take_notes()));
    let mut tune = |t_ns: u64, safety: &mut Safety<NY, NU>| {
        tuner.as_mut().is_some_and(|t| {
            t.before_cycle(safety, t_ns);
            t.stopped_at().is_some()
        })
    };
    // On this thread, which runs the node's loop; held until the loop is done.
    let (realtime, _hold) = realtime::apply(settings.run.realtime);
    let progress = RunProgress::watch(robot.config.name.clone(), options.cycles, bot.counter());
    let outcome = match &settings.zenoh {
        None => run_hardware_node_tuned(
            bot,
            safety,
            &settings.session,
            &options,
            stop,
            Some(&mut log),
            Some(&mut tune),
        )
        .map(|o| (o, None))
        .map_err(|e| AppError::HardwareNode(e.to_string())),
        Some(z) => super::zenoh_nodes::run_zenoh_hardware(
            bot,
            safety,
            &robot.config.name,
            &settings.session,
            z,
            &options,
            stop,
            &mut log,
            Some(&mut tune),
        ),
    };
    progress.finish();
    let log = log.finish()?;
    let stop_latched = tuner.as_ref().and_then(crate::live::Tuner::stopped_at);
    let live = live.map(|s| crate::live::LiveSummary {
        stop_latched,
        ..s.finish()
    });
    let (outcome, telemetry) = outcome?;
    Ok(HardwareSummary {
        outcome,
        balance: bot.stats(),
        log,
        live,
        realtime,
        telemetry,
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
            "log: {} ({} cycles, {} dropped, {})",
            self.log.path.display(),
            self.log.records,
            self.log.dropped,
            self.log.size_text()
        )?;
        if let Some(t) = &self.telemetry {
            write!(f, "\ntelemetry: {t}")?;
        }
        match &self.live {
            Some(live) => write!(f, "\nlive: {live}"),
            None => Ok(()),
        }
    }
}
