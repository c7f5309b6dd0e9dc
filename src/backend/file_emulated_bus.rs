//! A robot file's simulation behind an emulated Dynamixel bus: [`FileBusPhysics`] is a
//! [`BusHook`] that steps the simulation by one control period each time the host's Sync Write
//! of the goals arrives (from the goals and Torque Enable the driving servos hold), then writes
//! every servo's Present Position and Velocity back from the joints they sit on. A host running
//! read → compute → write over the bus balances the simulated robot through the protocol, in
//! lockstep with sim time; the servos' clocks run in that sim time too.

use super::file_bus::{joint_states, FileBus, Goal};
use crate::config::RobotConfig;
use std::f64::consts::TAU;
use std::time::Duration;
use upright_drivers::dynamixel::control_table::address;
use upright_drivers::dynamixel::device::{BusHook, EmulatedBus, EmulatedServo};
use upright_drivers::dynamixel::units::{current_to_amps, rad_to_position, rpm_to_velocity};
use upright_drivers::dynamixel::{Instruction, InstructionPacket, PresentState};
use upright_sim::{RobotSim, SimError};

/// A bus with the servos `bus` names, at factory defaults.
pub fn file_bus_devices(bus: &FileBus) -> EmulatedBus {
    let mut emulated = EmulatedBus::new();
    for id in bus.ids() {
        emulated.add(EmulatedServo::new(id));
    }
    emulated
}

/// A robot file's simulation coupled to its emulated bus.
pub struct FileBusPhysics {
    sim: RobotSim,
    bus: FileBus,
    /// Per servo: the indices of its joint's position and velocity states.
    joint_states: Vec<(usize, usize)>,
    steps: u64,
    failure: Option<SimError>,
    /// Per servo: -1 where it is mounted the other way round from what the file says.
    mounting: Vec<f64>,
}

impl FileBusPhysics {
    /// Couples `sim` (at the loop's rate) to the servos of `bus`, `config` naming the states.
    pub fn new(sim: RobotSim, bus: &FileBus, config: &RobotConfig) -> Result<Self, String> {
        let joint_states = bus
            .servos
            .iter()
            .map(|s| joint_states(config, &s.joint))
            .collect::<Result<_, String>>()?;
        Ok(Self {
            sim,
            bus: bus.clone(),
            mounting: vec![1.0; bus.servos.len()],
            joint_states,
            steps: 0,
            failure: None,
        })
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

    /// Why the simulation stopped stepping, if it did.
    pub fn failure(&self) -> Option<&SimError> {
        self.failure.as_ref()
    }

    /// Writes the simulation's present state into the servos (before serving).
    pub fn publish(&mut self, emulated: &mut EmulatedBus) {
        self.write_back(emulated);
    }

    fn step(&mut self, emulated: &mut EmulatedBus) {
        if self.failure.is_some() {
            return;
        }
        let (command, enable) = self.command(emulated);
        if let Err(error) = self.sim.advance(&command, enable) {
            self.failure = Some(error);
            return;
        }
        self.steps += 1;
        let dt = self.sim.timing().control_period;
        emulated.advance(Duration::from_secs_f64(dt));
        self.write_back(emulated);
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
        let x = self.sim.plant().state();
        let servos = self.bus.servos.iter().zip(&self.mounting);
        for ((servo, mounting), &(p, v)) in servos.zip(&self.joint_states) {
            // The servo's own frame: its direction as mounted, shaft radians through the pulley.
            let scale = mounting * servo.direction / servo.travel_per_rad;
            let present = PresentState {
                pwm: 0,
                current: 0,
                velocity: rpm_to_velocity(scale * x[v] * 60.0 / TAU),
                position: rad_to_position(scale * x[p]),
            };
            if let Some(s) = emulated.servo_mut(servo.id) {
                s.set_present(present);
            }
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
