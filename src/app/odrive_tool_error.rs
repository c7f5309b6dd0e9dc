//! What can go wrong in `upright odrive scan|read|write|errors|probe`, in words, with the port.

use super::odrive_probe::ProbeError;
use super::odrive_values::ValueTextError;
use upright_drivers::odrive::OdriveError;

/// A bring-up tool's failure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OdriveToolError {
    /// The serial port could not be opened.
    #[error("{0}")]
    Open(OdriveError),
    /// Nothing on the port answered the endpoint JSON download.
    #[error("{port}: no ODrive answered on the native protocol ({source})")]
    NoAnswer {
        /// The port.
        port: String,
        /// What the client saw.
        source: OdriveError,
    },
    /// A request to a board failed (unknown endpoint, read-only, timeout, ...).
    #[error("{port}: {source}")]
    Board {
        /// The port.
        port: String,
        /// What failed.
        source: OdriveError,
    },
    /// A value given on the command line does not fit the endpoint.
    #[error("{port}: {source}")]
    Value {
        /// The port.
        port: String,
        /// What is wrong with it.
        source: ValueTextError,
    },
    /// The probe gave no answer.
    #[error("{port}: {source}")]
    Probe {
        /// The port.
        port: String,
        /// Why (boxed: it is the largest of the errors).
        source: Box<ProbeError>,
    },
    /// Errors are still set after clearing them.
    #[error("{port}: still set after clearing, so their cause persists: {fields}")]
    NotCleared {
        /// The port.
        port: String,
        /// The fields and their errors.
        fields: String,
    },
    /// No board was found.
    #[error("no ODrive found on {ports}")]
    NothingFound {
        /// The ports tried.
        ports: String,
    },
    /// No port to scan.
    #[error(
        "no port given and no /dev/ttyACM* present: give --port PATH (a USB-UART adapter on \
         an ODrive's UART is /dev/ttyUSB*)"
    )]
    NoPorts,
    /// The robot config cannot advise on this board.
    #[error("{file}: {message}")]
    Config {
        /// The config file.
        file: String,
        /// What is wrong.
        message: String,
    },
}

impl OdriveToolError {
    /// Whether a signal stopped the tool (exit status 130).
    pub fn interrupted(&self) -> bool {
        matches!(
            self,
            OdriveToolError::Probe {
                source,
                ..
            } if matches!(**source, ProbeError::Interrupted { .. })
        )
    }
}
