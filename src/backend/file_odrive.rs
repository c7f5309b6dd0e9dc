//! Any robot file's ODrive boards as the loop's [`Hardware`], over one [`Client`] per board
//! (the boards' serial ports, or the pseudo-terminals of `upright emulate --robot FILE`).
//!
//! The file binds each actuator to a board and axis (`[[backend.odrive.motors]]`) and may read
//! a joint through the encoder input of an axis that drives nothing (`[[backend.encoders]]`
//! with `board` and `axis`: the reaction wheel's pivot). Setup downloads each board's endpoint
//! JSON, checks the firmware family against the file, and arms every driving axis in
//! current/torque control at zero command (state read back). Each cycle every board runs its
//! read batch (every axis's `pos_estimate`, `vel_estimate`) and its write batch (every axis's
//! command, [`super::odrive_axes`]), then drains the MoCap radio when a sensor reads a link's
//! pitch from it (`backend.odrive.mocap_port`, `mocap_body_id`). Nothing is retried: a lost
//! reply makes that board's channels stale this cycle (they keep their last value, the
//! estimator predicts through the gap and the safety layer's stale-sensor watchdog decides);
//! only [`super::lost_reply_limit`] consecutive cycles with a loss end the run
//! ([`FileOdriveError::BoardsSilent`]). A cycle without a new intact MoCap sample of the body
//! leaves its channel stale. With `backend.imu_id` a body IMU on its own Dynamixel bus
//! ([`super::odrive_body_imu`]) gives the link's pitch and gyro instead of the radio, fresh when
//! its Sample Count moved.
//!
//! Units and directions: the loop's commands are currents (A) per actuator, after the
//! controller's scale and direction, about the actuator's `hold_current`: each is clipped at
//! the actuator's limit and the hold added here; each motor gets its own `direction` times that,
//! as `current_setpoint` (A) on 0.4.x or `input_torque` (N·m, times the actuator's torque
//! constant) on 0.5.x. Encoders read rad and rad/s, signed by their direction; a joint driven
//! by several motors (a mirrored pair of legs, each with its own directions) reads the mean of
//! their encoders, fresh when every one was read.

use super::file_bus::{ImuReading, Register};
use super::file_dynamixel::imu_value;
use super::lost_replies::LostReplies;
use super::mocap_stream::MocapStream;
use super::odrive_axes::{idle_board, setup_board as setup_board_axes, AxisUse, Board, SetupError};
use super::odrive_body_imu::BodyImu;
use crate::config::{Quantity, RobotConfig};
use std::f64::consts::TAU;
use std::time::Instant;
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_drivers::dynamixel::ImuState;
use upright_drivers::odrive::mocap::MocapStats;
use upright_drivers::odrive::{Client, ClientConfig, FirmwareVersion, OdriveError, Transport};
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

/// Where one sensor's reading comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum OdriveSource {
    /// The mean of these axes' encoders (indices into [`FileOdriveBus::axes`]): every axis on
    /// the joint the sensor's state names.
    Encoders(Vec<usize>, Register),
    /// The pitch of the MoCap radio's rigid body (a sensor of a link's pitch).
    Mocap,
    /// A reading of the body IMU (`backend.imu_id`): a link's pitch or its gyro.
    Imu(ImuReading),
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
    /// Per sensor: where its reading comes from.
    pub sensors: Vec<OdriveSource>,
    /// Per actuator: its limit (A) and torque constant (N·m/A).
    pub actuators: Vec<(f64, f64)>,
    /// Per actuator: the `hold_current` (A) added to its every enabled command.
    pub holds: Vec<f64>,
    /// Serial port of the MoCap radio, if the file names one.
    pub mocap_port: Option<String>,
    /// Rigid-body id of the body in the MoCap stream.
    pub mocap_body_id: u8,
    /// Consecutive cycles with a lost reply after which the boards are taken for gone.
    pub lost_reply_limit: u32,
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
            // A sign, not a gain: a 2 would drive the motor at twice the loop's current.
            for (what, sign) in [
                ("direction", m.direction),
                ("encoder_direction", m.encoder_direction),
            ] {
                if sign != 1 && sign != -1 {
                    return Err(format!("{key}.{what}: {sign}, expected 1 or -1"));
                }
            }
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
            mocap_port: odrive.mocap_port.clone(),
            mocap_body_id: odrive.mocap_body_id,
            lost_reply_limit: super::lost_reply_limit(config),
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

    /// Whether a sensor reads the MoCap radio.
    pub fn reads_mocap(&self) -> bool {
        self.sensors.contains(&OdriveSource::Mocap)
    }

    /// Whether a sensor reads the body IMU (`backend.imu_id`).
    pub fn reads_imu(&self) -> bool {
        self.sensors
            .iter()
            .any(|s| matches!(s, OdriveSource::Imu(_)))
    }
}

