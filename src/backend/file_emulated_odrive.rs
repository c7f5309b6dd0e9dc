//! A robot file's simulation behind its emulated ODrive boards: [`FileOdrivePhysics`] watches
//! the requests the boards handle (a [`ServeHook`] of the [`PtyServer`]); once every driving
//! axis has received its command in closed loop it steps the simulation by one control period
//! under the currents the axes hold, and writes every used axis's encoder (a motor's, or an
//! encoder input that drives nothing) back from the joint it reads: the reading of the sensor
//! of that joint's position or rate from the simulation's own channels (their noise and
//! velocity spikes when `[sim]` asks for them), else the joint's true motion. A joint driven by several
//! motors (a mirrored pair) takes their mean current in its actuator's frame. When a sensor
//! reads a link's pitch from the MoCap radio, one more terminal carries the emulated radio
//! ([`MocapEmitter`]): the pitch sampled at the sensor's `rate_hz`, delivered `latency_s` late,
//! a `loss` fraction of packets lost (seeded by `[sim] seed`). With `backend.imu_id` the link's
//! sensors read the body IMU instead, served on its own terminal ([`super::file_emulated_imu`]).
//! A host running read → compute →
//! write over the terminals balances the simulated robot through the protocol, in lockstep with
//! sim time.

use super::file_bus::{joint_states as joint_states_of, Register};
use super::file_emulated_imu::{ImuFeed, ImuServer};
use super::file_odrive::{FileOdriveBus, OdriveSource};
use super::mocap_emitter::{MocapEmission, MocapEmitter, MocapEmitterStats};
use super::odrive_axes::requested_endpoints;
use crate::config::RobotConfig;
use std::f64::consts::TAU;
use std::fs::File;
use std::io::Write;
use std::os::fd::OwnedFd;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use upright_drivers::odrive::device::DeviceConfig;
use upright_drivers::odrive::firmware::AXIS_STATE_CLOSED_LOOP_CONTROL;
use upright_drivers::odrive::pty_server::lock_device;
use upright_drivers::odrive::{
    AxisSignal, EmulatedOdrive, FirmwareVersion, OdriveError, PtyServer, ServeHook, SharedOdrive,
    StreamDecoder, StreamPty, Value,
};
use upright_sim::{RobotSim, SimError};

/// Encoder counts per turn of the emulated 0.4.x boards.
pub const EMULATED_CPR: i32 = 8192;

/// The simulation coupled to the boards.
pub struct FileOdrivePhysics {
    sim: RobotSim,
    bus: FileOdriveBus,
    /// Per actuator: the file's `hold_current` (A), which the simulation adds itself.
    holds: Vec<f64>,
    /// Per axis of the bus: its joint's position and velocity states.
    joint_states: Vec<(usize, usize)>,
    /// Per axis: its command endpoint's id (driving axes) and encoder units per turn.
    command_ids: Vec<u16>,
    units_per_turn: Vec<f64>,
    commanded: Vec<bool>,
    decoders: Vec<StreamDecoder>,
    /// The MoCap radio and the state (a link's pitch) it samples, if a sensor reads it.
    mocap: Option<(MocapEmitter, usize)>,
    mocap_out: Option<File>,
    /// The body IMU's feed from the simulation's channels, if a sensor reads it.
    imu: Option<ImuFeed>,
    /// What the simulation's sensor channels delivered by the last step (one per sensor), and
    /// per axis the sensors of its position and its rate, whose readings its encoder reports.
    readings: (Vec<f64>, Vec<bool>),
    axis_sensors: Vec<[Option<usize>; 2]>,
    steps: u64,
    /// Per actuator: the command (A, about its hold) the last step handed the simulation.
    last_command: Vec<f64>,
    failure: Option<SimError>,
}

/// The radio of the file's MoCap sensor (a link's pitch), if it has one: its rate (absent: the
/// loop's), latency and loss as declared, and the state it samples.
fn mocap_of(bus: &FileOdriveBus, config: &RobotConfig) -> Option<(MocapEmitter, usize)> {
    let loop_hz = *config.loop_.rate_hz.get_ref();
    let (sensor, _) = config
        .sensors
        .iter()
        .zip(&bus.sensors)
        .find(|(_, source)| **source == OdriveSource::Mocap)?;
    let emission = MocapEmission {
        rate_hz: sensor.rate_hz.unwrap_or(loop_hz),
        latency_s: sensor.latency_s.unwrap_or(0.0),
        loss: sensor.loss.unwrap_or(0.0),
        seed: config.sim.seed,
        body_id: bus.mocap_body_id,
    };
    Some((MocapEmitter::new(emission, loop_hz), sensor.state?))
}

