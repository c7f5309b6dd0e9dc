//! The simulated Doggo behind two emulated ODrives and an emulated MoCap radio:
//! [`DoggoOdrivePhysics`] watches the requests the boards handle (a [`ServeHook`] of the
//! [`PtyServer`]), and once every driven axis has received its command in closed loop it
//! steps the simulation by one control period under the currents the axes hold, writes each
//! motor's encoder position and velocity back (in the firmware's units), and lets the MoCap
//! radio sample and deliver (see [`super::mocap_emitter`]). A host that runs
//! read → compute → write over the ptys therefore balances the simulated robot through the
//! protocol, in lockstep with sim time whatever the wall-clock speed of either side.
//!
//! The simulation lumps both hind legs into one: every motor of a joint gets the same
//! command from the backend, and the lumped joint is driven by the mean of their currents
//! (in the model frame, undoing each motor's direction); each encoder reports the lumped
//! joint through its own direction. An axis that is not in closed loop drives no current,
//! and the step runs disabled.
//!
//! [`PtyServer`]: upright_drivers::odrive::PtyServer

use super::doggo_odrive_config::{DoggoOdriveConfig, JOINTS};
use super::mocap_emitter::{MocapEmission, MocapEmitter, MocapEmitterStats};
use super::odrive_axes::requested_endpoints;
use std::f64::consts::TAU;
use std::fs::File;
use std::io::Write;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use upright_core::CommandFrame;
use upright_drivers::odrive::device::DeviceConfig;
use upright_drivers::odrive::firmware::AXIS_STATE_CLOSED_LOOP_CONTROL;
use upright_drivers::odrive::pty_server::lock_device;
use upright_drivers::odrive::{
    AxisSignal, EmulatedOdrive, FirmwareVersion, OdriveError, ServeHook, SharedOdrive,
    StreamDecoder, Value,
};
use upright_sim::{Doggo, SimError};

/// Encoder counts per turn of the emulated 0.4.x boards (the CUI AMT102 at 2048 lines).
pub const EMULATED_CPR: i32 = 8192;

/// The boards `boards` names, at boot, with the actuators' torque constant and (0.4.x) a
/// counts-per-turn set on every axis.
pub fn doggo_boards(boards: &DoggoOdriveConfig) -> Result<Vec<EmulatedOdrive>, OdriveError> {
    (0..boards.boards())
        .map(|board| {
            let axes = boards.board_axes(board).max(2);
            let mut device = EmulatedOdrive::new(DeviceConfig {
                axes,
                serial_number: 0x0000_3548_375A_3234 + board as u64,
                torque_constant: (1.0 / boards.amps_per_nm[0]) as f32,
                ..DeviceConfig::new(boards.firmware)
            })?;
            if boards.firmware == FirmwareVersion::V0_4 {
                for axis in 0..axes {
                    let name = path(boards.firmware, axis, AxisSignal::EncoderCpr)?;
                    device.set_value(&name, Value::I32(EMULATED_CPR))?;
                }
            }
            Ok(device)
        })
        .collect()
}

/// One motor as the physics sees it.
#[derive(Clone, Copy, Debug)]
struct MotorBinding {
    board: usize,
    axis: usize,
    joint: usize,
    direction: f64,
    encoder_direction: f64,
    /// Endpoint id of its command.
    command_id: u16,
    /// Encoder units per turn.
    units_per_turn: f64,
}

/// The simulated Doggo coupled to its emulated boards and MoCap radio.
pub struct DoggoOdrivePhysics {
    bot: Doggo,
    motors: Vec<MotorBinding>,
    /// Which motors got their command since the last step.
    commanded: Vec<bool>,
    decoders: Vec<StreamDecoder>,
    mocap: MocapEmitter,
    mocap_out: Option<File>,
    steps: u64,
    last_command: CommandFrame<JOINTS>,
    failure: Option<SimError>,
}

