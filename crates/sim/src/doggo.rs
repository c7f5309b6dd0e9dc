//! Doggo balancing on its hind legs: the report's planar 3-DOF model (θ1, θ2, φ), the lumped
//! hind legs pinned at the feet with motors at knee and hip, two ODrive axes in current control,
//! body angle from motion capture.
//!
//! Sensor frame (NY = 5), the report's Kalman measurement vector: φ (MoCap, rad), θ1, θ2
//! (encoders, rad), θ̇1, θ̇2 (encoder velocities, rad/s). Command frame (NU = 2): current on
//! the knee and hip axes (A).
//!
//! Doggo's real leg is a five-bar whose motors carry the body's weight. The lumped serial leg
//! here is one side of it (0.162 m shank, 0.09 m thigh) bent at the knee, so the standing
//! posture (zero joint angles, the bend being in the URDF's joint origins) needs a holding
//! torque at the knee; the report's model has none (its equilibrium is at u = 0). The plant
//! adds that holding current to every enabled command ([`DoggoPlant::holding_current`], the
//! feed-forward of the sim's own equilibrium), so a controller commands currents about it, as
//! the linearizations in [`crate::doggo_model`] are taken about it.

use std::path::PathBuf;

use rapier3d::math::{Real, Vector};
use rapier3d::prelude::RigidBodyHandle;

use crate::doggo_kinematics::LegChain;
use crate::effects::{record, ComOffset, Deadband, Effect, Friction, Spikes, Transport};
use crate::input_chain::InputEffects;
use crate::lockstep::{ChannelNames, Lockstep, Plant};
use crate::motor_odrive::{OdriveParams, ODRIVE_DEADBAND_A};
use crate::robot_world::{pitch_of, JointRef, RobotWorld, RotaryJoint, WorldOptions};
use crate::sensor_channel::{ChannelSpec, SensorEffects};
use crate::timing::Timing;
use crate::urdf_model::RobotDescription;
use crate::{Result, SimError};

/// Doggo's URDF, embedded so the default robot needs no file: the crate's copy of
/// `robots/doggo.urdf` (inside the crate, so its package builds; `tests/embedded_urdf.rs` checks
/// the two are the same).
pub const DOGGO_URDF: &str = include_str!("../urdf/doggo.urdf");

/// Sensor channel names, in frame order.
pub const DOGGO_SENSORS: [&str; 5] = ["phi", "theta1", "theta2", "theta1_rate", "theta2_rate"];
/// Actuator names, in frame order.
pub const DOGGO_ACTUATORS: [&str; 2] = ["current_knee", "current_hip"];

const BODY: &str = "body";
const FOOT: &str = "foot";
const MOTORS: [&str; 2] = ["knee", "hip"];
const LINKS: [&str; 3] = ["shank", "thigh", "body"];

/// Doggo's planar state, in the report's order.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DoggoState {
    /// Motor angles θ1 (knee) and θ2 (hip), each relative to the link below (rad).
    pub theta: [f64; 2],
    /// Body angle φ from vertical (rad).
    pub phi: f64,
    /// θ̇1, θ̇2 (rad/s).
    pub theta_rate: [f64; 2],
    /// φ̇ (rad/s).
    pub phi_rate: f64,
}

/// Where the robot is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mount {
    /// Foot pinned to the ground, balancing (the report's model).
    PinnedFoot,
    /// Lying on its side on a table, feet still pinned: gravity acts out of the leg's plane, so
    /// motor commands move the joints against inertia alone. For characterizing motors.
    Stand,
}

