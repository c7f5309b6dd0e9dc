//! `upright emulate odrive [--link PATH] [--firmware 0.5|0.4] [--axes N]`: an emulated ODrive on
//! a pseudo-terminal with stream framing, its path on the first line of stdout, served until a
//! stop flag is set (the CLI sets it on SIGINT/SIGTERM).

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::device::{DeviceConfig, EmulatedOdrive};
use super::error::OdriveError;
use super::firmware::FirmwareVersion;
use super::pty_server::{PtyServer, PtyServerStats};

/// How often [`serve_until_stopped`] looks at the stop flag.
const STOP_POLL: Duration = Duration::from_millis(20);
/// Axes a real ODrive v3.x board has.
pub const DEFAULT_AXES: usize = 2;
/// Largest axis count accepted (Doggo drives 4 axes; one emulated board may stand for two).
pub const MAX_AXES: usize = 16;

/// What to emulate and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EmulatorOptions {
    /// Firmware family: names, units and protocol limits.
    pub firmware: FirmwareVersion,
    /// Axes on the emulated board.
    pub axes: usize,
    /// A symbolic link to create to the pty (removed on stop).
    pub link: Option<PathBuf>,
}

impl Default for EmulatorOptions {
    /// Firmware 0.5, 2 axes, no link.
    fn default() -> Self {
        Self {
            firmware: FirmwareVersion::V0_5,
            axes: DEFAULT_AXES,
            link: None,
        }
    }
}

impl EmulatorOptions {
    /// Parses `--link PATH`, `--firmware VERSION` and `--axes N` (also as `--name=value`), for
    /// binaries without an argument parser of their own.
    pub fn from_args<I: IntoIterator<Item = String>>(args: I) -> Result<Self, OdriveError> {
        let mut options = Self::default();
        let mut args = args.into_iter();
        while let Some(arg) = args.next() {
            let (name, inline) = match arg.split_once('=') {
                Some((name, value)) => (name.to_owned(), Some(value.to_owned())),
                None => (arg, None),
            };
            let option = match name.as_str() {
                "--link" => "--link",
                "--firmware" => "--firmware",
                "--axes" => "--axes",
                _ => {
                    return Err(OdriveError::InvalidOption {
                        option: "argument",
                        value: name,
                        expected: "--link PATH, --firmware 0.4|0.5 or --axes N",
                    })
                }
            };
            let value =
                inline
                    .or_else(|| args.next())
                    .ok_or_else(|| OdriveError::InvalidOption {
                        option,
                        value: String::new(),
                        expected: "a value after the option",
                    })?;
            match option {
                "--link" => options.link = Some(PathBuf::from(value)),
                "--firmware" => options.firmware = value.parse()?,
                _ => options.axes = parse_axes(&value)?,
            }
        }
        Ok(options)
    }

    /// The device these options describe.
    pub fn device(&self) -> Result<EmulatedOdrive, OdriveError> {
        EmulatedOdrive::new(DeviceConfig {
            axes: self.axes,
            ..DeviceConfig::new(self.firmware)
        })
    }
}

fn parse_axes(value: &str) -> Result<usize, OdriveError> {
    value
        .parse::<usize>()
        .ok()
        .filter(|axes| (1..=MAX_AXES).contains(axes))
        .ok_or_else(|| OdriveError::InvalidOption {
            option: "--axes",
            value: value.to_owned(),
            // Keep in step with MAX_AXES.
            expected: "a whole number from 1 to 16",
        })
}

/// Serves one emulated ODrive until `stop` is set: opens the pty (and the link), writes the pty
/// path as the first line of `out`, then waits. Returns the traffic counters, or the error that
/// ended serving early.
pub fn serve_until_stopped(
    options: &EmulatorOptions,
    stop: &AtomicBool,
    out: &mut dyn Write,
) -> Result<PtyServerStats, OdriveError> {
    serve_device_until_stopped(options.device()?, options.link.as_deref(), stop, out)
}

/// [`serve_until_stopped`] for a device the caller built (e.g. with unloaded motors on its
/// axes, [`EmulatedOdrive::attach_free_rotor`]), with a symbolic link to its pty at `link`.
pub fn serve_device_until_stopped(
    device: EmulatedOdrive,
    link: Option<&std::path::Path>,
    stop: &AtomicBool,
    out: &mut dyn Write,
) -> Result<PtyServerStats, OdriveError> {
    let links: Vec<PathBuf> = link.iter().map(|link| link.to_path_buf()).collect();
    let server = PtyServer::spawn(vec![device], &links)?;
    let path = server.path(0).map(|path| path.display().to_string());
    writeln!(out, "{}", path.unwrap_or_default())
        .and_then(|()| out.flush())
        .map_err(|error| OdriveError::TransportIo {
            message: format!("writing the pty path: {error}"),
        })?;
    while !stop.load(Ordering::Acquire) && server.is_running() {
        std::thread::sleep(STOP_POLL);
    }
    server.stop()
}