impl DoggoOdrivePhysics {
    /// Couples `bot` (built at the loop's rate: one step is one control period) to `devices`
    /// (the boards `boards` names, in order) and a MoCap radio. The boards' currents are the
    /// whole current, the backend having added the actuators' `hold_current`: the plant's own
    /// holding current is set to zero.
    pub fn new(
        mut bot: Doggo,
        boards: &DoggoOdriveConfig,
        mocap: MocapEmission,
        devices: &[EmulatedOdrive],
    ) -> Result<Self, OdriveError> {
        let motors = boards
            .motors
            .iter()
            .map(|m| {
                let device = devices.get(m.board).ok_or(OdriveError::AxisOutOfRange {
                    actual: m.board,
                    available: devices.len(),
                })?;
                Ok(MotorBinding {
                    board: m.board,
                    axis: m.axis,
                    joint: m.joint,
                    direction: m.direction,
                    encoder_direction: m.encoder_direction,
                    command_id: command_id(device, boards.firmware, m.axis)?,
                    units_per_turn: units_per_turn(device, boards.firmware, m.axis)?,
                })
            })
            .collect::<Result<Vec<_>, OdriveError>>()?;
        bot.plant_mut().set_holding_current([0.0; 2]);
        let control_hz = 1.0 / bot.timing().control_period;
        Ok(Self {
            commanded: vec![false; motors.len()],
            decoders: devices.iter().map(|_| StreamDecoder::new()).collect(),
            mocap: MocapEmitter::new(mocap, control_hz),
            mocap_out: None,
            steps: 0,
            last_command: CommandFrame::SAFE,
            failure: None,
            motors,
            bot,
        })
    }

    /// Where the MoCap packets go (the master side of a pty).
    pub fn set_mocap_output(&mut self, out: File) {
        self.mocap_out = Some(out);
    }

    /// The simulation (its true state).
    pub fn bot(&self) -> &Doggo {
        &self.bot
    }

    /// Control periods simulated so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The command the last step ran under (lumped model-frame currents, A).
    pub fn last_command(&self) -> CommandFrame<JOINTS> {
        self.last_command
    }

    /// Why the simulation stopped stepping, if it did (it diverged).
    pub fn failure(&self) -> Option<&SimError> {
        self.failure.as_ref()
    }

    /// The radio's counters.
    pub fn mocap_stats(&self) -> MocapEmitterStats {
        self.mocap.stats()
    }

    /// The radio (e.g. to corrupt a packet).
    pub fn mocap_mut(&mut self) -> &mut MocapEmitter {
        &mut self.mocap
    }

    /// Writes the initial encoders into the devices (before serving, so the first read sees
    /// the initial state), and takes the first MoCap sample.
    pub fn publish(&mut self, devices: &mut [EmulatedOdrive]) {
        self.write_back(|board, axis, position, velocity| {
            if let Some(device) = devices.get_mut(board) {
                let _ = device.set_encoder(axis, position, velocity);
            }
        });
        self.emit_mocap();
    }

    /// Notes the commands in `input` (requests to board `index`); steps once every motor
    /// has had one.
    fn after_input(&mut self, index: usize, input: &[u8], devices: &[SharedOdrive]) {
        let (Some(decoder), Some(shared)) = (self.decoders.get_mut(index), devices.get(index))
        else {
            return;
        };
        let endpoints = requested_endpoints(decoder, input);
        {
            let device = lock_device(shared);
            for (motor, commanded) in self.motors.iter().zip(&mut self.commanded) {
                if motor.board == index
                    && endpoints.contains(&motor.command_id)
                    && is_armed(&device, motor.axis)
                {
                    *commanded = true;
                }
            }
        }
        if self.commanded.iter().all(|&c| c) {
            self.commanded.fill(false);
            self.step(devices);
        }
    }

    /// One control period under the currents the axes hold.
    fn step(&mut self, devices: &[SharedOdrive]) {
        if self.failure.is_some() {
            return;
        }
        let command = self.command(devices);
        self.last_command = command;
        if let Err(error) = self.bot.advance(&command) {
            self.failure = Some(error);
            return;
        }
        self.steps += 1;
        self.write_back(|board, axis, position, velocity| {
            if let Some(shared) = devices.get(board) {
                let _ = lock_device(shared).set_encoder(axis, position, velocity);
            }
        });
        self.emit_mocap();
    }

