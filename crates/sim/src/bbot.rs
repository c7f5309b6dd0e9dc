//! Bbot: a body on two XM430-W210 wheels in PWM mode, an IMU and the servos' wheel speeds.
//!
//! Sensor frame (NY = 5): pitch (rad, positive = top forward), pitch rate and yaw rate (rad/s,
//! body frame), left and right wheel speed relative to the body (rad/s, positive = forward).
//! Command frame (NU = 2): Goal PWM left, right (±885 = ±100 % duty).

use std::path::PathBuf;

use rapier3d::math::{Pose, Real, Rotation, Vector};
use urdf_rs::Geometry;

use crate::effects::{record, ComOffset, Effect, Friction};
use crate::input_chain::InputEffects;
use crate::lockstep::{ChannelNames, Lockstep, Plant};
use crate::motor_xm430::{Xm430, Xm430Params};
use crate::robot_world::{body_rate, pitch_of, wrap_angle, RobotWorld, RotaryJoint, WorldOptions};
use crate::sensor_channel::{ChannelSpec, SensorEffects};
use crate::timing::Timing;
use crate::urdf_model::RobotDescription;
use crate::{Result, SimError};

/// Bbot's URDF, embedded so the default robot needs no file: the crate's copy of
/// `robots/bbot.urdf` (inside the crate, so its package builds; `tests/embedded_urdf.rs` checks
/// the two are the same).
pub const BBOT_URDF: &str = include_str!("../urdf/bbot.urdf");

/// Sensor channel names, in frame order.
pub const BBOT_SENSORS: [&str; 5] = [
    "pitch",
    "pitch_rate",
    "yaw_rate",
    "wheel_velocity_left",
    "wheel_velocity_right",
];
/// Actuator names, in frame order.
pub const BBOT_ACTUATORS: [&str; 2] = ["pwm_left", "pwm_right"];

const BODY: &str = "body";
const WHEELS: [&str; 2] = ["wheel_left_joint", "wheel_right_joint"];

/// Everything that defines a Bbot run.
#[derive(Clone, Debug, PartialEq)]
pub struct BbotConfig {
    /// URDF file; `None` uses the embedded [`BBOT_URDF`].
    pub urdf: Option<PathBuf>,
    /// Controller rate (Hz); the report ran at 80.
    pub control_hz: f64,
    /// Largest physics step (s).
    pub max_physics_dt: f64,
    /// Seed of every random stream of the run.
    pub seed: u64,
    /// Servo constants (both wheels).
    pub motor: Xm430Params,
    /// Effects on each PWM command.
    pub inputs: [InputEffects; 2],
    /// Friction in each wheel's drivetrain.
    pub wheel_friction: [Option<Effect<Friction>>; 2],
    /// Shift of the body's centre of mass from the URDF value.
    pub com_offset: Option<Effect<ComOffset>>,
    /// Effects on each sensor channel.
    pub sensors: [SensorEffects; 5],
    /// Pitch at t = 0 (rad).
    pub initial_pitch: f64,
}

impl Default for BbotConfig {
    fn default() -> Self {
        Self {
            urdf: None,
            control_hz: 80.0,
            max_physics_dt: 1e-3,
            seed: 0,
            motor: Xm430Params::default(),
            inputs: [InputEffects::default(); 2],
            wheel_friction: [None; 2],
            com_offset: None,
            sensors: [SensorEffects::default(); 5],
            initial_pitch: 0.0,
        }
    }
}

/// Planar (sagittal) state of Bbot, both wheels together.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BbotPlanarState {
    /// Wheel angle relative to the body (rad).
    pub wheel_angle: f64,
    /// Body pitch (rad).
    pub pitch: f64,
    /// Wheel speed relative to the body (rad/s).
    pub wheel_rate: f64,
    /// Pitch rate (rad/s).
    pub pitch_rate: f64,
}

