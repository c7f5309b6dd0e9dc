//! Command-line arguments of `upright run` and `upright node`.

use super::error::AppError;
use super::settings::{Backend, PaceKind, RunSettings};
use std::path::PathBuf;
use std::time::Duration;

/// How long `--backend odrive` waits for a board's reply in real time unless
/// `--reply-timeout-ms` says otherwise: the ODrive client's own default, 20 loop periods at
/// 200 Hz.
pub const DEFAULT_REPLY_TIMEOUT_MS: u64 = 100;
/// The same in lockstep, where nothing is timed: an emulated board steps its simulation on
/// each command, so a reply may come as late as the OS schedules the emulator on a loaded
/// machine without changing the run.
pub const LOCKSTEP_REPLY_TIMEOUT_MS: u64 = 2_000;

/// How the controller and the hardware talk.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum TransportKind {
    /// One process: the loop calls the controller and the hardware directly.
    #[default]
    Inproc,
    /// Two processes (`upright node hardware` and `upright node controller`) over iceoryx2
    /// shared memory.
    Shm,
    /// Two processes over Zenoh (TCP): the nodes can run on two hosts.
    Zenoh,
}

impl std::fmt::Display for TransportKind {
    /// The name as given to `--transport`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Inproc => "inproc",
            Self::Shm => "shm",
            Self::Zenoh => "zenoh",
        })
    }
}

/// The backend that runs the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum BackendKind {
    /// The simulation in the same process.
    #[default]
    Sim,
    /// The robot file's Dynamixel bus on `--port` (or the config's `backend.port`): real
    /// servos, or the emulated bus of `upright emulate --robot FILE` on its pseudo-terminal.
    Dynamixel,
    /// Doggo's two ODrive boards on `--port` (once per board, in board order; or the config's
    /// `backend.odrive.ports`) and its MoCap radio on `--mocap-port` (or
    /// `backend.odrive.mocap_port`), or its body IMU's Dynamixel bus on `--imu-port` (or
    /// `backend.port`, with `backend.imu_id`): the real boards, or the pseudo-terminals of
    /// `upright emulate odrive --physics doggo` or `upright emulate --robot FILE`.
    Odrive,
}

impl BackendKind {
    /// The name as given to `--backend`.
    fn name(self) -> &'static str {
        match self {
            Self::Sim => "sim",
            Self::Dynamixel => "dynamixel",
            Self::Odrive => "odrive",
        }
    }
}

/// What every run takes: the robot, pace, duration, seed and log directory.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct RunCommon {
    /// The robot config (e.g. robots/bbot.toml).
    #[arg(long, value_name = "FILE")]
    pub robot: PathBuf,
    /// The backend.
    #[arg(long, value_enum, default_value_t = BackendKind::Sim)]
    pub backend: BackendKind,
    /// Lockstep with the simulation (as fast as possible) or real time at the config's rate.
    #[arg(long, value_enum, default_value_t = PaceKind::Lockstep)]
    pub pace: PaceKind,
    /// Run length in seconds (sim time in lockstep) instead of the config's loop.duration_s.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Seed of the simulation instead of the config's sim.seed.
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Directory for the MCAP log (a new file per run).
    #[arg(long, value_name = "DIR", default_value = "runs")]
    pub log: PathBuf,
    /// Serial port of a hardware backend, instead of the config's: once for the Dynamixel bus
    /// (`backend.port`), once per ODrive board in board order (`backend.odrive.ports`).
    ///
    /// Example: --backend odrive --port /dev/pts/3 --port /dev/pts/4 --mocap-port /dev/pts/5
    #[arg(long, value_name = "PATH")]
    pub port: Vec<PathBuf>,
    /// Serial port of Doggo's MoCap radio (`--backend odrive`), instead of the config's
    /// `backend.odrive.mocap_port`.
    ///
    /// Example: --mocap-port /dev/pts/5
    #[arg(long, value_name = "PATH")]
    pub mocap_port: Option<PathBuf>,
    /// Serial port of the body IMU's Dynamixel bus (`--backend odrive` with a file that gives
    /// `backend.imu_id`), instead of the config's `backend.port`.
    ///
    /// Example: --imu-port /dev/pts/6
    #[arg(long, value_name = "PATH")]
    pub imu_port: Option<PathBuf>,
    /// Milliseconds to wait for an ODrive board's reply (`--backend odrive`) before that
    /// cycle's readings count as stale (default 100 in real time, 2000 in lockstep).
    ///
    /// Example: --reply-timeout-ms 500
    #[arg(long, value_name = "MS")]
    pub reply_timeout_ms: Option<u64>,
    /// Real-time priority, idle CPUs, pinning.
    #[command(flatten)]
    pub realtime: RealtimeArgs,
    /// The live view: `--live`, `--live-wait`, `--live-backlog`.
    #[command(flatten)]
    pub live: LiveArgs,
}