impl FileOdrivePhysics {
    /// Couples `sim` to `devices` (the boards of `bus`, in order). The boards' currents are the
    /// whole current, the backend having added each actuator's `hold_current`: the simulation
    /// is given each one less the file's hold, which its motors add back after the input
    /// effects, so a deadband acts about the hold and the limit bounds hold ± limit, exactly as
    /// in the in-process simulation.
    pub fn new(
        sim: RobotSim,
        bus: &FileOdriveBus,
        config: &RobotConfig,
        devices: &[EmulatedOdrive],
    ) -> Result<Self, String> {
        let mut joint_states = Vec::new();
        let (mut command_ids, mut units_per_turn) = (Vec::new(), Vec::new());
        for a in &bus.axes {
            joint_states.push(joint_states_of(config, &a.joint)?);
            let device = devices
                .get(a.board)
                .ok_or(format!("board {}: not emulated", a.board))?;
            let endpoint = |signal| -> Result<String, String> {
                bus.firmware
                    .axis_path(a.axis, signal)
                    .ok_or(format!("axis {}: no {signal}", a.axis))
            };
            let command = endpoint(AxisSignal::TorqueCommand)?;
            command_ids.push(
                device
                    .table()
                    .property(&command)
                    .map_err(|e| e.to_string())?
                    .id,
            );
            units_per_turn.push(match bus.firmware {
                FirmwareVersion::V0_5 => 1.0,
                FirmwareVersion::V0_4 => f64::from(EMULATED_CPR),
            });
        }
        Ok(Self {
            mocap: mocap_of(bus, config),
            mocap_out: None,
            imu: ImuFeed::of(bus),
            readings: (vec![0.0; bus.sensors.len()], vec![false; bus.sensors.len()]),
            holds: config.actuators.iter().map(|a| a.hold_current).collect(),
            axis_sensors: axis_sensors(bus),
            commanded: vec![false; bus.axes.len()],
            decoders: devices.iter().map(|_| StreamDecoder::new()).collect(),
            sim,
            bus: bus.clone(),
            joint_states,
            command_ids,
            units_per_turn,
            steps: 0,
            last_command: vec![0.0; bus.actuators.len()],
            failure: None,
        })
    }

    /// Control periods simulated so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Why the simulation stopped stepping, if it did.
    pub fn failure(&self) -> Option<&SimError> {
        self.failure.as_ref()
    }

    /// The simulation's true state now, in the file's state order: what its sensors measure
    /// before their effects, for a test to judge a run by (the body's real pitch, not the
    /// radio's).
    pub fn true_state(&self) -> Vec<f64> {
        self.sim.plant().state()
    }

    /// Per actuator, the command (A, about the file's `hold_current`) the last step handed
    /// the simulation: the boards' current less the hold the backend added.
    pub fn last_command(&self) -> &[f64] {
        &self.last_command
    }

    /// Makes the radio's next delivered packet arrive corrupted (a fault a test injects to
    /// see a backend reject it); `false` when no sensor reads the radio.
    pub fn corrupt_next_mocap(&mut self) -> bool {
        let Some((emitter, _)) = self.mocap.as_mut() else {
            return false;
        };
        emitter.corrupt_next();
        true
    }

    /// Writes the initial encoders into the devices (before serving) and takes the first
    /// MoCap sample.
    pub fn publish(&mut self, devices: &mut [EmulatedOdrive]) {
        self.sample_channels();
        for (board, axis, position, velocity) in self.encoders() {
            if let Some(device) = devices.get_mut(board) {
                let _ = device.set_encoder(axis, position, velocity);
            }
        }
        self.emit_mocap();
    }

    /// The sensor channels' readings of this period, and the body IMU's sample from them if a
    /// sensor reads it.
    fn sample_channels(&mut self) {
        let (values, fresh) = &mut self.readings;
        if self.sim.read_into(values, fresh).is_err() {
            return;
        }
        if let Some(feed) = self.imu.as_mut() {
            feed.update(values, fresh);
        }
    }

    /// Whether a sensor reads the MoCap radio (so it needs a terminal).
    pub fn emits_mocap(&self) -> bool {
        self.mocap.is_some()
    }

    /// Where the MoCap packets go (the master side of a pseudo-terminal).
    pub fn set_mocap_output(&mut self, out: File) {
        self.mocap_out = Some(out);
    }

    /// The radio's counters (sampled, lost on purpose, delivered), if it emits.
    pub fn mocap_stats(&self) -> Option<MocapEmitterStats> {
        self.mocap.as_ref().map(|(emitter, _)| emitter.stats())
    }

    /// The radio's step: samples the pitch when due and delivers what is due.
    fn emit_mocap(&mut self) {
        let Some((emitter, state)) = self.mocap.as_mut() else {
            return;
        };
        let pitch = self.sim.plant().state().get(*state).copied().unwrap_or(0.0);
        let out = self.mocap_out.as_mut().map(|f| f as &mut dyn Write);
        emitter.step(self.steps, pitch, out);
    }

