//! Any robot file's ODrive boards as the loop's [`Hardware`], over one [`Client`] per board
//! (the boards' serial ports, or the pseudo-terminals of `upright emulate --robot FILE`).
//!
//! The file binds each actuator to a board and axis (`[[backend.odrive.motors]]`) and may read
//! a joint through the encoder input of an axis that drives nothing (`[[backend.encoders]]`
//! with `board` and `axis`: the reaction wheel's pivot). Setup downloads each board's endpoint
//! JSON, checks the firmware family against the file, and arms every driving axis in
//! current/torque control at zero command (state read back). Each cycle every board runs its
//! read batch (every axis's `pos_estimate`, `vel_estimate`) and its write batch (every axis's
//! command), as the Doggo backend does ([`super::odrive_axes`]). Nothing is retried: a lost
//! reply is an error, which the runner turns into the safe command and the end of the run.
//!
//! Units and directions: the loop's commands are currents (A) per actuator, after the
//! controller's scale and direction, about the actuator's `hold_current`: each is clipped at
//! the actuator's limit and the hold added here; each motor gets its own `direction` times that,
//! as `current_setpoint` (A) on 0.4.x or `input_torque` (N·m, times the actuator's torque
//! constant) on 0.5.x. Encoders read rad and rad/s, signed by their direction.

use super::file_bus::Register;
use super::odrive_axes::{arm_axis, cycle_batches, idle_board, ArmError, Board};
use crate::config::{Quantity, RobotConfig};
use std::f64::consts::TAU;
use std::time::Instant;
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_drivers::odrive::{
    AxisSignal, Client, ClientConfig, FirmwareVersion, OdriveError, Transport,
};
use upright_sim::motor_odrive::AMPS_PER_NM;

/// One axis of a board the file uses.
#[derive(Clone, Debug, PartialEq)]
pub struct OdriveAxis {
    /// Board index.
    pub board: usize,
    /// Axis on the board.
    pub axis: usize,
    /// The URDF joint its encoder reads.
    pub joint: String,
    /// The actuator it drives; `None`: an encoder input only.
    pub actuator: Option<usize>,
    /// `1` or `-1`: the motor's positive current against the actuator's positive command.
    pub direction: f64,
    /// `1` or `-1`: the encoder's positive count against the joint's positive angle.
    pub encoder_direction: f64,
}

/// A robot file's ODrive boards as plain data.
#[derive(Clone, Debug, PartialEq)]
pub struct FileOdriveBus {
    /// Firmware family of every board.
    pub firmware: FirmwareVersion,
    /// Serial port of each board, in board order.
    pub ports: Vec<String>,
    /// Every axis used: driving ones, then encoder inputs.
    pub axes: Vec<OdriveAxis>,
    /// Per sensor: the axis (index into `axes`) and what it reads.
    pub sensors: Vec<(usize, Register)>,
    /// Per actuator: its limit (A) and torque constant (N·m/A).
    pub actuators: Vec<(f64, f64)>,
    /// Per actuator: the `hold_current` (A) added to its every enabled command.
    pub holds: Vec<f64>,
}

