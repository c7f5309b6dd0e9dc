//! Doggo on real ODrive native-protocol bytes: [`DoggoOdrive`] implements [`Hardware`] over one
//! [`Client`] per ODrive board (any [`Transport`]: the boards' serial ports, the emulator's
//! pseudo-terminals, in-memory loopbacks) and the MoCap radio's byte stream. It is the generic
//! [`FileOdrive`] on the boards [`DoggoOdriveConfig`] reads from a config whose sensors are
//! named for Doggo's channels (`phi` from the radio, each joint's angle and rate from its
//! motors): the cycle, the loss policy and the commands exist once, there; this file only maps
//! the channels and the errors.
//!
//! Setup ([`DoggoOdrive::connect`]): each board's endpoint JSON is downloaded and its firmware
//! family checked against the config; every driven axis gets `control_mode` current/torque,
//! command 0 and closed-loop control, checked by reading `current_state` back. On 0.4.x the
//! encoder's `cpr` is read (positions are counts there, turns on 0.5.x).
//!
//! Each cycle every board runs two pipelined [`Batch`]es: `read` reads every axis's
//! `pos_estimate` and `vel_estimate`, `write` writes every axis's command (acked, so a lost
//! command is seen in the same cycle); then `read` drains the MoCap stream. (One combined
//! batch per board per cycle, reads and commands together as the driver's `AxisCycle` does,
//! costs one round trip less but makes the readings one period old when the loop uses them:
//! against the lockstep emulator at 200 Hz that one-step delay made the LQR fall.)
//!
//! Units and directions: the loop's commands are currents (A) per actuator, the actuator
//! maps having applied the 39.5388 A/N·m scale, the deadband compensation and the actuator's
//! direction, about the actuator's `hold_current`. Here each is clamped to the actuator's
//! limit, the hold added (the board's own current limit must allow limit + |hold|), turned
//! into the model frame
//! (the actuator's direction), and every motor of that actuator gets it times its own motor
//! direction: as `current_setpoint` (A) on 0.4.x, as `input_torque` (N·m, the current divided
//! by the scale) on 0.5.x (names from [`FirmwareVersion::axis_path`]). Encoder readings are
//! turned into rad and rad/s, signed by each encoder's direction, and averaged over the
//! motors of a joint.
//!
//! Losses: a missing response (the client's timeout, naming the request) is not an error:
//! that board's channels are stale this cycle and keep their last value, so the estimator
//! predicts through the gap and the safety layer's stale-sensor watchdog decides; only
//! `lost_reply_limit` consecutive cycles with a loss end the run
//! ([`DoggoOdriveError::BoardsSilent`]). A disabled command writes zero current;
//! [`DoggoOdrive::shutdown`] (or drop) writes zero current and puts every axis in idle.

use super::doggo_channels::{channels_of, Channel};
use super::doggo_odrive_config::{DoggoOdriveConfig, JOINTS};
use super::doggo_odrive_error::DoggoOdriveError;
use super::file_bus::Register;
use super::file_odrive::{FileOdrive, FileOdriveBus, FileOdriveError, OdriveAxis, OdriveSource};
use super::mocap_stream::MocapStream;
use crate::config::RobotConfig;
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_drivers::odrive::firmware::AXIS_STATE_CLOSED_LOOP_CONTROL;
use upright_drivers::odrive::mocap::MocapStats;
use upright_drivers::odrive::{Client, ClientConfig, Transport};

/// Doggo's ODrive boards and MoCap stream, as the loop's [`Hardware`].
pub struct DoggoOdrive<T: Transport, M: Transport, const NY: usize> {
    inner: FileOdrive<T, M>,
    config: DoggoOdriveConfig,
}

impl<T: Transport, M: Transport, const NY: usize> DoggoOdrive<T, M, NY> {
    /// Sets up every board the config's `[backend.odrive]` describes, one transport per board
    /// in board order, and returns the backend, every axis in closed loop at zero command.
    pub fn connect(
        transports: Vec<T>,
        mocap: M,
        config: &RobotConfig,
        client_config: &ClientConfig,
    ) -> Result<Self, DoggoOdriveError> {
        let boards = DoggoOdriveConfig::from_robot(config)?;
        Self::connect_boards(transports, mocap, config, boards, client_config)
    }

    /// [`Self::connect`] with the boards given (e.g. another firmware or loss limit).
    pub fn connect_boards(
        transports: Vec<T>,
        mocap: M,
        config: &RobotConfig,
        boards: DoggoOdriveConfig,
        client_config: &ClientConfig,
    ) -> Result<Self, DoggoOdriveError> {
        let channels = channels_of::<NY>(&config.sensors)?;
        if transports.len() != boards.boards() {
            return Err(DoggoOdriveError::Config {
                field: "backend.odrive.ports",
                reason: format!(
                    "{} boards configured, {} transports given",
                    boards.boards(),
                    transports.len()
                ),
            });
        }
        let bus = generic_bus(&boards, &channels);
        let inner = FileOdrive::connect_with_mocap(transports, Some(mocap), bus, client_config)
            .map_err(setup_error)?;
        Ok(Self {
            inner,
            config: boards,
        })
    }

    /// The client of board `board`.
    pub fn client(&self, board: usize) -> Option<&Client<T>> {
        self.inner.client(board)
    }

    /// The client of board `board`, mutably (its transport, diagnostics between runs).
    pub fn client_mut(&mut self, board: usize) -> Option<&mut Client<T>> {
        self.inner.client_mut(board)
    }

