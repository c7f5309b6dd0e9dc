//! The simulated Bbot behind an emulated Dynamixel bus: [`BbotBusPhysics`] is a [`BusHook`]
//! that steps the simulation by one control period every time the host's Sync Write of Goal
//! PWM arrives, from the Goal PWM and Torque Enable the emulated wheel servos hold, then writes
//! back the wheels' Present PWM, Current, Velocity and Position and the IMU's state block. A
//! host that runs read → compute → write over the bus (a [`PtyServer`] serving
//! [`bbot_bus`] with this hook) therefore balances the simulated robot through the protocol,
//! in lockstep with sim time whatever the wall-clock speed of either side. The servos' own
//! clocks (Realtime Tick, the bus watchdog) run in that sim time too, so a host descheduled on
//! a loaded machine does not trip a bus watchdog it never missed in sim time.
//!
//! Directions: the simulation counts forward as positive; a wheel with direction -1 in the
//! config is mounted mirrored, so its servo sees the negated command and reports the negated
//! motion. The legs are not simulated (their servos report where they were put).
//!
//! [`PtyServer`]: upright_drivers::dynamixel::PtyServer

use super::bbot_bus_config::BbotBusConfig;
use std::f64::consts::TAU;
use std::time::Duration;
use upright_core::CommandFrame;
use upright_drivers::dynamixel::control_table::address;
use upright_drivers::dynamixel::device::{BusHook, EmulatedBus, EmulatedImu, EmulatedServo};
use upright_drivers::dynamixel::units::{amps_to_current, rad_to_position, rpm_to_velocity};
use upright_drivers::dynamixel::xm430_setup::PWM_MODE;
use upright_drivers::dynamixel::{ImuState, Instruction, InstructionPacket, PresentState};
use upright_sim::{Bbot, SimError};

/// XM430-W210 stall current at 12 V (A), with its 3.0 N·m stall torque: Present Current is
/// the simulated motor torque scaled by their ratio.
pub const STALL_CURRENT: f64 = 2.3;

/// A bus with the servos and the IMU `bus` names, at factory defaults.
pub fn bbot_bus(bus: &BbotBusConfig) -> EmulatedBus {
    let mut emulated = EmulatedBus::new();
    for id in bus.servo_ids() {
        emulated.add(EmulatedServo::new(id));
    }
    emulated.add_imu(EmulatedImu::new(bus.imu_id));
    emulated
}

/// A scripted event of a run, at a number of simulation steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BusEvent {
    /// A horizontal impulse on the body (N·s).
    Push(f64),
    /// The next reply the bus would send is lost (a missing status packet).
    DropReply,
}

/// The simulated Bbot coupled to an emulated bus.
pub struct BbotBusPhysics {
    bot: Bbot,
    bus: BbotBusConfig,
    /// Wheel angles in the servos' frames (rad), integrated from their speeds.
    angles: [f64; 2],
    steps: u64,
    last_command: CommandFrame<2>,
    events: Vec<(u64, BusEvent)>,
    failure: Option<SimError>,
}

impl BbotBusPhysics {
    /// Couples `bot` (built at the loop's rate: one step is one control period) to the
    /// devices `bus` names.
    pub fn new(bot: Bbot, bus: &BbotBusConfig) -> Self {
        Self {
            bot,
            bus: bus.clone(),
            angles: [0.0; 2],
            steps: 0,
            last_command: CommandFrame::SAFE,
            events: Vec::new(),
            failure: None,
        }
    }

    /// Schedules `event` for right after step `step` (0: before the first).
    pub fn at_step(mut self, step: u64, event: BusEvent) -> Self {
        self.events.push((step, event));
        self
    }

    /// The simulation (its true state).
    pub fn bot(&self) -> &Bbot {
        &self.bot
    }

    /// Control periods simulated so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The command the last step ran under (forward frame; `enable`: both wheels' torque on).
    pub fn last_command(&self) -> CommandFrame<2> {
        self.last_command
    }

    /// Why the simulation stopped stepping, if it did (it diverged).
    pub fn failure(&self) -> Option<&SimError> {
        self.failure.as_ref()
    }

