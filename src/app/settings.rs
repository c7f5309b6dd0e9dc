//! What a run is asked to do beyond its robot config: pace, duration, seed, where to log; and
//! reading the config with those overrides applied.

use super::error::AppError;
use crate::config::RobotConfig;
use crate::runner::Pace;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How the loop keeps time, as chosen on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum PaceKind {
    /// As fast as the machine allows, in step with simulated time.
    #[default]
    Lockstep,
    /// At the config's rate on the monotonic clock.
    Realtime,
}

impl std::fmt::Display for PaceKind {
    /// The name as given to `--pace`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Lockstep => "lockstep",
            Self::Realtime => "realtime",
        })
    }
}

/// A run's settings beyond the robot config.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSettings {
    /// Real time or lockstep.
    pub pace: PaceKind,
    /// Run length in seconds (sim time in lockstep); `None`: the config's `loop.duration_s`.
    pub duration_s: Option<f64>,
    /// Seed of the simulation; `None`: the config's `sim.seed`.
    pub seed: Option<u64>,
    /// Directory for the MCAP log (a new file per run).
    pub log_dir: PathBuf,
    /// What runs the robot.
    pub backend: Backend,
    /// Real-time priority and CPU pinning of the loop thread, and idle CPUs held awake.
    pub realtime: crate::runner::RealtimeOptions,
    /// The live view (`--live`), if asked for.
    pub live: Option<crate::live::LiveOptions>,
}

impl Default for RunSettings {
    fn default() -> Self {
        Self {
            pace: PaceKind::Lockstep,
            duration_s: None,
            seed: None,
            log_dir: PathBuf::from("runs"),
            backend: Backend::Sim,
            realtime: crate::runner::RealtimeOptions::default(),
            live: None,
        }
    }
}

impl std::fmt::Display for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Sim => write!(f, "the simulation"),
            Self::Dynamixel { port: Some(port) } => {
                write!(f, "the Dynamixel bus at {}", port.display())
            }
            Self::Dynamixel { port: None } => write!(f, "the Dynamixel bus at the config's port"),
            Self::Odrive { ports, .. } if ports.is_empty() => {
                write!(f, "the ODrive boards at the config's ports")
            }
            Self::Odrive { ports, .. } => {
                let list: Vec<String> = ports.iter().map(|p| p.display().to_string()).collect();
                write!(f, "the ODrive boards at {}", list.join(", "))
            }
        }
    }
}

/// The backend of a run, with what it needs to connect.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum Backend {
    /// The simulation in the same process.
    #[default]
    Sim,
    /// The robot file's Dynamixel bus on a serial port (a U2D2, or the pseudo-terminal of
    /// `upright emulate --robot FILE`), at the config's `backend.baud`.
    Dynamixel {
        /// The serial port; `None`: the config's `backend.port`.
        port: Option<PathBuf>,
    },
    /// The robot file's ODrive boards (one serial port each) and its MoCap radio (the real ones,
    /// or the pseudo-terminals of `upright emulate --robot FILE`).
    Odrive {
        /// One port per board, in board order; empty: the config's `backend.odrive.ports`.
        ports: Vec<PathBuf>,
        /// The MoCap radio's port; `None`: the config's `backend.odrive.mocap_port`.
        mocap_port: Option<PathBuf>,
        /// The body IMU's Dynamixel bus (`backend.imu_id`); `None`: the config's `backend.port`.
        imu_port: Option<PathBuf>,
        /// How long to wait for a board's reply before that cycle's readings count as stale.
        reply_timeout: Duration,
    },
}

/// Whether `config` (read from `path`) describes a robot `upright run` can run: one whose file
/// names its `urdf` (the run designs on the simulation of its files, whatever `[model]` says).
fn runnable(config: &RobotConfig, path: &Path) -> Result<(), AppError> {
    if config.urdf.is_some() {
        return Ok(());
    }
    Err(AppError::Unsupported {
        path: path.to_path_buf(),
        message: format!(
            "robot `{}`: `upright run` runs a robot whose file names its `urdf` and its \
             `[[states]]` (robots/README.md); this one names no `urdf`",
            config.name
        ),
    })
}

/// `--imu-port` names the bus of the body IMU the file declares (`backend.imu_id`): a file
/// without one has no bus for it to replace, and the flag would be silently ignored.
fn imu_bus_declared(config: &RobotConfig, path: &Path, backend: &Backend) -> Result<(), AppError> {
    let Backend::Odrive {
        imu_port: Some(port),
        ..
    } = backend
    else {
        return Ok(());
    };
    if config.backend.imu_id.is_some() {
        return Ok(());
    }
    Err(AppError::Argument {
        flag: "imu-port",
        message: format!(
            "{}: {} declares no body IMU (backend.imu_id) whose bus it would replace",
            port.display(),
            path.display()
        ),
    })
}

