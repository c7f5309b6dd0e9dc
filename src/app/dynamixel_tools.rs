//! `upright dynamixel scan|read|write|probe`: bring-up of a Dynamixel bus before the loop runs
//! on it. `probe` answers the question that cost Doggo's team a week: for each wheel motor, does
//! a positive command turn its encoder positive? The backend multiplies both the command and
//! the reading by the config's `direction`, so the loop is only consistent when command and
//! encoder agree on the motor itself; `direction` then says which way is the robot's forward.

use crate::backend::FileBus;
use crate::config::RobotConfig;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;
use upright_drivers::dynamixel::control_table::{address, item};
use upright_drivers::dynamixel::device::PresentState;
use upright_drivers::dynamixel::{Master, SerialTransport, StateRead, Xm430Setup};

/// Default reply margin of `scan`: short enough that 253 silent IDs take about a second per
/// baud rate (a device on a loaded host may miss it: raise `--timeout-ms`).
pub const SCAN_MARGIN_MS: u64 = 3;
/// Reply margin of `read`, `write` and `probe`, which address devices known to be there.
pub const BRINGUP_MARGIN: Duration = Duration::from_millis(200);
/// Baud rates `scan` tries by default: the XM430's factory default, then the fast ones.
pub const SCAN_BAUDS: [u32; 5] = [57_600, 115_200, 1_000_000, 2_000_000, 4_000_000];
/// Goal PWM of the probe pulse (±885 full scale): a gentle push.
pub const PROBE_PWM: i16 = 150;
/// Sync Writes of the probe pulse, 5 ms apart: about a quarter of a second.
pub const PROBE_CYCLES: u32 = 50;

/// `upright dynamixel`.
#[derive(Clone, Debug, PartialEq, clap::Subcommand)]
pub enum DynamixelTool {
    /// Ping every ID at each baud rate and list the devices that answer.
    ///
    /// Example: upright dynamixel scan --port /dev/ttyUSB0
    Scan {
        /// The serial port.
        #[arg(long, value_name = "PATH")]
        port: PathBuf,
        /// Baud rates to try, comma-separated (default: 57600,115200,1000000,2000000,4000000).
        #[arg(long, value_delimiter = ',', value_name = "BAUD,..")]
        baud: Vec<u32>,
        /// Highest ID to ping (IDs 0..=N).
        #[arg(long, default_value_t = 252, value_name = "N")]
        max_id: u8,
        /// Reply margin per ping beyond the wire time, in milliseconds.
        #[arg(long, default_value_t = SCAN_MARGIN_MS, value_name = "MS")]
        timeout_ms: u64,
    },
    /// Read a named control-table item of one servo (names as the e-manual writes them).
    ///
    /// Example: upright dynamixel read --port /dev/ttyUSB0 --baud 1000000 --id 1 "Present Position"
    Read {
        /// The serial port.
        #[arg(long, value_name = "PATH")]
        port: PathBuf,
        /// Baud rate.
        #[arg(long, default_value_t = 57_600)]
        baud: u32,
        /// Servo ID.
        #[arg(long)]
        id: u8,
        /// Item name, e.g. "Present Position".
        item: String,
    },
    /// Write a named control-table item of one servo (range and access are checked first).
    ///
    /// Example: upright dynamixel write --port /dev/ttyUSB0 --baud 57600 --id 1 "Baud Rate" 3
    Write {
        /// The serial port.
        #[arg(long, value_name = "PATH")]
        port: PathBuf,
        /// Baud rate.
        #[arg(long, default_value_t = 57_600)]
        baud: u32,
        /// Servo ID.
        #[arg(long)]
        id: u8,
        /// Item name, e.g. "Goal PWM".
        item: String,
        /// Raw value.
        #[arg(allow_hyphen_values = true)]
        value: i64,
    },
    /// Pulse each wheel motor of a robot config gently forward and report which way its
    /// encoder turned, against the config's `direction` (lift the robot first).
    ///
    /// Example: upright dynamixel probe --robot robots/bbot.toml --port /dev/ttyUSB0
    Probe {
        /// The robot config (its backend section names the bus).
        #[arg(long, value_name = "FILE")]
        robot: PathBuf,
        /// Serial port instead of the config's backend.port.
        #[arg(long, value_name = "PATH")]
        port: Option<PathBuf>,
    },
}