/// Bbot's physics: the world, the two servos and their drivetrain friction.
pub struct BbotPlant {
    world: RobotWorld,
    body: rapier3d::prelude::RigidBodyHandle,
    wheels: [RotaryJoint; 2],
    motors: [Xm430; 2],
    friction: [Option<Friction>; 2],
    pwm: [f64; 2],
    enabled: bool,
    wheel_radius: f64,
    axle_height: f64,
    wheel_angle: [f64; 2],
    last_wrapped: [f64; 2],
}

/// A Bbot run: the plant in lockstep with a controller; implements `Hardware<5, 2>`.
pub type Bbot = Lockstep<BbotPlant, 5, 2>;

/// Simulated time the plant settles onto its wheels before a run (s).
const SETTLE_S: f64 = 0.5;
/// Most physics steps settling may take: [`SETTLE_S`] at 5 µs steps. A finer physics step (a
/// control rate above 200 kHz) is refused before any work starts, instead of stepping for hours.
pub const MAX_SETTLE_STEPS: usize = 100_000;

/// The physics steps settling takes at step `dt`, or why that is too many.
fn settle_steps(dt: f64) -> Result<usize> {
    let steps = (SETTLE_S / dt).floor();
    if steps <= MAX_SETTLE_STEPS as f64 {
        Ok(steps as usize)
    } else {
        Err(SimError::InvalidConfig {
            field: "physics_dt",
            value: dt,
            reason: "must be >= 5e-6 s (control_hz <= 200 kHz): settling would take more than 100000 physics steps",
        })
    }
}

impl Lockstep<BbotPlant, 5, 2> {
    /// Builds a Bbot run from its configuration.
    pub fn bbot(config: &BbotConfig) -> Result<Self> {
        Self::bbot_until(config, &|| false)
    }

    /// [`Self::bbot`], giving up with [`SimError::Stopped`] once `stop` answers true. It is
    /// asked before every physics step of the settling, the one long part of building.
    pub fn bbot_until(config: &BbotConfig, stop: &dyn Fn() -> bool) -> Result<Self> {
        let timing = Timing::new(config.control_hz, config.max_physics_dt)?;
        let settle = settle_steps(timing.physics_dt)?;
        let mut plant = BbotPlant::build(config, timing.physics_dt)?;
        plant.settle(settle, stop)?;
        plant.set_planar_state(&BbotPlanarState {
            pitch: config.initial_pitch,
            ..BbotPlanarState::default()
        });
        let specs = config.sensors.map(|effects| ChannelSpec {
            period: timing.control_period,
            effects,
        });
        let names = ChannelNames {
            sensors: BBOT_SENSORS,
            actuators: BBOT_ACTUATORS,
        };
        let mut sim = Self::new(plant, timing, &config.inputs, &specs, names, config.seed)?;
        let mut extra = Vec::new();
        record(&config.com_offset, BODY, &mut extra)?;
        for (f, joint) in config.wheel_friction.iter().zip(WHEELS) {
            record(f, joint, &mut extra)?;
        }
        sim.add_records(extra);
        Ok(sim)
    }
}

impl BbotPlant {
    fn build(config: &BbotConfig, dt: f64) -> Result<Self> {
        let mut description = match &config.urdf {
            Some(path) => RobotDescription::load(path)?,
            None => RobotDescription::parse(BBOT_URDF, "robots/bbot.urdf".into(), ".".into())?,
        };
        if let Some(offset) = &config.com_offset {
            offset.params.apply(&mut description, BODY)?;
        }
        let wheel_radius = sphere_radius(&description, "wheel_left")?;
        let options = WorldOptions {
            ground: true,
            ..WorldOptions::default()
        };
        let world = RobotWorld::build(description, options, dt)?;
        let wheels = [
            world.rotary_joint(WHEELS[0])?,
            world.rotary_joint(WHEELS[1])?,
        ];
        let motor = Xm430::new(config.motor)?;
        Ok(Self {
            body: world.link(BODY)?,
            world,
            wheels,
            motors: [motor; 2],
            friction: config.wheel_friction.map(|f| f.map(|e| e.params)),
            pwm: [0.0; 2],
            enabled: false,
            wheel_radius,
            axle_height: wheel_radius,
            wheel_angle: [0.0; 2],
            last_wrapped: [0.0; 2],
        })
    }