/// Everything that defines a Doggo run.
#[derive(Clone, Debug, PartialEq)]
pub struct DoggoConfig {
    /// URDF file; `None` uses the embedded [`DOGGO_URDF`].
    pub urdf: Option<PathBuf>,
    /// Where the robot is held.
    pub mount: Mount,
    /// Controller rate (Hz); the team's C++ loop reached 200-300.
    pub control_hz: f64,
    /// Largest physics step (s).
    pub max_physics_dt: f64,
    /// Seed of every random stream of the run.
    pub seed: u64,
    /// Both ODrive axes.
    pub odrive: OdriveParams,
    /// Effects on each current command.
    pub inputs: [InputEffects; 2],
    /// Friction in each motor's drivetrain (knee, hip).
    pub motor_friction: [Option<Effect<Friction>>; 2],
    /// Shift of the body's centre of mass from the URDF value.
    pub com_offset: Option<Effect<ComOffset>>,
    /// Motion-capture frame rate (Hz); the report's radio ran at about 100.
    pub mocap_hz: f64,
    /// Effects on each sensor channel (MoCap latency and loss go on channel 0's transport).
    pub sensors: [SensorEffects; 5],
    /// State at t = 0.
    pub initial: DoggoState,
    /// Feed-forward current (A, knee and hip) the drives add to every enabled command, as a
    /// robot file's `hold_current` gives it; `None`: the physics' own holding current
    /// ([`crate::doggo_model::doggo_holding_torque`]).
    pub holding_current: Option<[f64; 2]>,
}

impl Default for DoggoConfig {
    fn default() -> Self {
        Self {
            urdf: None,
            mount: Mount::PinnedFoot,
            control_hz: 200.0,
            max_physics_dt: 1e-3,
            seed: 0,
            odrive: OdriveParams::default(),
            inputs: [InputEffects::default(); 2],
            motor_friction: [None; 2],
            com_offset: None,
            mocap_hz: 100.0,
            sensors: [SensorEffects::default(); 5],
            initial: DoggoState::default(),
            holding_current: None,
        }
    }
}

impl DoggoConfig {
    /// The conditions the report describes: MoCap 50 ms late with 1.5 % of packets lost
    /// (declared), spiky encoder velocities and the 0.0241 A current deadband (undeclared:
    /// their model had neither).
    pub fn report_conditions() -> Self {
        let mut config = Self::default();
        config.sensors[0].transport = Some(Effect::declared(Transport {
            latency: 0.05,
            loss: 0.015,
        }));
        for channel in &mut config.sensors[3..5] {
            channel.spikes = Some(Effect::undeclared(Spikes {
                probability: 0.01,
                magnitude: 5.0,
            }));
        }
        for input in &mut config.inputs {
            input.deadband = Some(Effect::undeclared(Deadband {
                width: ODRIVE_DEADBAND_A,
            }));
        }
        config
    }
}

/// Doggo's physics: the leg's world and the two ODrive axes.
pub struct DoggoPlant {
    world: RobotWorld,
    links: [RigidBodyHandle; 3],
    motors: [RotaryJoint; 2],
    foot: RotaryJoint,
    chain: LegChain,
    odrive: OdriveParams,
    friction: [Option<Friction>; 2],
    current: [f64; 2],
    torque: [f64; 2],
    /// Feed-forward current holding the standing posture (A), added to enabled commands.
    hold: [f64; 2],
}

/// A Doggo run: the plant in lockstep with a controller; implements `Hardware<5, 2>`.
pub type Doggo = Lockstep<DoggoPlant, 5, 2>;

impl Lockstep<DoggoPlant, 5, 2> {
    /// Builds a Doggo run from its configuration.
    pub fn doggo(config: &DoggoConfig) -> Result<Self> {
        let timing = Timing::new(config.control_hz, config.max_physics_dt)?;
        let mocap_period = 1.0 / crate::error::require_positive("mocap_hz", config.mocap_hz)?;
        let plant = DoggoPlant::build(config, timing.physics_dt)?;
        let specs: [ChannelSpec; 5] = std::array::from_fn(|i| ChannelSpec {
            period: if i == 0 {
                mocap_period
            } else {
                timing.control_period
            },
            effects: config.sensors[i],
        });
        let names = ChannelNames {
            sensors: DOGGO_SENSORS,
            actuators: DOGGO_ACTUATORS,
        };
        let mut sim = Self::new(plant, timing, &config.inputs, &specs, names, config.seed)?;
        let mut extra = Vec::new();
        record(&config.com_offset, BODY, &mut extra)?;
        for (f, joint) in config.motor_friction.iter().zip(MOTORS) {
            record(f, joint, &mut extra)?;
        }
        sim.add_records(extra);
        Ok(sim)
    }
}