/// `--live [ADDR:PORT]` and its options.
#[derive(Clone, Debug, Default, PartialEq, Eq, clap::Args)]
pub struct LiveArgs {
    /// Serve every logged channel live over the Foxglove WebSocket protocol on ADDR:PORT
    /// (default 127.0.0.1:8765, this machine only; 0.0.0.0:8765 opens it to the network; port 0
    /// picks a free one). Clients may tune the run's parameters unless --live-read-only.
    ///
    /// Example: --live, --live 0.0.0.0:8765
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1,
          default_missing_value = crate::live::DEFAULT_LIVE_ADDR)]
    pub live: Option<String>,
    /// With --live: wait until N clients have subscribed before the loop starts.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub live_wait: usize,
    /// With --live: each client's queue, in cycles of messages; a client that falls further
    /// behind loses messages (counted in the summary), the loop never waits for it.
    #[arg(long, value_name = "CYCLES", default_value_t = crate::live::DEFAULT_LIVE_BACKLOG)]
    pub live_backlog: usize,
    /// With --live: clients watch only. Without it they may get and set the run's parameters
    /// (LQR weights, safety limits, the `stop` latch), applied between cycles and logged.
    #[arg(long)]
    pub live_read_only: bool,
}

impl LiveArgs {
    /// The live view these flags ask for (`None` without `--live`).
    pub fn options(&self) -> Result<Option<crate::live::LiveOptions>, AppError> {
        let Some(addr) = &self.live else {
            if self.live_wait > 0 {
                return Err(flag_error("live-wait", "needs --live"));
            }
            if self.live_read_only {
                return Err(flag_error("live-read-only", "needs --live"));
            }
            return Ok(None);
        };
        let addr = addr.parse().map_err(|e| {
            flag_error(
                "live",
                &format!("{addr}: {e}; expected ADDR:PORT such as 127.0.0.1:8765"),
            )
        })?;
        if self.live_backlog == 0 {
            return Err(flag_error("live-backlog", "0: expected at least 1 cycle"));
        }
        Ok(Some(crate::live::LiveOptions {
            addr,
            wait_clients: self.live_wait,
            backlog: self.live_backlog,
            read_only: self.live_read_only,
            solver: false,
        }))
    }
}

/// `--rt`, `--cpus-awake` and `--cpu`, for every command that runs a loop.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::Args)]
pub struct RealtimeArgs {
    /// Run in real time as far as the OS allows: SCHED_FIFO priority for the loop thread, and
    /// idle CPUs held awake through /dev/cpu_dma_latency for the run; warns for what is refused.
    #[arg(long)]
    pub rt: bool,
    /// Hold idle CPUs awake for the run (through /dev/cpu_dma_latency), without real-time
    /// priority; `--rt` implies it.
    #[arg(long)]
    pub cpus_awake: bool,
    /// Pin the loop thread to this CPU.
    #[arg(long, value_name = "N")]
    pub cpu: Option<usize>,
}

impl RealtimeArgs {
    /// What these flags ask of the OS.
    pub fn options(&self) -> crate::runner::RealtimeOptions {
        crate::runner::RealtimeOptions {
            priority: self.rt,
            cpu: self.cpu,
            cpus_awake: self.rt || self.cpus_awake,
        }
    }
}

impl RunCommon {
    /// The settings these arguments ask for, or which flag does not fit the backend.
    pub fn settings(&self) -> Result<RunSettings, AppError> {
        Ok(RunSettings {
            pace: self.pace,
            duration_s: self.duration,
            seed: self.seed,
            log_dir: self.log.clone(),
            backend: self.backend_settings()?,
            realtime: self.realtime.options(),
            live: self.live.options()?,
        })
    }