/// Runs a bring-up tool; prints its report, or the error and exit status 1.
pub fn dynamixel_command(tool: &DynamixelTool) -> ExitCode {
    let result = match tool {
        DynamixelTool::Scan {
            port,
            baud,
            max_id,
            timeout_ms,
        } => scan(
            port,
            baud,
            (*max_id).min(252),
            Duration::from_millis(*timeout_ms),
        ),
        DynamixelTool::Read {
            port,
            baud,
            id,
            item,
        } => read(port, *baud, *id, item),
        DynamixelTool::Write {
            port,
            baud,
            id,
            item,
            value,
        } => write(port, *baud, *id, item, *value),
        DynamixelTool::Probe { robot, port } => probe(robot, port.as_deref()),
    };
    match result {
        Ok(report) => {
            print!("{report}");
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("upright dynamixel: {message}");
            ExitCode::from(1)
        }
    }
}

fn open(port: &Path, baud: u32, margin: Duration) -> Result<Master<SerialTransport>, String> {
    let transport = SerialTransport::open(&port.to_string_lossy(), baud)
        .map_err(|e| format!("{}: {e}", port.display()))?;
    if let Some(warning) = transport.latency_timer().warning() {
        eprintln!("warning: {warning}");
    }
    let link = transport.link(Duration::from_micros(500));
    Ok(Master::new(transport, link).with_margin(margin))
}

fn scan(port: &Path, bauds: &[u32], max_id: u8, margin: Duration) -> Result<String, String> {
    let bauds = if bauds.is_empty() {
        &SCAN_BAUDS[..]
    } else {
        bauds
    };
    let mut report = String::new();
    let mut found = 0;
    for &baud in bauds {
        let mut master = open(port, baud, margin)?;
        for id in 0..=max_id {
            if let Ok(ping) = master.ping(id) {
                found += 1;
                report.push_str(&format!(
                    "{baud:>8} baud  ID {id:>3}  model {} firmware {}\n",
                    ping.model_number, ping.firmware_version
                ));
            }
        }
    }
    report.push_str(&format!(
        "{found} device(s) on {} at {} baud rate(s)\n",
        port.display(),
        bauds.len()
    ));
    Ok(report)
}

fn read(port: &Path, baud: u32, id: u8, name: &str) -> Result<String, String> {
    let item = item(name).map_err(|e| e.to_string())?;
    let value = open(port, baud, BRINGUP_MARGIN)?
        .read_item(id, item)
        .map_err(|e| format!("ID {id}, {}: {e}", item.name))?;
    Ok(format!(
        "ID {id} {} = {value} ({:?})\n",
        item.name, item.unit
    ))
}

fn write(port: &Path, baud: u32, id: u8, name: &str, value: i64) -> Result<String, String> {
    let item = item(name).map_err(|e| e.to_string())?;
    open(port, baud, BRINGUP_MARGIN)?
        .write_item(id, item, value)
        .map_err(|e| format!("ID {id}, {}: {e}", item.name))?;
    Ok(format!("ID {id} {} <- {value}\n", item.name))
}

/// The encoder ticks a wheel turned during a forward pulse, and what that says.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeResult {
    /// The servo.
    pub id: u8,
    /// Present Position after minus before the pulse (ticks, 4096 a turn).
    pub ticks: i64,
    /// The config's direction for this wheel (±1).
    pub configured: f64,
}

impl ProbeResult {
    /// +1 when positive PWM turned the encoder forward, -1 backward, 0 when it did not move.
    pub fn measured(&self) -> i64 {
        self.ticks.signum()
    }

