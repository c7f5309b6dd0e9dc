//! What a run is asked to do beyond its robot config: pace, duration, seed, where to log; and
//! reading the config with those overrides applied.

use super::error::AppError;
use crate::config::{ModelConfig, RobotConfig};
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
    /// Bbot's Dynamixel bus on a serial port (a U2D2, or the pseudo-terminal of
    /// `upright emulate dynamixel --physics bbot`), at the config's `backend.baud`.
    Dynamixel {
        /// The serial port; `None`: the config's `backend.port`.
        port: Option<PathBuf>,
    },
    /// Doggo's ODrive boards (one serial port each) and its MoCap radio (the real ones, or the
    /// pseudo-terminals of `upright emulate odrive --physics doggo`).
    Odrive {
        /// One port per board, in board order; empty: the config's `backend.odrive.ports`.
        ports: Vec<PathBuf>,
        /// The MoCap radio's port; `None`: the config's `backend.odrive.mocap_port`.
        mocap_port: Option<PathBuf>,
        /// How long to wait for a board's reply before that cycle's readings count as stale.
        reply_timeout: Duration,
    },
}

/// Which robot a config describes, and so which models, backends and log layout a run uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotKind {
    /// Bbot (`name = "bbot"`, `model.source = "sim"`): the simulation or its Dynamixel bus.
    Bbot,
    /// Stanford Doggo (`name = "doggo"`): the simulation or its ODrive boards.
    Doggo,
    /// Any robot whose file names its `urdf` and `[[states]]`: the simulation built from them.
    FromFiles,
}

impl RobotKind {
    /// The kind `config` (read from `path`) describes, or why it cannot run.
    pub fn of(config: &RobotConfig, path: &Path) -> Result<Self, AppError> {
        match (config.name.as_str(), &config.model) {
            ("bbot", ModelConfig::Sim) => Ok(Self::Bbot),
            ("doggo", _) => Ok(Self::Doggo),
            (_, ModelConfig::Sim) if config.urdf.is_some() => Ok(Self::FromFiles),
            (name, _) => Err(AppError::Unsupported {
                path: path.to_path_buf(),
                message: format!(
                    "robot `{name}`: `upright run` runs a robot whose file names its `urdf` with `model.source = \"sim\"` (robots/README.md), Bbot (name = \"bbot\", model.source = \"sim\") and Doggo (name = \"doggo\")"
                ),
            }),
        }
    }

    /// The robot's name in reports.
    pub fn title(self) -> &'static str {
        match self {
            Self::Bbot => "Bbot",
            Self::Doggo => "Doggo",
            Self::FromFiles => "robot",
        }
    }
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
    /// Which robot it is.
    pub kind: RobotKind,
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
        let kind = RobotKind::of(&config, path)?;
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
            kind,
        })
    }

    /// The robot's name in reports: Bbot, Doggo, or the file's `name`.
    pub fn title(&self) -> String {
        match self.kind {
            RobotKind::FromFiles => self.config.name.clone(),
            kind => kind.title().to_string(),
        }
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
    fn the_shipped_robots_have_their_kinds() {
        assert_eq!(load(BBOT).map(|r| r.kind).ok(), Some(RobotKind::Bbot));
        assert_eq!(load(DOGGO).map(|r| r.kind).ok(), Some(RobotKind::Doggo));
    }

    #[test]
    fn another_robot_is_refused_naming_the_file_and_the_robots_that_run() {
        let text = DOGGO.replacen("name = \"doggo\"", "name = \"cart\"", 1);
        assert_ne!(text, DOGGO);
        let message = load(&text).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(
            message.starts_with("robots/robot.toml: robot `cart`"),
            "{message}"
        );
        assert!(message.contains("Doggo (name = \"doggo\")"), "{message}");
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