impl FileOdriveBus {
    /// The boards `config` declares, or what is missing (a `key: why` text).
    pub fn from_robot(config: &RobotConfig) -> Result<Self, String> {
        let odrive = config
            .backend
            .odrive
            .as_ref()
            .ok_or("backend.odrive: the file declares no ODrive boards")?;
        let firmware: FirmwareVersion = odrive
            .firmware
            .parse()
            .map_err(|e| format!("backend.odrive.firmware: {e}"))?;
        let mut axes = Vec::new();
        for m in &odrive.motors {
            let key = format!("backend.odrive.motors.{}", m.name);
            let i = config
                .actuators
                .iter()
                .position(|a| a.name == m.actuator)
                .ok_or(format!(
                    "{key}.actuator: `{}` is not an actuator",
                    m.actuator
                ))?;
            let joint = config.actuators[i]
                .joint
                .clone()
                .ok_or(format!("actuators.{}.joint: names no joint", m.actuator))?;
            axes.push(OdriveAxis {
                board: m.board,
                axis: m.axis,
                joint,
                actuator: Some(i),
                direction: f64::from(m.direction),
                encoder_direction: f64::from(m.encoder_direction),
            });
        }
        let motors = &odrive.motors;
        let shared = motors.iter().enumerate().find_map(|(i, m)| {
            let same =
                |o: &&upright_robot::OdriveMotorConfig| (o.board, o.axis) == (m.board, m.axis);
            motors[..i].iter().find(same).map(|o| (m, o))
        });
        if let Some((m, o)) = shared {
            return Err(format!(
                "backend.odrive.motors.{}: board {} axis {} already drives motor `{}`",
                m.name, m.board, m.axis, o.name
            ));
        }
        if let Some(a) = config
            .actuators
            .iter()
            .find(|a| !odrive.motors.iter().any(|m| m.actuator == a.name))
        {
            return Err(format!(
                "actuators.{}: no [[backend.odrive.motors]] entry drives it",
                a.name
            ));
        }
        for e in &config.backend.encoders {
            if let (Some(board), Some(axis)) = (e.board, e.axis) {
                axes.push(OdriveAxis {
                    board,
                    axis,
                    joint: e.joint.clone(),
                    actuator: None,
                    direction: 1.0,
                    encoder_direction: f64::from(e.direction),
                });
            }
        }
        let sensors = config
            .sensors
            .iter()
            .map(|s| sensor_axis(config, &axes, s))
            .collect::<Result<_, _>>()?;
        let actuators = config
            .actuators
            .iter()
            .map(|a| (a.limit, a.torque_constant.unwrap_or(1.0 / AMPS_PER_NM)))
            .collect();
        Ok(Self {
            firmware,
            ports: odrive.ports.clone(),
            axes,
            sensors,
            actuators,
            holds: config.actuators.iter().map(|a| a.hold_current).collect(),
        })
    }

    /// The axes of board `board` that drive a motor.
    pub fn driven_axes(&self, board: usize) -> Vec<usize> {
        self.axes
            .iter()
            .filter(|a| a.board == board && a.actuator.is_some())
            .map(|a| a.axis)
            .collect()
    }
}

/// The axis and register behind sensor `s`: the axis on the joint of the state it measures.
fn sensor_axis(
    config: &RobotConfig,
    axes: &[OdriveAxis],
    s: &crate::config::SensorConfig,
) -> Result<(usize, Register), String> {
    let key = format!("sensors.{}.state", s.name);
    let state = s.state.and_then(|i| config.states.get(i)).ok_or(format!(
        "{key}: the ODrive backend reads each sensor from the joint of a named state"
    ))?;
    let register = match state.quantity {
        Quantity::Position => Register::Position,
        Quantity::Velocity => Register::Velocity,
        Quantity::Voltage => {
            return Err(format!("{key}: no ODrive endpoint holds a voltage state"))
        }
    };
    let joint = state.joint.as_deref().unwrap_or_default();
    let axis = axes.iter().position(|a| a.joint == joint).ok_or(format!(
        "{key}: no ODrive axis reads joint `{joint}` (a motor, or a [[backend.encoders]] entry with board and axis)"
    ))?;
    Ok((axis, register))
}

/// What went wrong on a robot file's ODrive boards.
#[derive(Debug, thiserror::Error)]
pub enum FileOdriveError {
    /// A request failed on a board.
    #[error("board {board}: {during}: {source}")]
    Board {
        /// The board.
        board: usize,
        /// What was being done.
        during: String,
        /// The client's error.
        source: OdriveError,
    },
    /// A board runs another firmware family than the file says.
    #[error(
        "board {board}: firmware {actual}, the file says {expected} (backend.odrive.firmware)"
    )]
    Firmware {
        /// The board.
        board: usize,
        /// What it reported.
        actual: String,
        /// What the file says.
        expected: String,
    },
    /// An axis did not enter closed-loop control.
    #[error("board {board} axis {axis}: state {actual} after the request, expected closed loop")]
    NotArmed {
        /// The board.
        board: usize,
        /// The axis.
        axis: usize,
        /// Its state.
        actual: u8,
    },
    /// The loop's frames or the transports do not match the file.
    #[error("{0}")]
    Size(String),
}

