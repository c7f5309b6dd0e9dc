//! Doggo on real ODrive native-protocol bytes: [`DoggoOdrive`] implements [`Hardware`] over one
//! [`Client`] per ODrive board (any [`Transport`]: the boards' serial ports, the emulator's
//! pseudo-terminals, in-memory loopbacks) and the MoCap radio's byte stream.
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

use super::doggo_channels::{channels_of, Channel, JointReadings};
use super::doggo_odrive_config::{DoggoMotor, DoggoOdriveConfig, JOINTS};
use super::doggo_odrive_error::DoggoOdriveError;
use super::lost_replies::LostReplies;
use super::mocap_stream::MocapStream;
use super::odrive_axes::{idle_board, setup_board as setup_board_axes, AxisUse, Board, SetupError};
use crate::config::RobotConfig;
use std::f64::consts::TAU;
use std::time::Instant;
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_drivers::odrive::firmware::AXIS_STATE_CLOSED_LOOP_CONTROL;
use upright_drivers::odrive::mocap::MocapStats;
use upright_drivers::odrive::{Client, ClientConfig, OdriveError, Transport};

/// Doggo's ODrive boards and MoCap stream, as the loop's [`Hardware`].
pub struct DoggoOdrive<T: Transport, M: Transport, const NY: usize> {
    boards: Vec<Board<T>>,
    mocap: MocapStream<M>,
    config: DoggoOdriveConfig,
    channels: [Channel; NY],
    joints: JointReadings,
    /// A write batch of this cycle lost its acks.
    write_lost: bool,
    shut_down: bool,
    epoch: Instant,
    lost: LostReplies<DoggoOdriveError>,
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
        let mut set_up = Vec::with_capacity(transports.len());
        for (index, transport) in transports.into_iter().enumerate() {
            let client = Client::new(transport, client_config.clone());
            match setup_board(client, index, &boards) {
                Ok(board) => set_up.push(board),
                Err(error) => {
                    // The boards already armed go back to idle: none is left driving.
                    for (armed, board) in set_up.iter_mut().enumerate() {
                        let _ = idle_board(board, boards.firmware, &driven_axes(&boards, armed));
                    }
                    return Err(error);
                }
            }
        }
        Ok(Self {
            boards: set_up,
            mocap: MocapStream::new(mocap, boards.mocap_body_id),
            lost: LostReplies::new(boards.lost_reply_limit),
            config: boards,
            channels,
            joints: JointReadings::default(),
            write_lost: false,
            shut_down: false,
            epoch: Instant::now(),
        })
    }

    /// The client of board `board`.
    pub fn client(&self, board: usize) -> Option<&Client<T>> {
        self.boards.get(board).map(|b| &b.client)
    }

    /// The client of board `board`, mutably (its transport, diagnostics between runs).
    pub fn client_mut(&mut self, board: usize) -> Option<&mut Client<T>> {
        self.boards.get_mut(board).map(|b| &mut b.client)
    }

    /// The MoCap stream, mutably.
    pub fn mocap_mut(&mut self) -> &mut MocapStream<M> {
        &mut self.mocap
    }

    /// The MoCap decoder's counters: samples, packets lost (sequence gaps), corrupted.
    pub fn mocap_stats(&self) -> MocapStats {
        self.mocap.stats()
    }

    /// The boards' layout in use.
    pub fn boards(&self) -> &DoggoOdriveConfig {
        &self.config
    }

    /// Replies lost since connect (one per board batch that timed out).
    pub fn lost_replies(&self) -> u64 {
        self.lost.total()
    }

    /// Writes zero to every axis's command and puts every driven axis in idle. Every board is
    /// tried; the first error is returned.
    pub fn shutdown(&mut self) -> Result<(), DoggoOdriveError> {
        self.shut_down = true;
        let firmware = self.config.firmware;
        let mut first = None;
        for (index, board) in self.boards.iter_mut().enumerate() {
            let axes = driven_axes(&self.config, index);
            if let Err(source) = idle_board(board, firmware, &axes) {
                first.get_or_insert(DoggoOdriveError::Shutdown {
                    board: index,
                    source,
                });
            }
        }
        first.map_or(Ok(()), Err)
    }

    /// Runs every board's read batch; a lost reply makes that board stale. Counts the cycle
    /// (this read and the last write) as lost if anything was.
    fn read_boards(&mut self) -> Result<(), DoggoOdriveError> {
        let mut complete = !self.write_lost;
        self.write_lost = false;
        for index in 0..self.boards.len() {
            let result = self.on_board(index, Board::run_reads);
            let fresh = self.tolerate(result)?;
            if let Some(board) = self.boards.get_mut(index) {
                board.fresh = fresh;
            }
            complete &= fresh;
        }
        self.count_cycle_losses(complete)?;
        self.joints = joint_readings(&self.boards, &self.config.motors);
        Ok(())
    }

    /// Runs every board's write batch; a lost ack is counted with the next read.
    fn write_boards(&mut self) -> Result<(), DoggoOdriveError> {
        for index in 0..self.boards.len() {
            let result = self.on_board(index, Board::run_writes);
            if !self.tolerate(result)? {
                self.write_lost = true;
            }
        }
        Ok(())
    }

    fn on_board(
        &mut self,
        index: usize,
        run: fn(&mut Board<T>) -> Result<(), OdriveError>,
    ) -> Result<(), DoggoOdriveError> {
        match self.boards.get_mut(index) {
            Some(board) => run(board).map_err(|source| DoggoOdriveError::Cycle {
                board: index,
                source,
            }),
            None => Ok(()),
        }
    }

    /// A lost reply becomes `false` (and is counted); any other error stays an error.
    fn tolerate(&mut self, result: Result<(), DoggoOdriveError>) -> Result<bool, DoggoOdriveError> {
        Ok(self
            .lost
            .tolerate(result, DoggoOdriveError::is_lost_reply)?
            .is_some())
    }

    /// Counts consecutive cycles with a loss; past the limit the boards are taken for gone.
    fn count_cycle_losses(&mut self, complete: bool) -> Result<(), DoggoOdriveError> {
        self.lost
            .end_cycle(complete)
            .map_err(|gone| DoggoOdriveError::BoardsSilent {
                cycles: gone.cycles,
                limit: gone.limit,
                last: Box::new(gone.last.unwrap_or(DoggoOdriveError::Config {
                    field: "backend.odrive",
                    reason: "no reply recorded".into(),
                })),
            })
    }

    /// Each motor's command for the loop's `command` (zero when disabled or NaN).
    fn set_commands(&mut self, command: &CommandFrame<JOINTS>) {
        let config = &self.config;
        for board in &mut self.boards {
            board.commands.fill(0.0);
        }
        if !command.enable || self.shut_down {
            return;
        }
        for motor in &config.motors {
            let current = command.values.get(motor.joint).copied().unwrap_or(0.0);
            let value = motor_command(config, motor, current);
            if let Some(slot) = self
                .boards
                .get_mut(motor.board)
                .and_then(|b| b.commands.get_mut(motor.axis))
            {
                *slot = value;
            }
        }
    }
}