    /// Every used axis's encoder now: (board, axis, position, velocity) in firmware units. An
    /// axis a sensor reads reports that sensor's channel (with the file's noise and velocity
    /// spikes when `[sim]` asks for them, as the in-process simulation delivers), any other
    /// its joint's true motion.
    fn encoders(&self) -> Vec<(usize, usize, f32, f32)> {
        let x = self.sim.plant().state();
        let (values, _) = &self.readings;
        let reading = |sensor: Option<usize>, truth: f64| sensor.map_or(truth, |i| values[i]);
        self.bus
            .axes
            .iter()
            .zip(&self.joint_states)
            .zip(&self.units_per_turn)
            .zip(&self.axis_sensors)
            .map(|(((a, &(p, v)), units), &[ps, vs])| {
                let scale = a.encoder_direction * units / TAU;
                (
                    a.board,
                    a.axis,
                    (scale * reading(ps, x[p])) as f32,
                    (scale * reading(vs, x[v])) as f32,
                )
            })
            .collect()
    }

    fn after_input(&mut self, index: usize, input: &[u8], devices: &[SharedOdrive]) {
        let (Some(decoder), Some(shared)) = (self.decoders.get_mut(index), devices.get(index))
        else {
            return;
        };
        let endpoints = requested_endpoints(decoder, input);
        {
            let device = lock_device(shared);
            for ((a, id), commanded) in self
                .bus
                .axes
                .iter()
                .zip(&self.command_ids)
                .zip(&mut self.commanded)
            {
                if a.actuator.is_some()
                    && a.board == index
                    && endpoints.contains(id)
                    && armed(&device, a.axis)
                {
                    *commanded = true;
                }
            }
        }
        let driving = self.bus.axes.iter().zip(&self.commanded);
        if driving
            .filter(|(a, _)| a.actuator.is_some())
            .all(|(_, &c)| c)
        {
            self.commanded.fill(false);
            self.step(devices);
        }
    }

    fn step(&mut self, devices: &[SharedOdrive]) {
        if self.failure.is_some() {
            return;
        }
        let mut command = vec![0.0; self.bus.actuators.len()];
        let mut motors = vec![0.0_f64; self.bus.actuators.len()];
        let mut enable = true;
        for a in &self.bus.axes {
            let (Some(i), Some(shared)) = (a.actuator, devices.get(a.board)) else {
                continue;
            };
            let device = lock_device(shared);
            enable &= armed(&device, a.axis);
            // Undo the motor's direction: the simulation takes the actuator's command, the
            // mean over the motors that drive it.
            command[i] += a.direction * f64::from(device.commanded_current(a.axis).unwrap_or(0.0));
            motors[i] += 1.0;
        }
        for ((c, n), hold) in command.iter_mut().zip(&motors).zip(&self.holds) {
            *c = *c / n.max(1.0_f64) - hold;
        }
        self.last_command.clone_from(&command);
        if let Err(error) = self.sim.advance(&command, enable) {
            self.failure = Some(error);
            return;
        }
        self.steps += 1;
        self.sample_channels();
        for (board, axis, position, velocity) in self.encoders() {
            if let Some(shared) = devices.get(board) {
                let _ = lock_device(shared).set_encoder(axis, position, velocity);
            }
        }
        self.emit_mocap();
    }
}

/// Per axis of `bus`: the sensor reading its joint's position and the one reading its rate.
fn axis_sensors(bus: &FileOdriveBus) -> Vec<[Option<usize>; 2]> {
    let of = |axis: usize, register: Register| {
        bus.sensors.iter().position(|s| {
            matches!(s, OdriveSource::Encoders(axes, r) if *r == register && axes.contains(&axis))
        })
    };
    (0..bus.axes.len())
        .map(|a| [of(a, Register::Position), of(a, Register::Velocity)])
        .collect()
}

fn armed(device: &EmulatedOdrive, axis: usize) -> bool {
    device.current_state(axis) == Ok(AXIS_STATE_CLOSED_LOOP_CONTROL)
}

/// The [`ServeHook`] of shared [`FileOdrivePhysics`].
struct Hook(Arc<Mutex<FileOdrivePhysics>>);

impl ServeHook for Hook {
    fn after_input(&mut self, index: usize, input: &[u8], devices: &[SharedOdrive]) {
        lock(&self.0).after_input(index, input, devices);
    }
}

fn lock(physics: &Mutex<FileOdrivePhysics>) -> MutexGuard<'_, FileOdrivePhysics> {
    physics.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The boards of a robot file, served on pseudo-terminals in the background, coupled to its
