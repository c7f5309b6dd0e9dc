//! Holding the CPUs' wake-up latency down while a control loop talks to its devices.
//!
//! A reply from a serial device reaches the loop through the kernel: the driver's interrupt
//! (or, for a pseudo-terminal, a kernel worker) moves the bytes, then the loop thread wakes.
//! Each hop may land on a CPU that went idle, and waking an idle CPU costs its exit latency:
//! microseconds on bare metal in a shallow state, tens of microseconds in a deep C-state or in
//! a virtual machine that halted the vCPU. On this project's 2-vCPU VM (haltpoll idle
//! driver) the bytes of Bbot's 6-servo cycle cross a pseudo-terminal and back in a median
//! 44–64 µs with the default idle states and 15–18 µs with the wake-up latency held at 0 (the
//! `pty floor` rows of `benches/dynamixel_cycle.rs`, in `BENCHMARKS.md`).
//!
//! Linux's PM QoS interface takes the request: while `/dev/cpu_dma_latency` is held open with
//! a 32-bit latency bound written to it, no CPU enters an idle state slower to leave than the
//! bound; closing it withdraws the request. `cyclictest` does the same by default. The price is
//! power: idle CPUs poll instead of sleeping, which is right for a robot's control computer
//! during a run and wrong for a laptop at rest, so it is held only while asked for.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Where Linux takes the request.
pub const PM_QOS_DEVICE: &str = "/dev/cpu_dma_latency";

/// Why the request could not be made.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum WakeLatencyError {
    /// The bound does not fit the interface's 32-bit microsecond count.
    OutOfRange {
        /// What was asked for.
        requested: Duration,
    },
    /// The device could not be opened or written.
    Io {
        /// The device.
        path: PathBuf,
        /// What failed.
        kind: std::io::ErrorKind,
        /// The operating system's words.
        message: String,
    },
}

impl std::fmt::Display for WakeLatencyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::OutOfRange { requested } => write!(
                f,
                "a CPU wake-up latency bound of {} µs does not fit in {} µs",
                requested.as_micros(),
                i32::MAX
            ),
            Self::Io {
                path,
                kind,
                message,
            } => {
                write!(f, "{}: {message}", path.display())?;
                if *kind == std::io::ErrorKind::PermissionDenied {
                    write!(
                        f,
                        " (run as root, or give the loop's user write access to {})",
                        path.display()
                    )?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for WakeLatencyError {}

/// An active request that no CPU sleeps deeper than a bound; withdrawn when dropped.
#[derive(Debug)]
pub struct CpuWakeLatency {
    bound: Duration,
    _request: File,
}

impl CpuWakeLatency {
    /// Asks, through [`PM_QOS_DEVICE`], that CPUs wake within `bound` (zero: idle CPUs poll).
    pub fn hold(bound: Duration) -> Result<Self, WakeLatencyError> {
        Self::hold_at(Path::new(PM_QOS_DEVICE), bound)
    }

    /// [`Self::hold`] through another path (a test's stand-in for the device).
    pub fn hold_at(path: &Path, bound: Duration) -> Result<Self, WakeLatencyError> {
        let micros = i32::try_from(bound.as_micros())
            .map_err(|_| WakeLatencyError::OutOfRange { requested: bound })?;
        let io = |error: std::io::Error| WakeLatencyError::Io {
            path: path.to_path_buf(),
            kind: error.kind(),
            message: error.to_string(),
        };
        let mut request = File::options().write(true).open(path).map_err(io)?;
        // The kernel takes the value as a native-endian 32-bit integer (or as hex text).
        request.write_all(&micros.to_ne_bytes()).map_err(io)?;
        Ok(Self {
            bound,
            _request: request,
        })
    }

    /// The bound in effect while this is held.
    pub fn bound(&self) -> Duration {
        self.bound
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_the_bound_in_microseconds_as_a_native_i32() {
        let dir = std::env::temp_dir().join(format!("upright-pmqos-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("cpu_dma_latency");
        std::fs::write(&path, b"").unwrap();
        let held = CpuWakeLatency::hold_at(&path, Duration::from_micros(75)).unwrap();
        assert_eq!(held.bound(), Duration::from_micros(75));
        assert_eq!(std::fs::read(&path).unwrap(), 75i32.to_ne_bytes());
        drop(held);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_bound_beyond_i32_microseconds_is_refused_before_touching_the_device() {
        let huge = Duration::from_secs(3_000);
        let error = CpuWakeLatency::hold_at(Path::new("/nonexistent/x"), huge).unwrap_err();
        assert_eq!(error, WakeLatencyError::OutOfRange { requested: huge });
    }

    #[test]
    fn a_missing_device_is_an_io_error_naming_it() {
        let path = Path::new("/nonexistent/cpu_dma_latency");
        let error = CpuWakeLatency::hold_at(path, Duration::ZERO).unwrap_err();
        match &error {
            WakeLatencyError::Io { path: p, kind, .. } => {
                assert_eq!(p, path);
                assert_eq!(*kind, std::io::ErrorKind::NotFound);
            }
            other => panic!("expected an I/O error, got {other:?}"),
        }
        assert!(error
            .to_string()
            .starts_with("/nonexistent/cpu_dma_latency: "));
    }
}
