//! `upright odrive scan|read|write|errors|probe`: bring-up of ODrive boards before the loop
//! runs on them, on the native protocol over a serial port (the board's USB CDC port or its
//! UART). Endpoints are named as the board's own endpoint JSON names them, so the tools work
//! on firmware 0.4.x and 0.5.x alike; `probe` answers the question that cost Doggo's team a
//! week: does a positive command turn an axis's encoder positive, and what does that mean for
//! the robot config's `direction` and `encoder_direction`?

use super::odrive_errors::{clear_errors, firmware_of, read_errors, report};
use super::odrive_probe::{
    probe_axis, ProbeSettings, DEFAULT_CURRENT_A, DEFAULT_DURATION_S, MAX_CURRENT_A,
    MAX_DURATION_S, MAX_TRAVEL_TURNS, WATCHDOG_TIMEOUT_S,
};
use super::odrive_probe_advice::{describe, generic_advice, BoardChoice, ConfigTarget};
use super::odrive_scan::{describe_board, likely_ports};
use super::odrive_tool_error::OdriveToolError;
use super::odrive_values::{format_value, parse_value, value_bits};
use crate::config::RobotConfig;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use upright_drivers::odrive::error_bits::{decode, ErrorField};
use upright_drivers::odrive::serial_transport::DEFAULT_BAUD_RATE;
use upright_drivers::odrive::{Client, ClientConfig, Framing, OdriveError, SerialTransport};

/// Default wait for each response (ms): a UART at 115200 baud answers within a few.
pub const DEFAULT_TIMEOUT_MS: u64 = 1000;

/// How to reach a board.
#[derive(Clone, Debug, PartialEq, Eq, clap::Args)]
pub struct LinkArgs {
    /// Baud rate (a UART; a USB CDC port or a pseudo-terminal ignores it).
    #[arg(long, default_value_t = DEFAULT_BAUD_RATE)]
    pub baud: u32,
    /// How long to wait for each response, in milliseconds.
    #[arg(long, default_value_t = DEFAULT_TIMEOUT_MS, value_name = "MS")]
    pub timeout_ms: u64,
}

/// `upright odrive`.
#[derive(Clone, Debug, PartialEq, clap::Subcommand)]
pub enum OdriveTool {
    /// Find ODrive boards: each port is opened and its endpoint JSON downloaded, then the
    /// board's serial number, hardware and firmware versions, bus voltage and axis states are
    /// read (or what failed on that port is said). Without --port, every /dev/ttyACM* is tried.
    /// Exit status 1 when no board answered.
    ///
    /// Example: upright odrive scan --port /dev/ttyACM0 --port /dev/ttyACM1
    Scan {
        /// A serial port to try (repeat for more).
        #[arg(long, value_name = "PATH")]
        port: Vec<PathBuf>,
        /// Baud rate and response timeout.
        #[command(flatten)]
        link: LinkArgs,
    },
    /// Read properties by their dotted names; an error field is also decoded into the names
    /// of its bits. An unknown name is refused with the closest names the board has.
    ///
    /// Example: upright odrive read --port /dev/ttyACM0 vbus_voltage axis0.encoder.pos_estimate
    Read {
        /// The serial port.
        #[arg(long, value_name = "PATH")]
        port: PathBuf,
        /// Property names, e.g. axis1.controller.input_torque.
        #[arg(required = true, value_name = "ENDPOINT")]
        endpoints: Vec<String>,
        /// Baud rate and response timeout.
        #[command(flatten)]
        link: LinkArgs,
    },
    /// Write a property by its dotted name. The value is checked against the type the board
    /// declares before anything is sent (integers also as 0x.., booleans as true/false/1/0);
    /// read-only properties are refused.
    ///
    /// Example: upright odrive write --port /dev/ttyACM0 axis0.controller.config.vel_limit 20
    Write {
        /// The serial port.
        #[arg(long, value_name = "PATH")]
        port: PathBuf,
        /// Property name.
        #[arg(value_name = "ENDPOINT")]
        endpoint: String,
        /// The value.
        #[arg(allow_hyphen_values = true)]
        value: String,
        /// Baud rate and response timeout.
        #[command(flatten)]
        link: LinkArgs,
    },
    /// Decode every error field (the board's on 0.5.x; each axis's, motor's, encoder's and
    /// controller's) into the names its firmware gives the bits; with --clear, clear them
    /// (clear_errors() on 0.5.x, a 0 written to each field on 0.4.x) and read them again.
    /// Exit status 1 when errors stay set after --clear.
    ///
    /// Example: upright odrive errors --port /dev/ttyACM0 --clear
    Errors {
        /// The serial port.
        #[arg(long, value_name = "PATH")]
        port: PathBuf,
        /// Clear the errors, then show what is still set.
        #[arg(long)]
        clear: bool,
        /// Baud rate and response timeout.
        #[command(flatten)]
        link: LinkArgs,
    },
    /// Pulse one axis with a small positive current and watch its encoder: does a positive
    /// command turn it positive? With --robot, the verdict on that axis's
    /// [[backend.odrive.motors]] entry (direction, encoder_direction) and the fix to write.
    ///
    /// The axis must be idle and free of errors, and free to turn a little (lift the robot).
    /// Bounds: at most 5 A, at most 2 s, and the pulse ends once the motor turned 0.25 turn.
    /// The axis's watchdog is set to 1 s meanwhile (a host that dies stops the motor), and the
    /// axis is left idle with zero command and its settings restored, also on an error and on
    /// SIGINT/SIGTERM (exit status 130).
    ///
    /// Example: upright odrive probe --port /dev/ttyACM0 --axis 1 --robot robots/doggo.toml
    Probe {
        /// The serial port.
        #[arg(long, value_name = "PATH")]
        port: PathBuf,
        /// The axis on the board.
        #[arg(long, value_name = "N")]
        axis: usize,
        /// Motor current of the pulse, in amperes (above 0, at most 5).
        #[arg(long, default_value_t = DEFAULT_CURRENT_A, value_name = "A", allow_negative_numbers = true)]
        current: f64,
        /// Length of the pulse, in seconds (above 0, at most 2).
        #[arg(long, default_value_t = DEFAULT_DURATION_S, value_name = "S", allow_negative_numbers = true)]
        duration: f64,
        /// A robot config to judge: its [[backend.odrive.motors]] entry for this axis.
        #[arg(long, value_name = "FILE")]
        robot: Option<PathBuf>,
        /// Which of the config's boards the port is (default: the port's place in
        /// backend.odrive.ports).
        #[arg(long, value_name = "N", requires = "robot")]
        board: Option<usize>,
        /// Baud rate and response timeout.
        #[command(flatten)]
        link: LinkArgs,
    },
}