/// A robot file's ODrive boards.
pub struct FileOdrive<T: Transport> {
    boards: Vec<Board<T>>,
    bus: FileOdriveBus,
    shut_down: bool,
    epoch: Instant,
}

impl<T: Transport> FileOdrive<T> {
    /// Sets up every board of `bus`, one transport per board in board order.
    pub fn connect(
        transports: Vec<T>,
        bus: FileOdriveBus,
        client_config: &ClientConfig,
    ) -> Result<Self, FileOdriveError> {
        if transports.len() != bus.ports.len() {
            return Err(FileOdriveError::Size(format!(
                "{} boards in backend.odrive.ports, {} transports given",
                bus.ports.len(),
                transports.len()
            )));
        }
        let mut boards: Vec<Board<T>> = Vec::with_capacity(transports.len());
        for (index, transport) in transports.into_iter().enumerate() {
            match setup_board(Client::new(transport, client_config.clone()), index, &bus) {
                Ok(board) => boards.push(board),
                Err(e) => {
                    for (armed, board) in boards.iter_mut().enumerate() {
                        let _ = idle_board(board, bus.firmware, &bus.driven_axes(armed));
                    }
                    return Err(e);
                }
            }
        }
        Ok(Self {
            boards,
            bus,
            shut_down: false,
            epoch: Instant::now(),
        })
    }

    /// Zero command and idle on every driving axis; every board is tried, the first error
    /// returned.
    pub fn shutdown(&mut self) -> Result<(), FileOdriveError> {
        self.shut_down = true;
        let mut first = None;
        for (index, board) in self.boards.iter_mut().enumerate() {
            if let Err(source) = idle_board(board, self.bus.firmware, &self.bus.driven_axes(index))
            {
                first.get_or_insert(FileOdriveError::Board {
                    board: index,
                    during: "idling".into(),
                    source,
                });
            }
        }
        first.map_or(Ok(()), Err)
    }
}

fn setup_board<T: Transport>(
    mut client: Client<T>,
    index: usize,
    bus: &FileOdriveBus,
) -> Result<Board<T>, FileOdriveError> {
    let wire = |during: &str| {
        let during = during.to_owned();
        move |source| FileOdriveError::Board {
            board: index,
            during,
            source,
        }
    };
    client
        .connect()
        .map_err(wire("download of the endpoint JSON"))?;
    if client.firmware() != Some(bus.firmware) {
        return Err(FileOdriveError::Firmware {
            board: index,
            actual: client
                .firmware()
                .map_or_else(|| "unknown".into(), |f| f.to_string()),
            expected: bus.firmware.to_string(),
        });
    }
    let axes = bus
        .axes
        .iter()
        .filter(|a| a.board == index)
        .map(|a| a.axis + 1)
        .max()
        .unwrap_or(0)
        .max(1);
    let table = client.table().map_err(wire("endpoint table"))?;
    let (reads, read_slots, writes, write_slots) =
        cycle_batches(table, bus.firmware, axes).map_err(wire("cycle batches"))?;
    let mut units_per_turn = vec![1.0; axes];
    for a in bus.axes.iter().filter(|a| a.board == index) {
        let units = if a.actuator.is_some() {
            arm_axis(&mut client, bus.firmware, a.axis).map_err(|e| match e {
                ArmError::Wire(source) => FileOdriveError::Board {
                    board: index,
                    during: format!("arming axis {}", a.axis),
                    source,
                },
                ArmError::NotArmed(actual) => FileOdriveError::NotArmed {
                    board: index,
                    axis: a.axis,
                    actual,
                },
            })?
        } else {
            encoder_units(&mut client, bus.firmware, a.axis)
                .map_err(wire("reading an encoder's counts per turn"))?
        };
        units_per_turn[a.axis] = units;
    }
    Ok(Board {
        client,
        reads,
        read_slots,
        writes,
        write_slots,
        units_per_turn,
        commands: vec![0.0; axes],
        fresh: false,
    })
}