impl DoggoPlant {
    fn build(config: &DoggoConfig, dt: f64) -> Result<Self> {
        let mut description = match &config.urdf {
            Some(path) => RobotDescription::load(path)?,
            None => RobotDescription::parse(DOGGO_URDF, "robots/doggo.urdf".into(), ".".into())?,
        };
        if let Some(offset) = &config.com_offset {
            offset.params.apply(&mut description, BODY)?;
        }
        config.odrive.validate()?;
        let chain = chain_of(&description)?;
        let options = WorldOptions {
            fixed_root: true,
            multibody: true,
            // rapier integrates the multibody in solver substeps (8, the default). Read through
            // the generalized velocities (`joint_rates`), the one-step accelerations agree
            // within 0.1 % from 1 to 128 of them, so 8 keeps a step under 50 µs at no cost in
            // accuracy. Controllers are designed on the sampled model of this same physics
            // (doggo_discrete_model).
            ..WorldOptions::default()
        };
        let mut world = RobotWorld::build(description, options, dt)?;
        let links = [
            world.link(LINKS[0])?,
            world.link(LINKS[1])?,
            world.link(LINKS[2])?,
        ];
        let motors = [
            world.rotary_joint(MOTORS[0])?,
            world.rotary_joint(MOTORS[1])?,
        ];
        let foot = world.rotary_joint(FOOT)?;
        if config.mount == Mount::Stand {
            world.physics.gravity = Vector::ZERO;
        }
        let mut plant = Self {
            world,
            links,
            motors,
            foot,
            chain,
            odrive: config.odrive,
            friction: config.motor_friction.map(|f| f.map(|e| e.params)),
            current: [0.0; 2],
            torque: [0.0; 2],
            hold: [0.0; 2],
        };
        plant.hold = match config.holding_current {
            Some(hold) => hold,
            // The equilibrium's torques under this mount's gravity (none on the stand).
            None => {
                let (torque, _) = crate::doggo_model::doggo_holding_torque(&mut plant);
                torque.map(|t| t * plant.odrive.amps_per_nm)
            }
        };
        plant.set_state(&config.initial);
        Ok(plant)
    }

    /// The physics world.
    pub fn world(&self) -> &RobotWorld {
        &self.world
    }

    /// The physics world, mutably (solver settings).
    pub fn world_mut(&mut self) -> &mut RobotWorld {
        &mut self.world
    }

    /// The leg's lengths and standing bend (from the URDF).
    pub fn chain(&self) -> &LegChain {
        &self.chain
    }

    /// The feed-forward current (A) holding the standing posture, added to every enabled
    /// command: [`DoggoConfig::holding_current`], else the least-squares torques that cancel
    /// the accelerations at rest in the zero state (exact when the URDF's posture is an
    /// equilibrium, as Doggo's is), in current.
    pub fn holding_current(&self) -> [f64; 2] {
        self.hold
    }

    /// Sets the feed-forward current (A) added to every enabled command; zero behind emulated
    /// drives, whose backend adds the hold itself, so the commands are the whole current.
    pub fn set_holding_current(&mut self, hold: [f64; 2]) {
        self.hold = hold;
    }

    /// [`Self::holding_current`] as joint torques (N·m).
    pub fn holding_torque(&self) -> [f64; 2] {
        self.hold.map(|a| a / self.odrive.amps_per_nm)
    }

    /// The torque each motor applied over the last physics step (N·m), after the drive.
    pub fn applied_torque(&self) -> [f64; 2] {
        self.torque
    }

    /// The true state, read from the joints and the body. The rates are the links' angular
    /// velocities, one solver substep behind the generalized ones ([`Self::joint_rates`]): the
    /// sampled model of [`crate::doggo_model::doggo_discrete_model`], read through them, has
    /// each rate's change over a 5 ms period 1/40 short (unstable poles 51.36/12.85/4.70
    /// against 52.01/13.01/4.76 1/s read through the generalized rates, the Lagrangian's and
    /// the generic simulation's), and the figures this plant's runs are known by (0.0046 rad
    /// recovered, the emulated runs from 0.004 rad) come from a controller designed on it.
    /// Reading the generalized rates here would recover 0.0041 rad and trip the emulated runs
    /// (tests/doggo_files_match_dedicated.rs says why the two paths' designs differ; it reads the
    /// generalized rates through [`Self::joint_rates`]).
    pub fn state(&self) -> DoggoState {
        let body = self.world.body(self.links[2]);
        DoggoState {
            theta: [
                self.world.joint_angle(&self.motors[0]),
                self.world.joint_angle(&self.motors[1]),
            ],
            phi: pitch_of(body.rotation()),
            theta_rate: [
                self.world.joint_velocity(&self.motors[0]),
                self.world.joint_velocity(&self.motors[1]),
            ],
            phi_rate: body.angvel().y as f64,
        }
    }