impl OdriveTool {
    /// Whether the tool drives a motor, and so must not die on SIGINT/SIGTERM but finish
    /// with the axis made safe (the others may simply be killed).
    pub fn drives_a_motor(&self) -> bool {
        matches!(self, OdriveTool::Probe { .. })
    }
}

/// Runs a bring-up tool; prints its report, or the error and exit status 1 (130 when a
/// signal stopped a probe).
pub fn odrive_command(tool: &OdriveTool, stop: &AtomicBool) -> ExitCode {
    match run(tool, stop) {
        Ok(report) => {
            print!("{report}");
            ExitCode::SUCCESS
        }
        Err(failed) => {
            let (report, error) = *failed;
            print!("{report}");
            eprintln!("upright odrive: {error}");
            ExitCode::from(if error.interrupted() { 130 } else { 1 })
        }
    }
}

/// The report, or what was reported before the failure and the failure.
fn run(tool: &OdriveTool, stop: &AtomicBool) -> Result<String, Failed> {
    let bare = |e| Box::new((String::new(), e));
    match tool {
        OdriveTool::Scan { port, link } => scan(port, link),
        OdriveTool::Read {
            port,
            endpoints,
            link,
        } => read(port, endpoints, link).map_err(bare),
        OdriveTool::Write {
            port,
            endpoint,
            value,
            link,
        } => write(port, endpoint, value, link).map_err(bare),
        OdriveTool::Errors { port, clear, link } => errors(port, *clear, link),
        OdriveTool::Probe {
            port,
            axis,
            current,
            duration,
            robot,
            board,
            link,
        } => {
            let settings = ProbeSettings::new(*axis, *current, *duration).map_err(|source| {
                bare(OdriveToolError::Probe {
                    port: port.display().to_string(),
                    source: Box::new(source),
                })
            })?;
            probe(port, &settings, robot.as_deref(), *board, link, stop).map_err(bare)
        }
    }
}

/// What was reported before a failure, and the failure (boxed: errors are large, and rare).
type Failed = Box<(String, OdriveToolError)>;

/// Opens `port` and downloads the board's endpoint JSON.
fn connect(port: &Path, link: &LinkArgs) -> Result<Client<SerialTransport>, OdriveToolError> {
    let transport =
        SerialTransport::open(&port.to_string_lossy(), link.baud).map_err(OdriveToolError::Open)?;
    let mut client = Client::new(
        transport,
        ClientConfig {
            response_timeout: Duration::from_millis(link.timeout_ms.max(1)),
            ..ClientConfig::new(Framing::Stream)
        },
    );
    client
        .connect()
        .map_err(|source| OdriveToolError::NoAnswer {
            port: port.display().to_string(),
            source,
        })?;
    Ok(client)
}

fn board_error(port: &Path) -> impl Fn(OdriveError) -> OdriveToolError + '_ {
    move |source| OdriveToolError::Board {
        port: port.display().to_string(),
        source,
    }
}