/// A robot config ready to run: parsed, overridden, checked to be runnable.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedRobot {
    /// The config, with the settings' overrides applied.
    pub config: RobotConfig,
    /// The file's text (stored in the log).
    pub text: String,
    /// Where it came from.
    pub path: PathBuf,
}

impl LoadedRobot {
    /// Reads `path` and applies `settings`.
    pub fn from_path(path: &Path, settings: &RunSettings) -> Result<Self, AppError> {
        let text = std::fs::read_to_string(path).map_err(|source| {
            AppError::Config(crate::config::ConfigError::Io {
                path: path.to_path_buf(),
                source,
            })
        })?;
        Self::from_text(&text, path, settings)
    }

    /// Parses `text` (named `path` in errors) and applies `settings`.
    pub fn from_text(text: &str, path: &Path, settings: &RunSettings) -> Result<Self, AppError> {
        let mut config = RobotConfig::from_str_at(text, path)?;
        runnable(&config, path)?;
        imu_bus_declared(&config, path, &settings.backend)?;
        if let Some(d) = settings.duration_s {
            // The same rule as the config's loop.duration_s: finite, bounded, one cycle or more.
            crate::config::run_cycles(d, *config.loop_.rate_hz.get_ref()).map_err(|allowed| {
                AppError::Argument {
                    flag: "duration",
                    message: format!("{d}: expected {allowed}"),
                }
            })?;
            config.loop_.duration_s = d;
        }
        if let Some(seed) = settings.seed {
            config.sim.seed = seed;
        }
        Ok(Self {
            config,
            text: text.to_string(),
            path: path.to_path_buf(),
        })
    }

    /// The robot's name in reports: the file's `name` with its first letter capitalized
    /// (`bbot` is reported as Bbot).
    pub fn title(&self) -> String {
        let mut chars = self.config.name.chars();
        chars
            .next()
            .map(|first| first.to_uppercase().chain(chars).collect())
            .unwrap_or_default()
    }

    /// Control rate (Hz).
    pub fn rate_hz(&self) -> f64 {
        *self.config.loop_.rate_hz.get_ref()
    }

    /// Control period.
    pub fn period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.rate_hz())
    }

    /// Cycles the run lasts.
    pub fn cycles(&self) -> u64 {
        (self.config.loop_.duration_s * self.rate_hz()).round() as u64
    }

    /// The runner's pace for `kind`.
    pub fn pace(&self, kind: PaceKind) -> Pace {
        match kind {
            PaceKind::Lockstep => Pace::Lockstep,
            PaceKind::Realtime => Pace::RealTime {
                rate_hz: self.rate_hz(),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BBOT: &str = include_str!("../../robots/bbot.toml");
    const DOGGO: &str = include_str!("../../robots/doggo.toml");

    /// `text` as a file of robots/ (Bbot's names its URDF beside it).
    fn load(text: &str) -> Result<LoadedRobot, AppError> {
        LoadedRobot::from_text(
            text,
            Path::new("robots/robot.toml"),
            &RunSettings::default(),
        )
    }

    #[test]
    fn the_shipped_robots_load_with_their_titles() {
        assert_eq!(load(BBOT).map(|r| r.title()).ok().as_deref(), Some("Bbot"));
        assert_eq!(
            load(DOGGO).map(|r| r.title()).ok().as_deref(),
            Some("Doggo")
        );
    }

    #[test]
    fn a_robot_file_without_a_urdf_is_refused_naming_the_file() {
        let text = DOGGO
            .replacen("name = \"doggo\"", "name = \"cart\"", 1)
            .replacen("urdf = \"doggo.urdf\"", "", 1);
        assert!(!text.contains("urdf ="));
        let message = load(&text).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(
            message.starts_with("robots/robot.toml: robot `cart`"),
            "{message}"
        );
        assert!(message.contains("names no `urdf`"), "{message}");
    }

    #[test]
    fn a_duration_override_must_make_at_least_one_cycle() {
        for bad in [-5.0, 0.0, f64::NAN, f64::INFINITY, 1e-5, 1e7] {
            let settings = RunSettings {
                duration_s: Some(bad),
                ..RunSettings::default()
            };
            let message = LoadedRobot::from_text(BBOT, Path::new("robots/b.toml"), &settings)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            assert!(
                message.starts_with(&format!("--duration: {bad}: expected ")),
                "{message}"
            );
        }
        let one = RunSettings {
            duration_s: Some(0.001),
            ..RunSettings::default()
        };
        let robot = LoadedRobot::from_text(BBOT, Path::new("robots/b.toml"), &one);
        assert_eq!(robot.map(|r| r.cycles()).ok(), Some(1));
    }
}