/// Where sensor `s` reads: every axis on the joint of the state it measures (their mean), the
/// body IMU for a link's pitch, rate or a gyro when the file gives `backend.imu_id`, else the
/// MoCap radio for a link's pitch.
fn sensor_axis(
    config: &RobotConfig,
    axes: &[OdriveAxis],
    s: &crate::config::SensorConfig,
) -> Result<OdriveSource, String> {
    let imu = config.backend.imu_id.is_some();
    if let (true, Some(_), Some(axis)) = (imu, &s.link, s.gyro_axis) {
        return Ok(OdriveSource::Imu(ImuReading::Gyro(axis.index())));
    }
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
    if state.link.is_some() {
        return match register {
            Register::Position if imu => Ok(OdriveSource::Imu(ImuReading::Pitch)),
            Register::Velocity if imu => Ok(OdriveSource::Imu(ImuReading::Gyro(1))),
            Register::Position => Ok(OdriveSource::Mocap),
            Register::Velocity => Err(format!(
                "{key}: the MoCap radio gives a link's pitch, not its rate (a body IMU, backend.imu_id, gives both)"
            )),
        };
    }
    let joint = state.joint.as_deref().unwrap_or_default();
    let on_joint: Vec<usize> = (0..axes.len())
        .filter(|&i| axes[i].joint == joint)
        .collect();
    if on_joint.is_empty() {
        return Err(format!(
            "{key}: no ODrive axis reads joint `{joint}` (a motor, or a [[backend.encoders]] entry with board and axis)"
        ));
    }
    Ok(OdriveSource::Encoders(on_joint, register))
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
    /// Reading the MoCap radio failed (an I/O error of its port, not a timeout).
    #[error("MoCap stream: {source}")]
    Mocap {
        /// The transport's error.
        source: OdriveError,
    },
    /// The body IMU (`backend.imu_id`) is missing or failed (not a lost reply).
    #[error("{0}")]
    Imu(String),
    /// Replies were lost on too many consecutive cycles: a board or its link is gone.
    #[error("{cycles} consecutive cycles lost a reply (limit {limit}); last: {last}")]
    BoardsSilent {
        /// Consecutive cycles with a loss.
        cycles: u32,
        /// The limit.
        limit: u32,
        /// The last loss.
        last: Box<FileOdriveError>,
    },
}

impl FileOdriveError {
    /// Whether a cycle lost a reply to the wire (none in time, or one of the wrong size):
    /// tolerated for a while, anything else is not.
    pub fn is_lost_reply(&self) -> bool {
        matches!(
            self,
            Self::Board {
                source: OdriveError::Timeout { .. } | OdriveError::ResponseLength { .. },
                ..
            }
        )
    }
}

/// A robot file's ODrive boards, and its MoCap radio if a sensor reads it.
pub struct FileOdrive<T: Transport, M: Transport = T> {
    boards: Vec<Board<T>>,
    mocap: Option<MocapStream<M>>,
    /// The body IMU and its last state block, if a sensor reads it.
    imu: Option<(Box<dyn BodyImu>, ImuState)>,
    bus: FileOdriveBus,
    /// A write batch of this cycle lost its acks.
    write_lost: bool,
    lost: LostReplies<FileOdriveError>,
    shut_down: bool,
    epoch: Instant,
}

impl<T: Transport> FileOdrive<T, T> {
    /// Sets up every board of `bus`, one transport per board in board order (no MoCap radio).
    pub fn connect(
        transports: Vec<T>,
        bus: FileOdriveBus,
        client_config: &ClientConfig,
    ) -> Result<Self, FileOdriveError> {
        Self::connect_with_mocap(transports, None, bus, client_config)
    }
}

impl<T: Transport, M: Transport> FileOdrive<T, M> {
    /// Sets up every board of `bus`, one transport per board in board order, and reads the
    /// MoCap radio from `mocap` (needed when a sensor reads a link's pitch).
    pub fn connect_with_mocap(
        transports: Vec<T>,
        mocap: Option<M>,
        bus: FileOdriveBus,
        client_config: &ClientConfig,
    ) -> Result<Self, FileOdriveError> {
        Self::connect_with_sensors(transports, mocap, None, bus, client_config)
    }