/// Encoder units per turn of an axis that drives nothing: 1 on 0.5.x (turns), `cpr` on 0.4.x.
fn encoder_units<T: Transport>(
    client: &mut Client<T>,
    firmware: FirmwareVersion,
    axis: usize,
) -> Result<f64, OdriveError> {
    match firmware {
        FirmwareVersion::V0_5 => Ok(1.0),
        FirmwareVersion::V0_4 => {
            let name = firmware
                .axis_path(axis, AxisSignal::EncoderCpr)
                .unwrap_or_default();
            Ok(client.read(&name)?.as_f64())
        }
    }
}

impl<T: Transport, const NY: usize, const NU: usize> Hardware<NY, NU> for FileOdrive<T> {
    type Error = FileOdriveError;

    /// Every board's read batch; every channel fresh when it succeeds.
    fn read(&mut self, sensors: &mut SensorFrame<NY>) -> Result<(), FileOdriveError> {
        if self.bus.sensors.len() != NY {
            return Err(FileOdriveError::Size(format!(
                "the loop has {NY} sensors, the file {}",
                self.bus.sensors.len()
            )));
        }
        for (index, board) in self.boards.iter_mut().enumerate() {
            board.run_reads().map_err(|source| FileOdriveError::Board {
                board: index,
                during: "reading the encoders".into(),
                source,
            })?;
        }
        for (i, &(a, register)) in self.bus.sensors.iter().enumerate() {
            let axis = &self.bus.axes[a];
            let board = &self.boards[axis.board];
            let reading = board.reading(axis.axis).unwrap_or_default();
            let units = board.units_per_turn[axis.axis];
            let raw = match register {
                Register::Position => f64::from(reading.position),
                Register::Velocity => f64::from(reading.velocity),
            };
            sensors.values[i] = axis.encoder_direction * raw / units * TAU;
            sensors.fresh[i] = true;
        }
        sensors.stamp_ns = u64::try_from(self.epoch.elapsed().as_nanos()).unwrap_or(u64::MAX);
        Ok(())
    }

    /// Every board's write batch: each driving axis's command, zero on the others.
    fn write(&mut self, command: &CommandFrame<NU>) -> Result<(), FileOdriveError> {
        if self.bus.actuators.len() != NU {
            return Err(FileOdriveError::Size(format!(
                "the loop has {NU} actuators, the file {}",
                self.bus.actuators.len()
            )));
        }
        for board in &mut self.boards {
            board.commands.fill(0.0);
        }
        if command.enable && !self.shut_down {
            for axis in &self.bus.axes {
                let Some(i) = axis.actuator else { continue };
                let (limit, kt) = self.bus.actuators[i];
                // The drive carries the hold on top of the loop's command, which the limit
                // bounds (the board's own current limit must allow limit + |hold|).
                let hold = self.bus.holds.get(i).copied().unwrap_or(0.0);
                let current = axis.direction * (command.values[i].clamp(-limit, limit) + hold);
                let value = match self.bus.firmware {
                    FirmwareVersion::V0_5 => current * kt,
                    FirmwareVersion::V0_4 => current,
                };
                if let Some(slot) = self.boards[axis.board].commands.get_mut(axis.axis) {
                    // NaN becomes 0 in the float cast's saturation only for ints: keep it out.
                    *slot = if value.is_finite() { value as f32 } else { 0.0 };
                }
            }
        }
        for (index, board) in self.boards.iter_mut().enumerate() {
            board
                .run_writes()
                .map_err(|source| FileOdriveError::Board {
                    board: index,
                    during: "writing the commands".into(),
                    source,
                })?;
        }
        Ok(())
    }
}

impl<T: Transport> Drop for FileOdrive<T> {
    /// Zero command and idle if [`FileOdrive::shutdown`] was not called.
    fn drop(&mut self) {
        if !self.shut_down {
            let _ = self.shutdown();
        }
    }
}