    fn backend_settings(&self) -> Result<Backend, AppError> {
        if self.backend != BackendKind::Odrive {
            if self.mocap_port.is_some() {
                return Err(flag_error(
                    "mocap-port",
                    "only --backend odrive has a MoCap radio",
                ));
            }
            if self.imu_port.is_some() {
                return Err(flag_error(
                    "imu-port",
                    &format!(
                        "{}: only --backend odrive reads a body IMU on a bus of its own \
                         (backend.imu_id on backend.port); this run is --backend {}",
                        self.robot.display(),
                        self.backend.name()
                    ),
                ));
            }
            if self.reply_timeout_ms.is_some() {
                return Err(flag_error(
                    "reply-timeout-ms",
                    "only --backend odrive uses it",
                ));
            }
        }
        match self.backend {
            BackendKind::Sim if !self.port.is_empty() => {
                Err(flag_error("port", "the sim backend has no serial port"))
            }
            BackendKind::Sim => Ok(Backend::Sim),
            BackendKind::Dynamixel if self.port.len() > 1 => Err(flag_error(
                "port",
                "the dynamixel backend has one bus: give --port once",
            )),
            BackendKind::Dynamixel => Ok(Backend::Dynamixel {
                port: self.port.first().cloned(),
            }),
            BackendKind::Odrive => Ok(Backend::Odrive {
                ports: self.port.clone(),
                mocap_port: self.mocap_port.clone(),
                imu_port: self.imu_port.clone(),
                reply_timeout: Duration::from_millis(self.reply_timeout_ms.unwrap_or(
                    match self.pace {
                        PaceKind::Lockstep => LOCKSTEP_REPLY_TIMEOUT_MS,
                        PaceKind::Realtime => DEFAULT_REPLY_TIMEOUT_MS,
                    },
                )),
            }),
        }
    }
}

/// `upright run`.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct RunArgs {
    /// Robot, backend, pace, duration, seed, log.
    #[command(flatten)]
    pub common: RunCommon,
    /// One process, or two over shared memory or Zenoh.
    #[arg(long, value_enum, default_value_t = TransportKind::Inproc)]
    pub transport: TransportKind,
    /// `--transport zenoh`: the nodes meet on a free loopback port; `--zenoh-listen` adds
    /// endpoints the hardware node also listens on (for watchers), `--zenoh-connect` is refused.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// `--transport zenoh`: the hardware node's telemetry.
    #[command(flatten)]
    pub telemetry: TelemetryArgs,
}

/// A node's Zenoh endpoints (`--transport zenoh`).
#[derive(Clone, Debug, Default, PartialEq, Eq, clap::Args)]
pub struct ZenohArgs {
    /// Zenoh endpoint to listen on, once per endpoint (default for the hardware node
    /// tcp/127.0.0.1:7447, this machine only; the controller node listens nowhere).
    ///
    /// Example: --zenoh-listen tcp/192.168.1.20:7447 --zenoh-open-network
    #[arg(long, value_name = "tcp/ADDR:PORT")]
    pub zenoh_listen: Vec<String>,
    /// Zenoh endpoint to connect to, once per endpoint (default for the controller node
    /// tcp/127.0.0.1:7447; the hardware node connects nowhere). Retried until it answers.
    ///
    /// Example: --zenoh-connect tcp/robot.local:7447
    #[arg(long, value_name = "tcp/HOST:PORT")]
    pub zenoh_connect: Vec<String>,
    /// Allow listening on an address other than loopback: anyone who reaches it can command
    /// the robot (README, "Two hosts over Zenoh": access control).
    #[arg(long)]
    pub zenoh_open_network: bool,
    /// A Zenoh configuration file (JSON5) to start from, e.g. with `access_control` rules;
    /// mode, endpoints and scouting are always set by the flags above.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
}

/// The hardware node's Zenoh telemetry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::Args)]
pub struct TelemetryArgs {
    /// `--transport zenoh`: publish the logged channels of every Nth cycle under
    /// upright/<robot>/<channel> (and every cycle whose safety state changes); 0 turns the
    /// telemetry off.
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub zenoh_telemetry_every: u64,
    /// `--transport zenoh`: hold the loop until every telemetry channel has a subscriber
    /// (`upright monitor --transport zenoh`, a script), at most the connect timeout, so the
    /// watcher sees the run from its first cycle.
    #[arg(long)]
    pub zenoh_telemetry_wait: bool,
}