/// simulation.
pub struct FileOdriveEmulator {
    server: PtyServer,
    /// The MoCap radio's terminal, and its slave side held open so the terminal stays usable
    /// while no client has it open.
    mocap: Option<(PathBuf, OwnedFd)>,
    /// The body IMU's bus, if a sensor reads it.
    imu: Option<ImuServer>,
    physics: Arc<Mutex<FileOdrivePhysics>>,
}

impl FileOdriveEmulator {
    /// Starts serving the boards of `bus` for `config`'s simulation `sim`.
    pub fn start(sim: RobotSim, bus: &FileOdriveBus, config: &RobotConfig) -> Result<Self, String> {
        let mut devices = emulated_boards(bus).map_err(|e| e.to_string())?;
        let mut physics = FileOdrivePhysics::new(sim, bus, config, &devices)?;
        let mut mocap = None;
        if physics.emits_mocap() {
            let pty = StreamPty::open().map_err(|e| format!("the MoCap terminal: {e}"))?;
            physics.set_mocap_output(pty.master);
            mocap = Some((pty.path, pty.slave));
        }
        let imu = match (physics.imu.as_ref(), config.backend.imu_id) {
            (Some(feed), Some(id)) => Some(ImuServer::start(id, feed.shared())?),
            _ => None,
        };
        physics.publish(&mut devices);
        let physics = Arc::new(Mutex::new(physics));
        let hook = Box::new(Hook(Arc::clone(&physics)));
        let no_links: [PathBuf; 0] = [];
        let server =
            PtyServer::spawn_with_hook(devices, &no_links, hook).map_err(|e| e.to_string())?;
        Ok(Self {
            server,
            mocap,
            imu,
            physics,
        })
    }

    /// The body IMU's bus terminal, if a sensor reads it.
    pub fn imu_path(&self) -> Option<&Path> {
        self.imu.as_ref().map(ImuServer::path)
    }

    /// The MoCap radio's terminal, if a sensor reads it.
    pub fn mocap_path(&self) -> Option<&Path> {
        self.mocap.as_ref().map(|(path, _)| path.as_path())
    }

    /// The radio's counters so far, if it emits.
    pub fn mocap_stats(&self) -> Option<MocapEmitterStats> {
        lock(&self.physics).mocap_stats()
    }

    /// Board `board`'s terminal.
    pub fn board_path(&self, board: usize) -> Option<&std::path::Path> {
        self.server.path(board)
    }

    /// Board `board`'s emulated device while it is served (lock it with
    /// [`lock_device`]): to read its axes' state and counters, or to inject a fault such as a
    /// lost response.
    pub fn device(&self, board: usize) -> Option<SharedOdrive> {
        self.server.device(board)
    }

    /// Runs `f` on the coupled simulation under its lock, so that it sees no half-done step
    /// (between a lockstep host's cycles the simulation waits for the next commands): a test
    /// reads the true state through it, or corrupts the next MoCap packet.
    pub fn with_physics<R>(&self, f: impl FnOnce(&mut FileOdrivePhysics) -> R) -> R {
        f(&mut lock(&self.physics))
    }

    /// Whether the server still runs.
    pub fn is_running(&self) -> bool {
        self.server.is_running()
    }

    /// Stops serving; the control periods simulated and why the simulation stopped, if it did.
    pub fn stop(self) -> Result<(u64, Option<String>), String> {
        self.server.stop().map_err(|e| e.to_string())?;
        if let Some(imu) = self.imu {
            imu.stop()?;
        }
        let physics = lock(&self.physics);
        Ok((physics.steps(), physics.failure().map(ToString::to_string)))
    }
}

/// The boards `bus` names, at boot, with their actuators' torque constant and (0.4.x) counts
/// per turn set on every axis (what `upright emulate --robot FILE` serves, and in-memory tests
/// drive).
pub fn emulated_boards(bus: &FileOdriveBus) -> Result<Vec<EmulatedOdrive>, OdriveError> {
    (0..bus.ports.len())
        .map(|board| {
            let kt = bus
                .axes
                .iter()
                .find_map(|a| a.actuator.filter(|_| a.board == board))
                .map_or(1.0 / upright_sim::motor_odrive::AMPS_PER_NM, |i| {
                    bus.actuators[i].1
                });
            let mut device = EmulatedOdrive::new(DeviceConfig {
                axes: 2,
                serial_number: 0x0000_3548_375A_4000 + board as u64,
                torque_constant: kt as f32,
                ..DeviceConfig::new(bus.firmware)
            })?;
            if bus.firmware == FirmwareVersion::V0_4 {
                for axis in 0..2 {
                    if let Some(name) = bus.firmware.axis_path(axis, AxisSignal::EncoderCpr) {
                        device.set_value(&name, Value::I32(EMULATED_CPR))?;
                    }
                }
            }
            Ok(device)
        })
        .collect()
}