    /// Sets the joint coordinates and rates for `state` (the multibody then places every link).
    pub fn set_state(&mut self, state: &DoggoState) {
        let [t1, t2] = state.theta;
        let [r1, r2] = state.theta_rate;
        // Joint order along the chain: foot pin (the shank's angle), knee, hip.
        let angles = [state.phi - t1 - t2, t1, t2];
        let rates = [state.phi_rate - r1 - r2, r1, r2];
        let joints = [self.foot, self.motors[0], self.motors[1]];
        let now: Vec<f64> = joints.iter().map(|j| self.world.joint_angle(j)).collect();
        let physics = &mut self.world.physics;
        let ids: Vec<Option<usize>> = joints
            .iter()
            .map(|j| match j.handle {
                JointRef::Multibody(h) => physics.multibody_joints.get(h).map(|(_, id)| id),
                JointRef::Impulse(_) => None,
            })
            .collect();
        let JointRef::Multibody(handle) = self.foot.handle else {
            return;
        };
        let Some((multibody, _)) = physics.multibody_joints.get_mut(handle) else {
            return;
        };
        for (i, id) in ids.iter().enumerate() {
            if let Some(link) = id.and_then(|id| multibody.link_mut(id)) {
                link.joint
                    .apply_displacement(&[(angles[i] - now[i]) as Real]);
            }
        }
        // Placing the links first drops the fixed root's free joint if the multibody still has
        // it (before its first step), which renumbers the rates: each is then written at its
        // link's offset, where the next step reads it.
        multibody.forward_kinematics(&physics.bodies, false);
        for (id, rate) in ids.iter().zip(rates) {
            let Some(index) = id
                .and_then(|id| multibody.link(id))
                .map(|l| l.assembly_id())
            else {
                continue;
            };
            if let Some(v) = multibody.generalized_velocity_mut().get_mut(index) {
                *v = rate as Real;
            }
        }
        multibody.update_rigid_bodies(&mut physics.bodies, false);
        // rapier writes the links' velocities from the rates only inside a step, and
        // [`Self::state`] reads them from the links: set them now (each link's Jacobian times
        // the rates), so the state reads back at once, as the sensors sample it at t = 0.
        for id in 0..multibody.num_links() {
            let Some(link) = multibody.link(id) else {
                continue;
            };
            let v = multibody.body_jacobian(id) * multibody.generalized_velocity();
            if let Some(body) = physics.bodies.get_mut(link.rigid_body_handle()) {
                body.set_linvel(Vector::new(v[0], v[1], v[2]), false);
                body.set_angvel(Vector::new(v[3], v[4], v[5]), false);
            }
        }
    }

    /// The state after `duration` seconds from `state` with constant motor torques (N·m):
    /// the discrete linearization's probe.
    pub fn advance_state(
        &mut self,
        state: &DoggoState,
        torque: [f64; 2],
        duration: f64,
    ) -> DoggoState {
        self.set_state(state);
        let steps = (duration / self.world.dt()).round().max(1.0) as usize;
        for _ in 0..steps {
            for (joint, t) in self.motors.iter().zip(torque) {
                self.world.apply_joint_torque(joint, t);
            }
            self.world.step();
        }
        self.state()
    }

    /// [θ̈1, θ̈2, φ̈] over one physics step from `state` with motor torques `torque` (N·m):
    /// the linearization's probe.
    pub fn accelerations(&mut self, state: &DoggoState, torque: [f64; 2]) -> [f64; 3] {
        self.set_state(state);
        for (joint, t) in self.motors.iter().zip(torque) {
            self.world.apply_joint_torque(joint, t);
        }
        let dt = self.world.dt();
        self.world.step();
        let [foot, knee, hip] = self.joint_rates();
        [
            (knee - state.theta_rate[0]) / dt,
            (hip - state.theta_rate[1]) / dt,
            (foot + knee + hip - state.phi_rate) / dt,
        ]
    }