impl<T: Transport, M: Transport, const NY: usize> Hardware<NY, JOINTS> for DoggoOdrive<T, M, NY> {
    type Error = DoggoOdriveError;

    /// One read batch per board, then the newest MoCap sample. Encoder channels are fresh
    /// when every board of the joint answered; the body angle when an intact sample of the
    /// body arrived since the last read.
    fn read(&mut self, sensors: &mut SensorFrame<NY>) -> Result<(), DoggoOdriveError> {
        self.read_boards()?;
        let phi = self
            .mocap
            .poll()
            .map_err(|source| DoggoOdriveError::Mocap { source })?;
        for ((channel, value), fresh) in self
            .channels
            .iter()
            .zip(&mut sensors.values)
            .zip(&mut sensors.fresh)
        {
            let (reading, is_fresh) = self
                .joints
                .channel(*channel)
                .unwrap_or((phi.unwrap_or(f64::NAN), phi.is_some()));
            *fresh = is_fresh;
            if is_fresh {
                *value = reading;
            }
        }
        sensors.stamp_ns = u64::try_from(self.epoch.elapsed().as_nanos()).unwrap_or(u64::MAX);
        Ok(())
    }

    /// One write batch per board: every axis's command.
    fn write(&mut self, command: &CommandFrame<JOINTS>) -> Result<(), DoggoOdriveError> {
        self.set_commands(command);
        self.write_boards()
    }
}

