//! Why a run (in one process, or one of its two nodes) failed.

use std::path::PathBuf;

/// Why a run failed, naming what and where.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// The config is wrong (the message names the file, the line and the key).
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// The config describes a robot or backend this command cannot run yet.
    #[error("{path}: {message}")]
    Unsupported {
        /// The config file.
        path: PathBuf,
        /// What is not supported, and what is.
        message: String,
    },
    /// A command-line value cannot be used.
    #[error("--{flag}: {message}")]
    Argument {
        /// The flag, without dashes.
        flag: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The simulation could not be built.
    #[error("simulation: {0}")]
    Sim(#[from] upright_sim::SimError),
    /// The controller could not be designed.
    #[error(transparent)]
    Build(#[from] crate::robot::BuildError),
    /// The log could not be written.
    #[error(transparent)]
    Log(#[from] crate::log::LogWriterError),
    /// The log directory (`--log`) is, or lies under, something that is not a directory.
    #[error("--log {dir}: {file} is a file, expected a directory")]
    LogDirIsFile {
        /// The directory asked for.
        dir: PathBuf,
        /// The path in the way: `dir` itself or one of its parents.
        file: PathBuf,
    },
    /// The live view could not start.
    #[error(transparent)]
    Live(#[from] crate::live::LiveError),
    /// The loop stopped on an error.
    #[error("loop: {0}")]
    Run(String),
    /// The shared-memory transport failed.
    #[error(transparent)]
    Transport(#[from] crate::transport::services::TransportError),
    /// The hardware node stopped on an error.
    #[error("hardware node: {0}")]
    HardwareNode(String),
    /// The controller node stopped on an error.
    #[error("controller node: {0}")]
    ControllerNode(#[from] crate::transport::ControllerNodeError),
    /// A hardware backend could not connect or set up its devices.
    #[error("{backend} on {port}: {message}")]
    Backend {
        /// Which backend.
        backend: &'static str,
        /// Its port.
        port: PathBuf,
        /// The driver's error.
        message: String,
    },
    /// A node process could not be started or waited for.
    #[error("{what}: {source}")]
    Process {
        /// What was being done.
        what: String,
        /// The OS error.
        source: std::io::Error,
    },
}

impl AppError {
    /// Whether the process was asked to stop (SIGINT/SIGTERM) before the loop started, while
    /// building the simulation: exit 130 as for a stopped run, not 1.
    pub fn stopped_by_signal(&self) -> bool {
        matches!(self, Self::Sim(upright_sim::SimError::Stopped { .. }))
    }
}
