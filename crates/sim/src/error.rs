//! Typed errors of the simulation: every bad input names the file and the element at fault.

use std::path::PathBuf;

/// Everything that can go wrong building or driving a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The URDF file could not be read from disk.
    #[error("cannot read URDF file {file}: {source}")]
    Io {
        /// The file that was asked for.
        file: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// The file is not well-formed URDF (XML syntax, missing attribute, bad number).
    #[error("malformed URDF in {file}: {message}")]
    MalformedUrdf {
        /// The file being parsed.
        file: PathBuf,
        /// The parser's description of the problem.
        message: String,
    },
    /// A joint names a parent or child link that the file does not define.
    #[error("{file}: joint `{joint}` refers to unknown link `{link}`")]
    UnknownLink {
        /// The file being loaded.
        file: PathBuf,
        /// The joint whose `<parent>` or `<child>` is wrong.
        joint: String,
        /// The link name that was not found.
        link: String,
    },
    /// A link's inertial element has a negative (or non-finite) mass.
    #[error("{file}: link `{link}` has invalid mass {mass} (must be finite and >= 0)")]
    NegativeMass {
        /// The file being loaded.
        file: PathBuf,
        /// The link at fault.
        link: String,
        /// The mass that was read.
        mass: f64,
    },
    /// A link's inertia tensor has a negative or non-finite diagonal.
    #[error(
        "{file}: link `{link}` has an invalid inertia tensor (diagonal must be finite and >= 0)"
    )]
    InvalidInertia {
        /// The file being loaded.
        file: PathBuf,
        /// The link at fault.
        link: String,
    },
    /// A `<mesh filename=...>` points at a file that does not exist.
    #[error("{file}: link `{link}` references missing mesh `{mesh}`")]
    MissingMesh {
        /// The file being loaded.
        file: PathBuf,
        /// The link whose visual or collision element names the mesh.
        link: String,
        /// The resolved mesh path.
        mesh: PathBuf,
    },
    /// A collision mesh exists but this build has no mesh loader, so it would be silently dropped.
    #[error("{file}: link `{link}` uses collision mesh `{mesh}`; only primitive collision shapes are supported")]
    UnsupportedMesh {
        /// The file being loaded.
        file: PathBuf,
        /// The link at fault.
        link: String,
        /// The mesh path.
        mesh: PathBuf,
    },
    /// A robot model asked for a joint that the URDF does not define.
    #[error("{file}: no joint named `{joint}`")]
    UnknownJoint {
        /// The file being loaded.
        file: PathBuf,
        /// The joint name that was asked for.
        joint: String,
    },
    /// A robot model asked for a link that the URDF does not define.
    #[error("{file}: no link named `{link}`")]
    MissingLink {
        /// The file being loaded.
        file: PathBuf,
        /// The link name that was asked for.
        link: String,
    },
    /// A joint has a type the robot model cannot drive (e.g. a wheel that is not revolute).
    #[error("{file}: joint `{joint}` must be {expected}")]
    WrongJointType {
        /// The file being loaded.
        file: PathBuf,
        /// The joint at fault.
        joint: String,
        /// What the model needs.
        expected: &'static str,
    },
    /// A configuration value is out of its valid range.
    #[error("invalid configuration: {field} = {value} ({reason})")]
    InvalidConfig {
        /// Which parameter.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A robot file the simulation cannot build (a floating base, a joint it cannot drive).
    #[error("{file}: {message}")]
    RobotFile {
        /// The robot's file.
        file: PathBuf,
        /// What is wrong, with the key.
        message: String,
    },
    /// A frame whose size is not the robot's (a command per actuator, a value per sensor).
    #[error("{what} has {actual} entries, the robot has {expected}")]
    FrameSize {
        /// Which frame.
        what: &'static str,
        /// The robot's count.
        expected: usize,
        /// The frame's.
        actual: usize,
    },
    /// Building the simulation was given up because the caller asked to stop (SIGINT/SIGTERM).
    #[error("stopped while {during}")]
    Stopped {
        /// What was being done.
        during: &'static str,
    },
    /// The physics diverged (a non-finite state), usually from a command far outside limits.
    #[error("simulation diverged at t = {time_s} s")]
    Diverged {
        /// Simulated time at which a non-finite state was seen.
        time_s: f64,
    },
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, SimError>;

/// Rejects a parameter that must be finite and strictly positive.
pub(crate) fn require_positive(field: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(SimError::InvalidConfig {
            field,
            value,
            reason: "must be finite and > 0",
        })
    }
}

/// Rejects a parameter that must be finite and non-negative.
pub(crate) fn require_non_negative(field: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(SimError::InvalidConfig {
            field,
            value,
            reason: "must be finite and >= 0",
        })
    }
}

/// Rejects a probability outside [0, 1].
pub(crate) fn require_probability(field: &'static str, value: f64) -> Result<f64> {
    if (0.0..=1.0).contains(&value) {
        Ok(value)
    } else {
        Err(SimError::InvalidConfig {
            field,
            value,
            reason: "must be a probability in [0, 1]",
        })
    }
}
