//! A robot file's simulation behind an emulated Dynamixel bus: [`FileBusPhysics`] is a
//! [`BusHook`] that steps the simulation by one control period each time the host's Sync Write
//! of the goals arrives (from the goals and Torque Enable the driving servos hold), then writes
//! every servo's Present Position and Velocity back from the joint it sits on, and the IMU's
//! state block from the link it is fixed to (a new Sample Count each period). Held servos are
//! not simulated: they report where they were put. A host running read → compute → write over
//! the bus balances the simulated robot through the protocol, in lockstep with sim time; the
//! servos' clocks run in that sim time too.

use super::file_bus::{FileBus, Goal};
use crate::config::RobotConfig;
use std::f64::consts::TAU;
use std::time::Duration;
use upright_drivers::dynamixel::control_table::address;
use upright_drivers::dynamixel::device::{BusHook, EmulatedBus, EmulatedImu, EmulatedServo};
use upright_drivers::dynamixel::units::{current_to_amps, rad_to_position, rpm_to_velocity};
use upright_drivers::dynamixel::{ImuState, Instruction, InstructionPacket, PresentState};
use upright_sim::{RobotSim, SimError};

/// A bus with the servos and the IMU `bus` names, at factory defaults.
pub fn file_bus_devices(bus: &FileBus) -> EmulatedBus {
    let mut emulated = EmulatedBus::new();
    for id in bus.ids() {
        emulated.add(EmulatedServo::new(id));
    }
    if let Some(imu) = &bus.imu {
        emulated.add_imu(EmulatedImu::new(imu.id));
    }
    emulated
}

/// A robot file's simulation coupled to its emulated bus.
pub struct FileBusPhysics {
    sim: RobotSim,
    bus: FileBus,
    steps: u64,
    /// Steps after which the bus loses its next reply (a missing status packet).
    drops: Vec<u64>,
    /// Whether the last step ran with the drivers enabled (every one's torque on in the mode).
    last_enabled: bool,
    failure: Option<SimError>,
    /// Per servo: -1 where it is mounted the other way round from what the file says.
    mounting: Vec<f64>,
}

impl FileBusPhysics {
    /// Couples `sim` (at the loop's rate) to the devices of `bus`, `config`'s URDF naming
    /// their joints and link.
    pub fn new(sim: RobotSim, bus: &FileBus, config: &RobotConfig) -> Result<Self, String> {
        let file = config.urdf.as_deref().unwrap_or("the URDF");
        for servo in &bus.servos {
            if sim.plant().joint_motion(&servo.joint).is_none() {
                return Err(format!(
                    "servo {}: joint `{}` is not a movable joint of {file}",
                    servo.id, servo.joint
                ));
            }
        }
        if let Some(link) = bus.imu.as_ref().and_then(|imu| imu.link.as_deref()) {
            if sim.plant().link_motion(link).is_none() {
                return Err(format!("the IMU's link `{link}` is not a link of {file}"));
            }
        }
        Ok(Self {
            sim,
            bus: bus.clone(),
            mounting: vec![1.0; bus.servos.len()],
            steps: 0,
            drops: Vec::new(),
            last_enabled: false,
            failure: None,
        })
    }

    /// Loses the reply the bus would send next after step `step` (0: before the first).
    pub fn drop_reply_at(mut self, step: u64) -> Self {
        self.drops.push(step);
        self
    }

    /// Mounts the servos of `ids` the other way round from what the file says (a positive goal
    /// turns the joint negative, a positive joint motion reads negative): what `upright probe`
    /// is for. Returns the IDs that are not on the bus.
    pub fn flip(&mut self, ids: &[u8]) -> Vec<u8> {
        let mut unknown = Vec::new();
        for &id in ids {
            match self.bus.servos.iter().position(|s| s.id == id) {
                Some(i) => self.mounting[i] = -1.0,
                None => unknown.push(id),
            }
        }
        unknown
    }

    /// The simulation.
    pub fn sim(&self) -> &RobotSim {
        &self.sim
    }

    /// Control periods simulated so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Whether the last step ran with the drivers enabled (every driving servo's torque on in
    /// the bus's mode); `false` before the first.
    pub fn last_enabled(&self) -> bool {
        self.last_enabled
    }