fn scan(ports: &[PathBuf], link: &LinkArgs) -> Result<String, Failed> {
    let ports = if ports.is_empty() {
        likely_ports()
    } else {
        ports.to_vec()
    };
    if ports.is_empty() {
        return Err(Box::new((String::new(), OdriveToolError::NoPorts)));
    }
    let mut report = String::new();
    let mut found = 0;
    for port in &ports {
        let line = connect(port, link)
            .and_then(|mut client| describe_board(&mut client, port).map_err(board_error(port)));
        match line {
            Ok(line) => {
                found += 1;
                report.push_str(&format!("{line}\n"));
            }
            Err(error) => report.push_str(&format!("{error}\n")),
        }
    }
    report.push_str(&format!("{found} ODrive(s) on {} port(s)\n", ports.len()));
    if found == 0 {
        let list: Vec<String> = ports.iter().map(|p| p.display().to_string()).collect();
        return Err(Box::new((
            report,
            OdriveToolError::NothingFound {
                ports: list.join(", "),
            },
        )));
    }
    Ok(report)
}

fn read(port: &Path, endpoints: &[String], link: &LinkArgs) -> Result<String, OdriveToolError> {
    let mut client = connect(port, link)?;
    let firmware = firmware_of(&client).map_err(board_error(port))?;
    let mut report = String::new();
    for name in endpoints {
        let property = client
            .table()
            .and_then(|t| t.property(name))
            .map_err(board_error(port))?;
        let value = client.read(name).map_err(board_error(port))?;
        let decoded = match (ErrorField::from_path(name), value_bits(&value)) {
            (Some(field), Some(bits)) if bits != 0 => {
                format!(" = {}", decode(firmware, field, bits).join(", "))
            }
            _ => String::new(),
        };
        report.push_str(&format!(
            "{name} = {} ({}){decoded}\n",
            format_value(&value),
            property.value_type
        ));
    }
    Ok(report)
}

fn write(port: &Path, name: &str, text: &str, link: &LinkArgs) -> Result<String, OdriveToolError> {
    let mut client = connect(port, link)?;
    let property = client
        .table()
        .and_then(|t| t.property(name))
        .map_err(board_error(port))?;
    if property.access == upright_drivers::odrive::Access::ReadOnly {
        return Err(board_error(port)(OdriveError::ReadOnly {
            name: name.to_owned(),
        }));
    }
    let value =
        parse_value(name, property.value_type, text).map_err(|source| OdriveToolError::Value {
            port: port.display().to_string(),
            source,
        })?;
    client.write(name, value).map_err(board_error(port))?;
    Ok(format!(
        "{name} <- {} ({})\n",
        format_value(&value),
        property.value_type
    ))
}

fn errors(port: &Path, clear: bool, link: &LinkArgs) -> Result<String, Failed> {
    let bare = |e| Box::new((String::new(), e));
    let mut client = connect(port, link).map_err(bare)?;
    let firmware = firmware_of(&client)
        .map_err(board_error(port))
        .map_err(bare)?;
    let shown = port.display().to_string();
    let fields = read_errors(&mut client)
        .map_err(board_error(port))
        .map_err(bare)?;
    let mut out = report(&shown, firmware, &fields);
    if !clear {
        return Ok(out);
    }
    clear_errors(&mut client, &fields)
        .map_err(board_error(port))
        .map_err(bare)?;
    let after = read_errors(&mut client)
        .map_err(board_error(port))
        .map_err(|e| Box::new((out.clone(), e)))?;
    out.push_str("after clearing:\n");
    out.push_str(&report(&shown, firmware, &after));
    let left: Vec<String> = after
        .iter()
        .filter(|f| f.bits != 0)
        .map(super::odrive_errors::FieldErrors::describe)
        .collect();
    if left.is_empty() {
        return Ok(out);
    }
    Err(Box::new((
        out,
        OdriveToolError::NotCleared {
            port: shown,
            fields: left.join("; "),
        },
    )))
}

fn probe(
    port: &Path,
    settings: &ProbeSettings,
    robot: Option<&Path>,
    board: Option<usize>,
    link: &LinkArgs,
    stop: &AtomicBool,
) -> Result<String, OdriveToolError> {
    // The config is judged before the motor moves, so a config that cannot be costs no pulse.
    let target = robot
        .map(|file| {
            let config = RobotConfig::from_path(file).map_err(|e| OdriveToolError::Config {
                file: file.display().to_string(),
                message: e.to_string(),
            })?;
            let choice = board.map_or(BoardChoice::Port(port), BoardChoice::Index);
            ConfigTarget::resolve(file, &config, choice, settings.axis)
        })
        .transpose()?;
    let mut client = connect(port, link)?;
    let outcome =
        probe_axis(&mut client, settings, stop).map_err(|source| OdriveToolError::Probe {
            port: port.display().to_string(),
            source: Box::new(source),
        })?;
    let mut report = describe(&outcome);
    report.push_str(&match target {
        Some(target) => target.advice(&outcome),
        None => generic_advice(&outcome),
    });
    report.push_str(&format!(
        "axis {} left idle with zero command (limits: {MAX_CURRENT_A} A, {MAX_DURATION_S} s, \
         {MAX_TRAVEL_TURNS} turn, watchdog {WATCHDOG_TIMEOUT_S} s)\n",
        settings.axis
    ));
    Ok(report)
}