    /// Lets the soft wheel contacts take the weight with the robot exactly upright, and keeps
    /// the resulting axle height: states set later then start in contact equilibrium, instead
    /// of in a partial free fall that would corrupt the first steps (and the linearization).
    /// Takes `steps` physics steps, asking `stop` before each.
    fn settle(&mut self, steps: usize, stop: &dyn Fn() -> bool) -> Result<()> {
        self.set_planar_state(&BbotPlanarState::default());
        for _ in 0..steps {
            if stop() {
                return Err(SimError::Stopped {
                    during: "settling the simulated Bbot",
                });
            }
            self.world.step();
        }
        self.axle_height = self.world.body(self.body).translation().z as f64;
        Ok(())
    }

    /// The physics world.
    pub fn world(&self) -> &RobotWorld {
        &self.world
    }

    /// The physics world, mutably (solver settings, extra bodies).
    pub fn world_mut(&mut self) -> &mut RobotWorld {
        &mut self.world
    }

    /// Wheel radius read from the URDF collision sphere (m).
    pub fn wheel_radius(&self) -> f64 {
        self.wheel_radius
    }

    /// The servos (for their constants and applied voltages).
    pub fn motors(&self) -> &[Xm430; 2] {
        &self.motors
    }

    /// The servos, mutably (to set the voltage state).
    pub fn motors_mut(&mut self) -> &mut [Xm430; 2] {
        &mut self.motors
    }

    /// True planar state, averaged over the two wheels; wheel angles are unwrapped.
    pub fn planar_state(&self) -> BbotPlanarState {
        let body = self.world.body(self.body);
        BbotPlanarState {
            wheel_angle: 0.5 * (self.wheel_angle[0] + self.wheel_angle[1]),
            pitch: pitch_of(body.rotation()),
            wheel_rate: 0.5
                * (self.world.joint_velocity(&self.wheels[0])
                    + self.world.joint_velocity(&self.wheels[1])),
            pitch_rate: body_rate(body)[1],
        }
    }

    /// Places Bbot upright on the ground at x = 0, rolling without slip, in `state`.
    pub fn set_planar_state(&mut self, state: &BbotPlanarState) {
        let r = self.wheel_radius;
        let axle = Vector::new(0.0, 0.0, self.axle_height as Real);
        let body_rot = Rotation::from_axis_angle(Vector::Y, state.pitch as Real);
        let wheel_rot =
            Rotation::from_axis_angle(Vector::Y, (state.pitch + state.wheel_angle) as Real);
        let ground_speed = r * (state.pitch_rate + state.wheel_rate);
        let v_axle = Vector::new(ground_speed as Real, 0.0, 0.0);
        let pitch_w = Vector::new(0.0, state.pitch_rate as Real, 0.0);
        let wheel_w = Vector::new(0.0, (state.pitch_rate + state.wheel_rate) as Real, 0.0);
        let body = self.world.body_mut(self.body);
        body.set_position(Pose::from_parts(axle, body_rot), true);
        let com = body.position() * body.local_center_of_mass();
        body.set_linvel(v_axle + pitch_w.cross(com - axle), true);
        body.set_angvel(pitch_w, true);
        for joint in self.wheels {
            let offset = self.joint_offset(&joint);
            let wheel = self.world.body_mut(joint.child);
            wheel.set_position(Pose::from_parts(axle + offset, wheel_rot), true);
            wheel.set_linvel(v_axle, true);
            wheel.set_angvel(wheel_w, true);
        }
        for (i, joint) in self.wheels.iter().enumerate() {
            self.last_wrapped[i] = self.world.joint_angle(joint);
            self.wheel_angle[i] = state.wheel_angle;
        }
    }