    /// The lumped command: per joint the mean model-frame current of its motors; enabled
    /// when every axis is in closed loop.
    fn command(&self, devices: &[SharedOdrive]) -> CommandFrame<JOINTS> {
        let (mut sums, mut counts) = ([0.0; JOINTS], [0.0; JOINTS]);
        let mut enable = true;
        for motor in &self.motors {
            let Some(shared) = devices.get(motor.board) else {
                enable = false;
                continue;
            };
            let device = lock_device(shared);
            enable &= is_armed(&device, motor.axis);
            let current = f64::from(device.commanded_current(motor.axis).unwrap_or(0.0));
            if let (Some(sum), Some(count)) =
                (sums.get_mut(motor.joint), counts.get_mut(motor.joint))
            {
                *sum += motor.direction * current;
                *count += 1.0;
            }
        }
        let mut values = [0.0; JOINTS];
        for ((value, sum), count) in values.iter_mut().zip(sums).zip(counts) {
            *value = if count > 0.0 { sum / count } else { 0.0 };
        }
        CommandFrame { values, enable }
    }

    /// Hands each motor's encoder reading (firmware units) to `set(board, axis, pos, vel)`:
    /// the simulation's own encoder channels (θ1, θ2, θ̇1, θ̇2 of its sensor frame, exact unless
    /// effects are configured on them), through each encoder's direction.
    fn write_back(&mut self, mut set: impl FnMut(usize, usize, f32, f32)) {
        let frame = self.bot.frame();
        let [_, theta1, theta2, rate1, rate2] = frame.values;
        let (angles, rates) = ([theta1, theta2], [rate1, rate2]);
        for motor in &self.motors {
            let (Some(angle), Some(rate)) = (angles.get(motor.joint), rates.get(motor.joint))
            else {
                continue;
            };
            let scale = motor.encoder_direction * motor.units_per_turn / TAU;
            set(
                motor.board,
                motor.axis,
                (scale * angle) as f32,
                (scale * rate) as f32,
            );
        }
    }

    fn emit_mocap(&mut self) {
        let phi = self.bot.plant().state().phi;
        let out = self.mocap_out.as_mut().map(|f| f as &mut dyn Write);
        self.mocap.step(self.steps, phi, out);
    }
}

/// The [`ServeHook`] of a shared [`DoggoOdrivePhysics`].
pub struct DoggoPhysicsHook(pub Arc<Mutex<DoggoOdrivePhysics>>);

impl ServeHook for DoggoPhysicsHook {
    fn after_input(&mut self, index: usize, input: &[u8], devices: &[SharedOdrive]) {
        lock_physics(&self.0).after_input(index, input, devices);
    }
}

/// Locks shared physics; a panic elsewhere while it was locked leaves it usable (plain data).
pub fn lock_physics(physics: &Mutex<DoggoOdrivePhysics>) -> MutexGuard<'_, DoggoOdrivePhysics> {
    physics.lock().unwrap_or_else(PoisonError::into_inner)
}

fn is_armed(device: &EmulatedOdrive, axis: usize) -> bool {
    device.current_state(axis) == Ok(AXIS_STATE_CLOSED_LOOP_CONTROL)
}

fn path(firmware: FirmwareVersion, axis: usize, signal: AxisSignal) -> Result<String, OdriveError> {
    firmware
        .axis_path(axis, signal)
        .ok_or_else(|| OdriveError::WrongEndpointKind {
            name: format!("axis{axis} {signal}"),
            actual: "signal this firmware lacks",
            expected: "property",
        })
}

fn command_id(
    device: &EmulatedOdrive,
    firmware: FirmwareVersion,
    axis: usize,
) -> Result<u16, OdriveError> {
    let name = path(firmware, axis, AxisSignal::TorqueCommand)?;
    Ok(device.table().property(&name)?.id)
}

fn units_per_turn(
    device: &EmulatedOdrive,
    firmware: FirmwareVersion,
    axis: usize,
) -> Result<f64, OdriveError> {
    match firmware {
        FirmwareVersion::V0_5 => Ok(1.0),
        FirmwareVersion::V0_4 => {
            let name = path(firmware, axis, AxisSignal::EncoderCpr)?;
            Ok(device.value(&name)?.as_f64())
        }
    }
}