    /// The MoCap stream, mutably.
    pub fn mocap_mut(&mut self) -> &mut MocapStream<M> {
        self.inner
            .mocap_mut()
            .expect("connect_boards always gives the radio")
    }

    /// The MoCap decoder's counters: samples, packets lost (sequence gaps), corrupted.
    pub fn mocap_stats(&self) -> MocapStats {
        self.inner.mocap_stats().unwrap_or_default()
    }

    /// The boards' layout in use.
    pub fn boards(&self) -> &DoggoOdriveConfig {
        &self.config
    }

    /// Replies lost since connect (one per board batch that timed out).
    pub fn lost_replies(&self) -> u64 {
        self.inner.lost_replies()
    }

    /// Writes zero to every axis's command and puts every driven axis in idle. Every board is
    /// tried; the first error is returned.
    pub fn shutdown(&mut self) -> Result<(), DoggoOdriveError> {
        self.inner.shutdown().map_err(|e| match e {
            FileOdriveError::Board { board, source, .. } => {
                DoggoOdriveError::Shutdown { board, source }
            }
            other => cycle_error(other),
        })
    }
}

impl<T: Transport, M: Transport, const NY: usize> Hardware<NY, JOINTS> for DoggoOdrive<T, M, NY> {
    type Error = DoggoOdriveError;

    /// One read batch per board, then the newest MoCap sample. Encoder channels are fresh
    /// when every board of the joint answered; the body angle when an intact sample of the
    /// body arrived since the last read.
    fn read(&mut self, sensors: &mut SensorFrame<NY>) -> Result<(), DoggoOdriveError> {
        Hardware::<NY, JOINTS>::read(&mut self.inner, sensors).map_err(cycle_error)
    }

    /// One write batch per board: every axis's command.
    fn write(&mut self, command: &CommandFrame<JOINTS>) -> Result<(), DoggoOdriveError> {
        Hardware::<NY, JOINTS>::write(&mut self.inner, command).map_err(cycle_error)
    }
}

/// Doggo's boards as the generic backend's: each motor an axis of its actuator, its direction
/// the motor's times the actuator's (the model frame), each channel its source.
fn generic_bus<const NY: usize>(
    boards: &DoggoOdriveConfig,
    channels: &[Channel; NY],
) -> FileOdriveBus {
    let axes: Vec<OdriveAxis> = boards
        .motors
        .iter()
        .map(|m| OdriveAxis {
            board: m.board,
            axis: m.axis,
            joint: format!("joint{}", m.joint),
            actuator: Some(m.joint),
            direction: m.direction * boards.actuator_directions[m.joint],
            encoder_direction: m.encoder_direction,
        })
        .collect();
    let of_joint = |j: usize| -> Vec<usize> {
        (0..axes.len())
            .filter(|&i| axes[i].actuator == Some(j))
            .collect()
    };
    let sensors = channels
        .iter()
        .map(|c| match *c {
            Channel::BodyAngle => OdriveSource::Mocap,
            Channel::JointAngle(j) => OdriveSource::Encoders(of_joint(j), Register::Position),
            Channel::JointRate(j) => OdriveSource::Encoders(of_joint(j), Register::Velocity),
        })
        .collect();
    FileOdriveBus {
        firmware: boards.firmware,
        ports: boards.ports.clone(),
        sensors,
        actuators: (0..JOINTS)
            .map(|j| (boards.current_limits[j], 1.0 / boards.amps_per_nm[j]))
            .collect(),
        holds: boards.hold_currents.to_vec(),
        mocap_port: boards.mocap_port.clone(),
        mocap_body_id: boards.mocap_body_id,
        lost_reply_limit: boards.lost_reply_limit,
        axes,
    }
}

/// A setup failure of the generic backend as Doggo's.
fn setup_error(e: FileOdriveError) -> DoggoOdriveError {
    match e {
        FileOdriveError::Board {
            board,
            during,
            source,
        } => DoggoOdriveError::Setup {
            board,
            step: during,
            source,
        },
        FileOdriveError::NotArmed {
            board,
            axis,
            actual,
        } => DoggoOdriveError::NotArmed {
            board,
            axis,
            actual,
            expected: AXIS_STATE_CLOSED_LOOP_CONTROL,
        },
        other => cycle_error(other),
    }
}

/// A cycle's failure of the generic backend as Doggo's.
fn cycle_error(e: FileOdriveError) -> DoggoOdriveError {
    // The key a configuration failure names: the IMU's, or the sensor frame's.
    let field = match e {
        FileOdriveError::Imu(_) => "backend.imu_id",
        _ => "sensors",
    };
    match e {
        FileOdriveError::Board { board, source, .. } => DoggoOdriveError::Cycle { board, source },
        FileOdriveError::Firmware {
            board,
            actual,
            expected,
        } => DoggoOdriveError::Firmware {
            board,
            actual,
            expected,
        },
        FileOdriveError::NotArmed {
            board,
            axis,
            actual,
        } => DoggoOdriveError::NotArmed {
            board,
            axis,
            actual,
            expected: AXIS_STATE_CLOSED_LOOP_CONTROL,
        },
        FileOdriveError::Mocap { source } => DoggoOdriveError::Mocap { source },
        FileOdriveError::BoardsSilent {
            cycles,
            limit,
            last,
        } => DoggoOdriveError::BoardsSilent {
            cycles,
            limit,
            last: Box::new(cycle_error(*last)),
        },
        FileOdriveError::Size(reason) | FileOdriveError::Imu(reason) => {
            DoggoOdriveError::Config { field, reason }
        }
    }
}