impl<T: Transport, M: Transport, const NY: usize> Drop for DoggoOdrive<T, M, NY> {
    /// Zero current and idle if [`DoggoOdrive::shutdown`] was not called (errors are lost
    /// here: call it to see them).
    fn drop(&mut self) {
        if !self.shut_down {
            let _ = self.shutdown();
        }
    }
}

/// The value written to a motor's command endpoint for actuator command `current` (A).
fn motor_command(config: &DoggoOdriveConfig, motor: &DoggoMotor, current: f64) -> f32 {
    let joint = motor.joint;
    let (Some(&limit), Some(&direction), Some(&amps_per_nm), Some(&hold)) = (
        config.current_limits.get(joint),
        config.actuator_directions.get(joint),
        config.amps_per_nm.get(joint),
        config.hold_currents.get(joint),
    ) else {
        return 0.0;
    };
    let current = if current.is_nan() { 0.0 } else { current };
    // The drive carries the hold (the bent knee's weight) on top of the loop's command, which
    // the limit bounds (the board's own current limit must allow limit + |hold|).
    let model_current = direction * (current.clamp(-limit, limit) + hold);
    let motor_current = motor.direction * model_current;
    let torque_constant = 1.0 / amps_per_nm;
    let torque = motor_current * torque_constant;
    config
        .firmware
        .torque_command(torque as f32, torque_constant as f32)
}

/// Each joint's mean reading over its motors, fresh when every one of them was read.
fn joint_readings<T: Transport>(boards: &[Board<T>], motors: &[DoggoMotor]) -> JointReadings {
    let mut joints = JointReadings {
        fresh: [true; JOINTS],
        ..JointReadings::default()
    };
    let mut counts = [0u32; JOINTS];
    for motor in motors {
        let j = motor.joint;
        let reading = boards
            .get(motor.board)
            .filter(|b| b.fresh)
            .and_then(|b| Some((b.reading(motor.axis)?, *b.units_per_turn.get(motor.axis)?)));
        let Some((reading, units)) = reading else {
            if let Some(fresh) = joints.fresh.get_mut(j) {
                *fresh = false;
            }
            continue;
        };
        let scale = motor.encoder_direction * TAU / units;
        if let (Some(angle), Some(rate), Some(count)) = (
            joints.angle.get_mut(j),
            joints.rate.get_mut(j),
            counts.get_mut(j),
        ) {
            *angle += scale * f64::from(reading.position);
            *rate += scale * f64::from(reading.velocity);
            *count += 1;
        }
    }
    let per_joint = joints
        .angle
        .iter_mut()
        .zip(&mut joints.rate)
        .zip(&mut joints.fresh)
        .zip(counts);
    for (((angle, rate), fresh), count) in per_joint {
        let n = f64::from(count.max(1));
        *angle /= n;
        *rate /= n;
        *fresh &= count > 0;
    }
    joints
}

/// Connects board `index`, checks its firmware, arms its motors' axes.
fn setup_board<T: Transport>(
    client: Client<T>,
    index: usize,
    boards: &DoggoOdriveConfig,
) -> Result<Board<T>, DoggoOdriveError> {
    let used: Vec<AxisUse> = boards
        .motors
        .iter()
        .filter(|m| m.board == index)
        .map(|m| AxisUse {
            axis: m.axis,
            driven: true,
            step: format!("axis {} ({})", m.axis, m.name),
        })
        .collect();
    let axes = boards.board_axes(index);
    setup_board_axes(client, boards.firmware, axes, &used).map_err(|e| match e {
        SetupError::Wire { step, source } => DoggoOdriveError::Setup {
            board: index,
            step,
            source,
        },
        SetupError::Firmware(actual) => DoggoOdriveError::Firmware {
            board: index,
            actual,
            expected: boards.firmware.to_string(),
        },
        SetupError::NotArmed { axis, actual } => DoggoOdriveError::NotArmed {
            board: index,
            axis,
            actual,
            expected: AXIS_STATE_CLOSED_LOOP_CONTROL,
        },
    })
}

/// The axes of `board` that drive a motor.
fn driven_axes(config: &DoggoOdriveConfig, board: usize) -> Vec<usize> {
    config
        .motors
        .iter()
        .filter(|m| m.board == board)
        .map(|m| m.axis)
        .collect()
}