    /// Writes the simulation's present state into the devices (before serving, so the first
    /// read sees the initial state), and runs the events due at step 0.
    pub fn publish(&mut self, emulated: &mut EmulatedBus) {
        self.write_back(emulated, 0.0);
        self.run_events(emulated);
    }

    /// One control period under the goals the wheel servos hold.
    fn step(&mut self, emulated: &mut EmulatedBus) {
        if self.failure.is_some() {
            return;
        }
        let command = self.command(emulated);
        self.last_command = command;
        if let Err(error) = self.bot.advance(&command) {
            self.failure = Some(error);
            return;
        }
        self.steps += 1;
        let dt = self.bot.timing().control_period;
        // The servos live in sim time too: one control period has passed for them.
        emulated.advance(Duration::from_secs_f64(dt));
        self.write_back(emulated, dt);
        self.run_events(emulated);
    }

    /// The sim's command from the servos: Goal PWM in the forward frame, enabled when both
    /// wheels are in PWM mode with torque on.
    fn command(&self, emulated: &EmulatedBus) -> CommandFrame<2> {
        let mut command = CommandFrame::<2> {
            values: [0.0; 2],
            enable: true,
        };
        for (i, &id) in self.bus.wheel_ids.iter().enumerate() {
            match emulated.servo(id).map(EmulatedServo::command) {
                Some(drive) if drive.torque_enabled && drive.operating_mode == PWM_MODE => {
                    command.values[i] = self.bus.directions[i] * f64::from(drive.goal_pwm);
                }
                _ => command.enable = false,
            }
        }
        command
    }

    /// Feeds the wheels' present state and the IMU sample after `dt` of motion.
    fn write_back(&mut self, emulated: &mut EmulatedBus, dt: f64) {
        let frame = self.bot.frame();
        let [pitch, pitch_rate, yaw_rate, left, right] = frame.values;
        let sample = u16::try_from(self.steps % (1 << 16)).unwrap_or(0);
        if let Some(imu) = emulated.imu_mut(self.bus.imu_id) {
            imu.set_state(&ImuState::planar(pitch, pitch_rate, yaw_rate, sample));
        }
        for (i, speed) in [left, right].into_iter().enumerate() {
            let servo_speed = self.bus.directions[i] * speed;
            self.angles[i] += servo_speed * dt;
            let present = self.present(i, servo_speed, emulated);
            if let Some(servo) = emulated.servo_mut(self.bus.wheel_ids[i]) {
                servo.set_present(present);
            }
        }
    }

    /// Wheel `i`'s present state, in its servo's frame.
    fn present(&self, i: usize, servo_speed: f64, emulated: &EmulatedBus) -> PresentState {
        let motor = &self.bot.plant().motors()[i];
        let params = motor.params();
        let torque = params.torque(motor.voltage(), self.bus.directions[i] * servo_speed);
        let drive = emulated
            .servo(self.bus.wheel_ids[i])
            .map(EmulatedServo::command);
        let pwm = drive.filter(|d| d.torque_enabled).map_or(0, |d| d.goal_pwm);
        PresentState {
            pwm,
            current: amps_to_current(
                self.bus.directions[i] * torque / params.stall_torque * STALL_CURRENT,
            ),
            velocity: rpm_to_velocity(servo_speed * 60.0 / TAU),
            position: rad_to_position(self.angles[i]),
        }
    }

    fn run_events(&mut self, emulated: &mut EmulatedBus) {
        let steps = self.steps;
        for &(_, event) in self.events.iter().filter(|(at, _)| *at == steps) {
            match event {
                BusEvent::Push(impulse) => self.bot.plant_mut().push(impulse),
                BusEvent::DropReply => emulated.drop_replies(1),
            }
        }
    }
}

impl BusHook for BbotBusPhysics {
    /// A Sync Write of Goal PWM is the host's command for the coming period: step.
    fn after_packet(&mut self, emulated: &mut EmulatedBus, packet: &InstructionPacket<'_>) {
        if let Instruction::SyncWrite {
            address: address::GOAL_PWM,
            ..
        } = packet.instruction
        {
            self.step(emulated);
        }
    }

    /// The servos' clocks (Realtime Tick, bus watchdog) run in sim time, one control period per
    /// step: the host is in lockstep with the simulation, whatever the wall clock says.
    fn keeps_time(&self) -> bool {
        true
    }
}