    /// Whether the servo's own convention (positive PWM, positive ticks) is consistent, so
    /// that the config's direction alone sets the model's sign.
    pub fn consistent(&self) -> bool {
        self.measured() == 1
    }
}

fn probe(robot: &Path, port: Option<&Path>) -> Result<String, String> {
    let config = RobotConfig::from_path(robot).map_err(|e| e.to_string())?;
    let bus = FileBus::from_robot(&config).map_err(|e| format!("{}: {e}", robot.display()))?;
    let wheel_ids = bus.drive_ids();
    let directions: Vec<f64> = bus
        .servos
        .iter()
        .filter(|s| s.actuator.is_some())
        .map(|s| s.direction)
        .collect();
    let port = port
        .map(Path::to_path_buf)
        .or_else(|| config.backend.port.as_ref().map(PathBuf::from))
        .ok_or("no port: --port PATH or backend.port in the config")?;
    let mut master = open(
        &port,
        config.backend.baud.unwrap_or(1_000_000),
        BRINGUP_MARGIN,
    )?;
    let setup = Xm430Setup::default();
    setup
        .apply(&mut master, &wheel_ids)
        .map_err(|e| format!("setup of the wheels {wheel_ids:?}: {e}"))?;
    let mut report = String::new();
    for (wheel, (&id, &configured)) in wheel_ids.iter().zip(&directions).enumerate() {
        let result = probe_wheel(&mut master, &wheel_ids, wheel, id, configured);
        let result = result.map_err(|e| format!("probe of ID {id}: {e}"))?;
        report.push_str(&describe(&result));
    }
    upright_drivers::dynamixel::xm430_setup::shutdown(&mut master, &wheel_ids)
        .map_err(|e| format!("torque off: {e}"))?;
    Ok(report)
}

/// Pulses wheel `wheel` (servo `id`) forward while the other wheels hold Goal PWM 0.
fn probe_wheel(
    master: &mut Master<SerialTransport>,
    wheels: &[u8],
    wheel: usize,
    id: u8,
    configured: f64,
) -> Result<ProbeResult, upright_drivers::dynamixel::Error> {
    let position = |master: &mut Master<SerialTransport>| {
        let mut present = [PresentState::default()];
        master
            .read_present(&[id], &mut present, StateRead::Sync)
            .map(|()| i64::from(present[0].position))
    };
    let before = position(master)?;
    let mut goals = vec![0i16; wheels.len()];
    goals[wheel] = PROBE_PWM;
    for _ in 0..PROBE_CYCLES {
        master.write_goal_pwm(wheels, &goals)?;
        std::thread::sleep(Duration::from_millis(5));
    }
    master.write_goal_pwm(wheels, &vec![0; wheels.len()])?;
    master.write(id, address::GOAL_PWM, &0i16.to_le_bytes())?;
    let after = position(master)?;
    Ok(ProbeResult {
        id,
        ticks: after - before,
        configured,
    })
}

fn describe(r: &ProbeResult) -> String {
    let turned = match r.measured() {
        1 => "forward (positive ticks)",
        -1 => "backward (negative ticks)",
        _ => "not at all: is torque on, is the wheel free, is the PWM limit above the pulse?",
    };
    let verdict =
        match r.measured() {
            0 => "cannot tell".to_string(),
            1 => format!(
            "command and encoder agree; with direction = {} a positive model input drives it {}",
            r.configured,
            if r.configured > 0.0 { "forward" } else { "backward" }
        ),
            _ => "MISMATCH: command and encoder disagree on this motor; the loop would feed back \
              with the wrong sign (check the servo's Drive Mode, address 10)"
                .to_string(),
        };
    format!(
        "ID {:>3}: +{PROBE_PWM} PWM for {PROBE_CYCLES} cycles turned the encoder {turned}, {} ticks; {verdict}\n",
        r.id, r.ticks
    )
}