    /// Why the simulation stopped stepping, if it did.
    pub fn failure(&self) -> Option<&SimError> {
        self.failure.as_ref()
    }

    /// Writes the simulation's present state into the devices (before serving), and loses a
    /// reply if one is due at step 0.
    pub fn publish(&mut self, emulated: &mut EmulatedBus) {
        self.write_back(emulated);
        self.run_drops(emulated);
    }

    fn run_drops(&self, emulated: &mut EmulatedBus) {
        let due = self.drops.iter().filter(|&&at| at == self.steps).count();
        if due > 0 {
            emulated.drop_replies(u32::try_from(due).unwrap_or(u32::MAX));
        }
    }

    fn step(&mut self, emulated: &mut EmulatedBus) {
        if self.failure.is_some() {
            return;
        }
        let (command, enable) = self.command(emulated);
        self.last_enabled = enable;
        if let Err(error) = self.sim.advance(&command, enable) {
            self.failure = Some(error);
            return;
        }
        self.steps += 1;
        let dt = self.sim.timing().control_period;
        emulated.advance(Duration::from_secs_f64(dt));
        self.write_back(emulated);
        self.run_drops(emulated);
    }

    /// The drivers' goals in actuator units; enabled when every driver has torque on in the
    /// bus's mode.
    fn command(&self, emulated: &EmulatedBus) -> (Vec<f64>, bool) {
        let mut enable = true;
        let mut command = Vec::new();
        let driving = self.bus.servos.iter().zip(&self.mounting);
        for (servo, mounting) in driving.filter(|(s, _)| s.actuator.is_some()) {
            match emulated.servo(servo.id).map(EmulatedServo::command) {
                Some(d) if d.torque_enabled && d.operating_mode == self.bus.goal.mode() => {
                    let goal = match self.bus.goal {
                        Goal::Pwm => f64::from(d.goal_pwm),
                        Goal::Current => current_to_amps(d.goal_current),
                    };
                    // The simulation mounts the motor as the file says; a flipped servo
                    // turns the other way.
                    command.push(mounting * goal);
                }
                _ => {
                    enable = false;
                    command.push(0.0);
                }
            }
        }
        (command, enable)
    }

    fn write_back(&mut self, emulated: &mut EmulatedBus) {
        let plant = self.sim.plant();
        for (servo, mounting) in self.bus.servos.iter().zip(&self.mounting) {
            let Some((position, rate)) = plant.joint_motion(&servo.joint) else {
                continue;
            };
            // The servo's own frame: its direction as mounted, shaft radians through the pulley.
            let scale = mounting * servo.direction / servo.travel_per_rad;
            let Some(s) = emulated.servo_mut(servo.id) else {
                continue;
            };
            let drive = s.command();
            let pwm = if drive.torque_enabled && servo.actuator.is_some() {
                drive.goal_pwm
            } else {
                0
            };
            s.set_present(PresentState {
                pwm,
                current: 0,
                velocity: rpm_to_velocity(scale * rate * 60.0 / TAU),
                position: rad_to_position(scale * position),
            });
        }
        let Some(imu) = &self.bus.imu else { return };
        let motion = imu.link.as_deref().and_then(|l| plant.link_motion(l));
        let (pitch, rates) = motion.unwrap_or_default();
        let sample = (self.steps % (1 << 16)) as u16;
        if let Some(device) = emulated.imu_mut(imu.id) {
            device.set_state(&ImuState::of_body(pitch, rates, sample));
        }
    }
}

impl BusHook for FileBusPhysics {
    /// A Sync Write of the goals is the host's command for the coming period: step.
    fn after_packet(&mut self, emulated: &mut EmulatedBus, packet: &InstructionPacket<'_>) {
        if let Instruction::SyncWrite { address: at, .. } = packet.instruction {
            if at == address::GOAL_PWM || at == address::GOAL_CURRENT {
                self.step(emulated);
            }
        }
    }

    /// The servos' clocks run in sim time, one control period per step.
    fn keeps_time(&self) -> bool {
        true
    }
}