    /// [`Self::connect_with_mocap`], and reads the body IMU from `imu` (needed when the file
    /// gives `backend.imu_id` and a sensor reads a link).
    pub fn connect_with_sensors(
        transports: Vec<T>,
        mocap: Option<M>,
        imu: Option<Box<dyn BodyImu>>,
        bus: FileOdriveBus,
        client_config: &ClientConfig,
    ) -> Result<Self, FileOdriveError> {
        if bus.reads_imu() && imu.is_none() {
            return Err(FileOdriveError::Imu(
                "a sensor reads a link from the body IMU (backend.imu_id): give the IMU's bus"
                    .into(),
            ));
        }
        if bus.reads_mocap() && mocap.is_none() {
            return Err(FileOdriveError::Size(
                "a sensor reads a link's pitch from the MoCap radio: give its port (--mocap-port or backend.odrive.mocap_port)".into(),
            ));
        }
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
            mocap: mocap.map(|m| MocapStream::new(m, bus.mocap_body_id)),
            imu: imu.map(|i| (i, ImuState::default())),
            lost: LostReplies::new(bus.lost_reply_limit),
            bus,
            write_lost: false,
            shut_down: false,
            epoch: Instant::now(),
        })
    }

    /// The boards' layout in use.
    pub fn bus(&self) -> &FileOdriveBus {
        &self.bus
    }

    /// The client of board `board`.
    pub fn client(&self, board: usize) -> Option<&Client<T>> {
        self.boards.get(board).map(|b| &b.client)
    }

    /// The client of board `board`, mutably (its transport, diagnostics between runs).
    pub fn client_mut(&mut self, board: usize) -> Option<&mut Client<T>> {
        self.boards.get_mut(board).map(|b| &mut b.client)
    }

    /// The MoCap stream, mutably, if a sensor reads it.
    pub fn mocap_mut(&mut self) -> Option<&mut MocapStream<M>> {
        self.mocap.as_mut()
    }

    /// The MoCap decoder's counters (samples, packets lost, corrupted), if it is read.
    pub fn mocap_stats(&self) -> Option<MocapStats> {
        self.mocap.as_ref().map(MocapStream::stats)
    }

    /// Replies lost since connect (one per board batch that timed out).
    pub fn lost_replies(&self) -> u64 {
        self.lost.total()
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
    client: Client<T>,
    index: usize,
    bus: &FileOdriveBus,
) -> Result<Board<T>, FileOdriveError> {
    let on_board: Vec<&OdriveAxis> = bus.axes.iter().filter(|a| a.board == index).collect();
    let axes = on_board
        .iter()
        .map(|a| a.axis + 1)
        .max()
        .unwrap_or(0)
        .max(1);
    let used: Vec<AxisUse> = on_board
        .iter()
        .map(|a| AxisUse {
            axis: a.axis,
            driven: a.actuator.is_some(),
            step: format!("arming axis {}", a.axis),
        })
        .collect();
    setup_board_axes(client, bus.firmware, axes, &used).map_err(|e| match e {
        SetupError::Wire { step, source } => FileOdriveError::Board {
            board: index,
            during: step,
            source,
        },
        SetupError::Firmware(actual) => FileOdriveError::Firmware {
            board: index,
            actual,
            expected: bus.firmware.to_string(),
        },
        SetupError::NotArmed { axis, actual } => FileOdriveError::NotArmed {
            board: index,
            axis,
            actual,
        },
    })
}

impl<T: Transport, M: Transport> FileOdrive<T, M> {
    /// Runs every board's read batch; a lost reply makes that board stale. Counts the cycle
    /// (this read and the last write) as lost if anything was.
    fn read_boards(&mut self) -> Result<(), FileOdriveError> {
        let mut complete = !self.write_lost;
        self.write_lost = false;
        for index in 0..self.boards.len() {
            let result = self.boards[index]
                .run_reads()
                .map_err(|source| FileOdriveError::Board {
                    board: index,
                    during: "reading the encoders".into(),
                    source,
                });
            let fresh = self
                .lost
                .tolerate(result, FileOdriveError::is_lost_reply)?
                .is_some();
            self.boards[index].fresh = fresh;
            complete &= fresh;
        }
        self.lost
            .end_cycle(complete)
            .map_err(|gone| FileOdriveError::BoardsSilent {
                cycles: gone.cycles,
                limit: gone.limit,
                last: Box::new(
                    gone.last
                        .unwrap_or(FileOdriveError::Size("no reply recorded".into())),
                ),
            })
    }