impl ZenohArgs {
    /// The endpoints these flags ask for, `default` where none are given.
    pub fn endpoints(
        &self,
        default: crate::transport::zenoh_link::ZenohEndpoints,
    ) -> crate::transport::zenoh_link::ZenohEndpoints {
        let pick = |given: &[String], default: Vec<String>| {
            if self.zenoh_listen.is_empty() && self.zenoh_connect.is_empty() {
                default
            } else {
                given.to_vec()
            }
        };
        crate::transport::zenoh_link::ZenohEndpoints {
            listen: pick(&self.zenoh_listen, default.listen),
            connect: pick(&self.zenoh_connect, default.connect),
            open_network: self.zenoh_open_network,
            config_file: self.zenoh_config.clone(),
        }
    }

    /// Whether any Zenoh flag was given (refused without `--transport zenoh`).
    pub fn any(&self) -> bool {
        *self != Self::default()
    }
}

impl TelemetryArgs {
    /// The decimation, range-checked: `None` for off.
    pub fn every(&self) -> Result<Option<u64>, AppError> {
        use crate::transport::zenoh_link::MAX_EVERY;
        match self.zenoh_telemetry_every {
            0 if self.zenoh_telemetry_wait => Err(flag_error(
                "zenoh-telemetry-wait",
                "needs the telemetry on (--zenoh-telemetry-every 1 or more)",
            )),
            0 => Ok(None),
            n if n <= MAX_EVERY => Ok(Some(n)),
            n => Err(flag_error(
                "zenoh-telemetry-every",
                &format!("{n}: expected 0 (off) to {MAX_EVERY} cycles"),
            )),
        }
    }
}

/// The transport of a node: shared memory or Zenoh (a node is never in process).
pub fn node_transport(
    transport: TransportKind,
    zenoh: &ZenohArgs,
) -> Result<TransportKind, AppError> {
    match transport {
        TransportKind::Inproc => Err(flag_error(
            "transport",
            "inproc: a node runs over shm or zenoh",
        )),
        TransportKind::Shm if zenoh.any() => Err(flag_error(
            "transport",
            "the --zenoh-* flags need --transport zenoh",
        )),
        t => Ok(t),
    }
}

/// `upright node hardware`.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct HardwareNodeArgs {
    /// Robot, backend, pace, duration, seed, log.
    #[command(flatten)]
    pub common: RunCommon,
    /// The session name the controller node uses too.
    #[arg(long, value_name = "NAME")]
    pub session: String,
    /// Seconds to wait for the controller node.
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    pub connect_timeout: f64,
    /// Lockstep: milliseconds (wall clock) a controller that is still alive may take over one
    /// command before the cycle counts as missed (a hung controller). Lockstep waits for every
    /// command of a live controller; a controller that died is noticed at once.
    #[arg(long, value_name = "MS", default_value_t = 10_000)]
    pub command_timeout_ms: u64,
    /// Seconds of run time to keep logging after the command watchdog tripped, then stop.
    #[arg(long, value_name = "S", default_value_t = 0.5)]
    pub linger_after_trip: f64,
    /// Shared memory (this machine) or Zenoh (the controller may be on another host).
    #[arg(long, value_enum, default_value_t = TransportKind::Shm)]
    pub transport: TransportKind,
    /// `--transport zenoh`: where to listen and connect.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// `--transport zenoh`: the telemetry.
    #[command(flatten)]
    pub telemetry: TelemetryArgs,
}

/// `upright node controller`.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct ControllerNodeArgs {
    /// The robot config (e.g. robots/bbot.toml).
    #[arg(long, value_name = "FILE")]
    pub robot: PathBuf,
    /// The session name the hardware node uses too.
    #[arg(long, value_name = "NAME")]
    pub session: String,
    /// Seed of the simulation (the controller is designed on its linearization).
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Seconds to wait for the hardware node to appear.
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    pub connect_timeout: f64,
    /// Seconds a running hardware node that is still alive may stay silent before it counts
    /// as hung; a hardware node that died or stopped is noticed at once.
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub silence_timeout: f64,
    /// Real-time priority, idle CPUs, pinning, for the controller's loop.
    #[command(flatten)]
    pub realtime: RealtimeArgs,
    /// Shared memory (the hardware node on this machine) or Zenoh (on this or another host).
    #[arg(long, value_enum, default_value_t = TransportKind::Shm)]
    pub transport: TransportKind,
    /// `--transport zenoh`: where to connect (and listen).
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

fn flag_error(flag: &'static str, message: &str) -> AppError {
    AppError::Argument {
        flag,
        message: message.into(),
    }
}