    /// Rates of the foot pin, knee and hip (rad/s): the multibody's generalized velocities.
    ///
    /// Not the links' angular velocities, which [`Self::state`] reads: rapier writes those back
    /// from the generalized velocities before each solver substep but not after the last one,
    /// so they lag by one substep. Over the single physics step of [`Self::accelerations`]
    /// (8 substeps) that hid 1/8 of every acceleration, and the linearization's growth rate
    /// came out 6.6 % low (65.5 against the free triple pendulum's 70.05 1/s).
    pub fn joint_rates(&self) -> [f64; 3] {
        [self.foot, self.motors[0], self.motors[1]].map(|j| {
            self.generalized_rate(&j)
                .unwrap_or_else(|| self.world.joint_velocity(&j))
        })
    }

    /// `joint`'s entry of its multibody's generalized velocity, looked up through its link
    /// (rapier renumbers the entries when the fixed root's free joint is dropped).
    fn generalized_rate(&self, joint: &RotaryJoint) -> Option<f64> {
        let JointRef::Multibody(handle) = joint.handle else {
            return None;
        };
        let (multibody, id) = self.world.physics.multibody_joints.get(handle)?;
        let index = multibody.link(id)?.assembly_id();
        multibody
            .generalized_velocity()
            .get(index)
            .map(|&v| v as f64)
    }
}

impl Plant<5, 2> for DoggoPlant {
    fn latch(&mut self, command: Option<[f64; 2]>) {
        // Enabled: the command is a current about the holding current. Disabled: the ODrive
        // axes go idle, zero current.
        self.current = match command {
            Some(c) => [c[0] + self.hold[0], c[1] + self.hold[1]],
            None => [0.0; 2],
        };
    }

    fn substep(&mut self, _dt: f64) {
        for i in 0..2 {
            let joint = self.motors[i];
            let mut torque = self.odrive.torque(self.current[i]);
            self.torque[i] = torque;
            if let Some(f) = self.friction[i] {
                torque += f.torque(self.world.joint_velocity(&joint));
            }
            self.world.apply_joint_torque(&joint, torque);
        }
        self.world.step();
    }

    fn truth(&self) -> [f64; 5] {
        let s = self.state();
        [
            s.phi,
            s.theta[0],
            s.theta[1],
            s.theta_rate[0],
            s.theta_rate[1],
        ]
    }

    fn diverged(&self) -> bool {
        self.world.diverged()
    }
}

/// The leg's lengths and bend from the URDF: the knee and hip joint origins along z, and the
/// foot, knee and hip origins' pitch.
fn chain_of(description: &RobotDescription) -> Result<LegChain> {
    let pitch = |name: &str| -> Result<f64> { Ok(description.find_joint(name)?.origin.rpy.0[1]) };
    let length = |name: &str| -> Result<f64> {
        let xyz = description.find_joint(name)?.origin.xyz.0;
        if xyz[2] > 0.0 && xyz[0] == 0.0 {
            Ok(xyz[2])
        } else {
            Err(SimError::InvalidConfig {
                field: "doggo knee/hip joint origin z",
                value: xyz[2],
                reason: "the leg links must stack along +z",
            })
        }
    };
    let bend = [pitch(FOOT)?, pitch(MOTORS[0])?, pitch(MOTORS[1])?];
    // φ is the body's pitch and the state's joint angles are measured from the URDF's posture,
    // so φ = foot + knee + hip holds only if that posture has the body upright.
    let body = bend.iter().sum::<f64>();
    if body.abs() > 1e-5 {
        return Err(SimError::InvalidConfig {
            field: "doggo foot + knee + hip joint origin pitch",
            value: body,
            reason: "the body must be upright at zero joint angles (pitches summing to 0)",
        });
    }
    Ok(LegChain {
        shank: length(MOTORS[0])?,
        thigh: length(MOTORS[1])?,
        pitch: bend,
    })
}