    /// The mean reading (rad or rad/s) of `axes`, if every one of their boards answered.
    fn encoders(&self, axes: &[usize], register: Register) -> Option<f64> {
        let mut sum = 0.0;
        for &a in axes {
            let axis = self.bus.axes.get(a)?;
            let board = self.boards.get(axis.board).filter(|b| b.fresh)?;
            let reading = board.reading(axis.axis)?;
            let units = *board.units_per_turn.get(axis.axis)?;
            let raw = match register {
                Register::Position => f64::from(reading.position),
                Register::Velocity => f64::from(reading.velocity),
            };
            sum += axis.encoder_direction * raw / units * TAU;
        }
        Some(sum / axes.len().max(1) as f64)
    }

    /// Each driving axis's command for the loop's `command` (zero when disabled or NaN).
    fn set_commands<const NU: usize>(&mut self, command: &CommandFrame<NU>) {
        for board in &mut self.boards {
            board.commands.fill(0.0);
        }
        if !command.enable || self.shut_down {
            return;
        }
        for axis in &self.bus.axes {
            let Some(i) = axis.actuator else { continue };
            let (limit, kt) = self.bus.actuators[i];
            // The drive carries the hold on top of the loop's command, which the limit bounds
            // (the board's own current limit must allow limit + |hold|).
            // A NaN command is no command: the axis gets the hold alone.
            let hold = self.bus.holds.get(i).copied().unwrap_or(0.0);
            let asked = command.values[i];
            let asked = if asked.is_nan() { 0.0 } else { asked };
            let current = axis.direction * (asked.clamp(-limit, limit) + hold);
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
}

impl<T: Transport, M: Transport, const NY: usize, const NU: usize> Hardware<NY, NU>
    for FileOdrive<T, M>
{
    type Error = FileOdriveError;

    /// Every board's read batch, then the newest MoCap sample. An encoder channel is fresh when
    /// every board of its joint answered, the MoCap one when an intact sample of the body
    /// arrived since the last read; a stale channel keeps its last value.
    fn read(&mut self, sensors: &mut SensorFrame<NY>) -> Result<(), FileOdriveError> {
        if self.bus.sensors.len() != NY {
            return Err(FileOdriveError::Size(format!(
                "the loop has {NY} sensors, the file {}",
                self.bus.sensors.len()
            )));
        }
        self.read_boards()?;
        let pitch = match self.mocap.as_mut() {
            Some(mocap) => mocap
                .poll()
                .map_err(|source| FileOdriveError::Mocap { source })?,
            None => None,
        };
        let imu = match self.imu.as_mut() {
            Some((imu, last)) => imu
                .poll()
                .map_err(FileOdriveError::Imu)?
                .map(|state| *last = state),
            None => None,
        };
        for (i, source) in self.bus.sensors.iter().enumerate() {
            let reading = match source {
                OdriveSource::Encoders(axes, register) => self.encoders(axes, *register),
                OdriveSource::Mocap => pitch,
                OdriveSource::Imu(which) => imu
                    .and(self.imu.as_ref())
                    .map(|(_, state)| imu_value(state, *which)),
            };
            sensors.fresh[i] = reading.is_some();
            if let Some(value) = reading {
                sensors.values[i] = value;
            }
        }
        sensors.stamp_ns = u64::try_from(self.epoch.elapsed().as_nanos()).unwrap_or(u64::MAX);
        Ok(())
    }

    /// Every board's write batch: each driving axis's command, zero on the others. A lost ack
    /// is counted with the next read.
    fn write(&mut self, command: &CommandFrame<NU>) -> Result<(), FileOdriveError> {
        if self.bus.actuators.len() != NU {
            return Err(FileOdriveError::Size(format!(
                "the loop has {NU} actuators, the file {}",
                self.bus.actuators.len()
            )));
        }
        self.set_commands(command);
        for index in 0..self.boards.len() {
            let result = self.boards[index]
                .run_writes()
                .map_err(|source| FileOdriveError::Board {
                    board: index,
                    during: "writing the commands".into(),
                    source,
                });
            if self
                .lost
                .tolerate(result, FileOdriveError::is_lost_reply)?
                .is_none()
            {
                self.write_lost = true;
            }
        }
        Ok(())
    }
}

impl<T: Transport, M: Transport> Drop for FileOdrive<T, M> {
    /// Zero command and idle if [`FileOdrive::shutdown`] was not called.
    fn drop(&mut self) {
        if !self.shut_down {
            let _ = self.shutdown();
        }
    }
}