    /// Pushes the body with a horizontal impulse (N·s) along x at its centre of mass.
    pub fn push(&mut self, impulse: f64) {
        self.world
            .body_mut(self.body)
            .apply_impulse(Vector::new(impulse as Real, 0.0, 0.0), true);
    }

    /// Planar accelerations [wheel, pitch] over one physics step from `state` with a torque of
    /// `torque` on each wheel and the servos' back-EMF off: the mechanical part only, because
    /// the implicit motor damping settles within a step and would mask the accelerations. The
    /// motor is added analytically in [`crate::bbot_model`].
    pub fn planar_accelerations(&mut self, state: &BbotPlanarState, torque: f64) -> [f64; 2] {
        self.set_planar_state(state);
        for joint in self.wheels {
            self.world.set_dc_motor(&joint, 0.0, 0.0, 0.0);
            self.world.apply_joint_torque(&joint, torque);
        }
        let dt = self.world.dt();
        self.world.step();
        self.track_wheels();
        let after = self.planar_state();
        [
            (after.wheel_rate - state.wheel_rate) / dt,
            (after.pitch_rate - state.pitch_rate) / dt,
        ]
    }

    fn joint_offset(&self, joint: &RotaryJoint) -> Vector {
        let parent = self.world.body(joint.parent).position();
        let child = self.world.body(joint.child).position();
        // Wheels sit on the axle line; keep only the lateral offset, which pitch does not move.
        Vector::new(0.0, (child.translation - parent.translation).y, 0.0)
    }

    fn apply_motors(&mut self) {
        for i in 0..2 {
            let joint = self.wheels[i];
            let p = *self.motors[i].params();
            if self.enabled {
                let speed = p.free_speed(self.motors[i].voltage());
                self.world
                    .set_dc_motor(&joint, speed, p.electrical_damping(), joint.limits.effort);
            } else {
                // Torque off: the H-bridge floats, the wheel turns freely (a zero-damping motor
                // would be a brake, see `RobotWorld::release_motor`).
                self.world.release_motor(&joint);
            }
            if let Some(f) = self.friction[i] {
                let omega = self.world.joint_velocity(&joint);
                self.world.apply_joint_torque(&joint, f.torque(omega));
            }
        }
    }

    fn track_wheels(&mut self) {
        for i in 0..2 {
            let wrapped = self.world.joint_angle(&self.wheels[i]);
            self.wheel_angle[i] += wrap_angle(wrapped - self.last_wrapped[i]);
            self.last_wrapped[i] = wrapped;
        }
    }
}

impl Plant<5, 2> for BbotPlant {
    fn latch(&mut self, command: Option<[f64; 2]>) {
        self.enabled = command.is_some();
        self.pwm = command.unwrap_or([0.0; 2]);
    }

    fn substep(&mut self, dt: f64) {
        for (m, pwm) in self.motors.iter_mut().zip(self.pwm) {
            // Torque off: the H-bridge floats, so there is neither drive nor back-EMF braking.
            m.advance(if self.enabled { pwm } else { 0.0 }, dt);
        }
        self.apply_motors();
        self.world.step();
        self.track_wheels();
    }

    fn truth(&self) -> [f64; 5] {
        let body = self.world.body(self.body);
        let rate = body_rate(body);
        [
            pitch_of(body.rotation()),
            rate[1],
            rate[2],
            self.world.joint_velocity(&self.wheels[0]),
            self.world.joint_velocity(&self.wheels[1]),
        ]
    }

    fn diverged(&self) -> bool {
        self.world.diverged()
    }
}

fn sphere_radius(description: &RobotDescription, link: &str) -> Result<f64> {
    let found = description.robot.links.iter().find(|l| l.name == link);
    let shape = found.and_then(|l| l.collision.first()).map(|c| &c.geometry);
    match shape {
        Some(Geometry::Sphere { radius }) => Ok(*radius),
        _ => Err(SimError::MissingLink {
            file: description.file.clone(),
            link: format!("{link} (with a sphere collision shape)"),
        }),
    }
}
