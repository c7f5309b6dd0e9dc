//! A robot file run in lockstep with a controller: the same contract as [`crate::Lockstep`]
//! (`write` latches a command and advances the physics to the next control instant, `read`
//! returns what the sensors delivered at that instant), with the channel counts taken from the
//! file at run time instead of from the type.

use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_robot::RobotConfig;

use super::design_model::{continuous_model, mechanics, sampled};
use super::plant::FilePlant;
use crate::effects::{record, ComOffset, Effect, EffectRecord, GaussianNoise, Transport};
use crate::input_chain::{InputChain, InputEffects};
use crate::linearize::{linearize_discrete, DiscreteLinearModel, LinearModel};
use crate::robot_world::WorldSnapshot;
use crate::sensor_channel::{ChannelSpec, SensorChannel, SensorEffects};
use crate::timing::Timing;
use crate::{Result, SimError};

mod adjust;

/// Largest physics step (s): the control period is cut into steps no longer than this.
const MAX_PHYSICS_DT: f64 = 1e-3;

/// A simulated robot built from its robot file.
pub struct RobotSim {
    plant: FilePlant,
    /// The robot as its files describe it, when `[sim] com_offset` shifts the simulated one:
    /// the controller designs on what it was told, the offset is a disturbance it must reject.
    nominal: Option<FilePlant>,
    timing: Timing,
    inputs: Vec<InputChain>,
    channels: Vec<SensorChannel>,
    /// The state each sensor measures (`None`: a gyro, read from its link).
    measured: Vec<Option<usize>>,
    /// Per actuator: (model input, direction × scale), the controller's map from model inputs.
    input_map: Vec<(usize, f64)>,
    inputs_count: usize,
    time: f64,
    instant: u64,
    push: Option<(u64, usize, f64)>,
    applied: Vec<f64>,
    records: Vec<EffectRecord>,
}

impl RobotSim {
    /// The robot `config` describes, at its loop rate, tilted by `sim.initial_pitch` on the
    /// state the tilt channel measures, with the push of `[sim]` scheduled.
    pub fn new(config: &RobotConfig) -> Result<Self> {
        Self::build(config, &InputEffects::default(), &|| false)
    }

    /// [`Self::new`], giving up with [`SimError::Stopped`] once `stop` answers true: it is asked
    /// before every physics step of a floating base's settling, the one long part of building.
    pub fn new_until(config: &RobotConfig, stop: &dyn Fn() -> bool) -> Result<Self> {
        Self::build(config, &InputEffects::default(), stop)
    }

    /// [`Self::new`] with `effects` between every actuator's command and its motor (a deadband,
    /// backlash, a delay... the robot file does not declare), each on [`Self::records`]. A
    /// `[sim] undeclared_deadband` replaces the deadband of `effects`.
    pub fn with_input_effects(config: &RobotConfig, effects: &InputEffects) -> Result<Self> {
        Self::build(config, effects, &|| false)
    }

    fn build(
        config: &RobotConfig,
        effects: &InputEffects,
        stop: &dyn Fn() -> bool,
    ) -> Result<Self> {
        let rate = *config.loop_.rate_hz.get_ref();
        let timing = Timing::new(rate, MAX_PHYSICS_DT)?;
        let mut plant = FilePlant::new_until(config, timing.physics_dt, stop)?;
        let nominal = match config.sim.com_offset {
            Some(_) => {
                let mut described = config.clone();
                described.sim.com_offset = None;
                Some(FilePlant::new_until(&described, timing.physics_dt, stop)?)
            }
            None => None,
        };
        let measured = config
            .sensors
            .iter()
            .map(|s| match (s.state, &s.link) {
                (Some(state), _) => Ok(Some(state)),
                (None, Some(_)) => Ok(None),
                (None, None) => Err(SimError::RobotFile {
                    file: config.dir.clone(),
                    message: format!(
                        "sensor `{}` measures no state and is no gyro (`link`, `gyro_axis`): \
                         the simulation of a robot file has nothing to give it",
                        s.name
                    ),
                }),
            })
            .collect::<Result<Vec<_>>>()?;
        let mut records = Vec::new();
        let specs: Vec<ChannelSpec> = config
            .sensors
            .iter()
            .map(|s| channel_spec(config, s, &timing))
            .collect();
        for (spec, s) in specs.iter().zip(&config.sensors) {
            records.extend(spec.effects.records(&s.name)?);
        }
        let channels = specs
            .into_iter()
            .enumerate()
            .map(|(i, spec)| SensorChannel::new(spec, config.sim.seed, i as u64))
            .collect::<Result<Vec<_>>>()?;
        let mut inputs_on = *effects;
        if let Some(width) = config.sim.undeclared_deadband {
            let params = crate::effects::Deadband { width };
            inputs_on.deadband = Some(crate::effects::Effect::undeclared(params));
        }
        for a in &config.actuators {
            records.extend(inputs_on.records(&a.name)?);
        }
        if let Some([x, y, z]) = config.sim.com_offset {
            // A disturbance the controller is not told of (it designs on `nominal`).
            let offset = Some(Effect::undeclared(ComOffset { x, y, z }));
            record(&offset, plant.root_link(), &mut records)?;
        }
        let inputs = config
            .actuators
            .iter()
            .map(|_| InputChain::new(&inputs_on, timing.control_period))
            .collect::<Result<Vec<_>>>()?;
        let input_map = config
            .actuators
            .iter()
            .map(|a| (a.model_input, f64::from(*a.direction.get_ref()) * a.scale))
            .collect();
        let tilt = tilt_state(config);
        let mut x = plant.state();
        if let Some(t) = tilt {
            x[t] = config.sim.initial_pitch;
        }
        plant.set_state(&x);
        let push = match (tilt, config.sim.push_at_s, config.sim.push_impulse) {
            (Some(t), Some(at), Some(impulse)) => Some(((at * rate).round() as u64, t, impulse)),
            _ => None,
        };
        let mut sim = Self {
            plant,
            nominal,
            timing,
            inputs,
            channels,
            measured,
            input_map,
            inputs_count: config.lqr.r_diag.get_ref().len(),
            time: 0.0,
            instant: 0,
            push,
            applied: vec![0.0; config.actuators.len()],
            records,
        };
        sim.sample_sensors();
        Ok(sim)
    }

    /// Every effect the simulation applies beyond the robot as its files describe it (the
    /// undeclared deadband on each actuator, each sensor's declared latency, loss and noise, the
    /// body's centre-of-mass offset): the log's ground truth for identification.
    pub fn records(&self) -> &[EffectRecord] {
        &self.records
    }

    /// The plant.
    pub fn plant(&self) -> &FilePlant {
        &self.plant
    }

    /// The plant, mutably (to set a state).
    pub fn plant_mut(&mut self) -> &mut FilePlant {
        &mut self.plant
    }

    /// Behind an emulated drive: commands are the drive's whole current, the backend having
    /// added each actuator's `hold_current` (the motors add none of their own).
    pub fn clear_hold_currents(&mut self) {
        self.plant.clear_hold_currents();
    }

    /// Sim time of the current control instant (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The rates in use.
    pub fn timing(&self) -> &Timing {
        &self.timing
    }

    /// Number of sensor channels.
    pub fn sensors(&self) -> usize {
        self.channels.len()
    }

    /// Number of actuators.
    pub fn actuators(&self) -> usize {
        self.inputs.len()
    }

    /// The commands that reached the motors in the last period, after input effects.
    pub fn applied(&self) -> &[f64] {
        &self.applied
    }

    /// Applies `command` (one value per actuator; `enable = false`: motors off) for one control
    /// period and advances to the next control instant.
    pub fn advance(&mut self, command: &[f64], enable: bool) -> Result<()> {
        if command.len() != self.inputs.len() {
            return Err(frame_size("command", self.inputs.len(), command.len()));
        }
        for (i, chain) in self.inputs.iter_mut().enumerate() {
            self.applied[i] = chain.apply(if enable { command[i] } else { 0.0 });
        }
        self.plant.latch(enable.then_some(&self.applied[..]));
        if let Some((at, state, impulse)) = self.push {
            if self.instant == at {
                self.plant.push(state, impulse);
            }
        }
        for _ in 0..self.timing.substeps {
            self.plant.substep();
            self.time += self.timing.physics_dt;
            self.sample_sensors();
        }
        self.instant += 1;
        // From the instant count, so rounding does not accumulate over long runs.
        self.time = self.instant as f64 * self.timing.control_period;
        if self.plant.diverged() {
            return Err(SimError::Diverged { time_s: self.time });
        }
        Ok(())
    }

    /// What the sensors have delivered by now into `values` and `fresh` (one entry per sensor);
    /// returns the instant's stamp (ns).
    pub fn read_into(&mut self, values: &mut [f64], fresh: &mut [bool]) -> Result<u64> {
        let n = self.channels.len();
        if values.len() != n || fresh.len() != n {
            return Err(frame_size("sensor frame", n, values.len().min(fresh.len())));
        }
        for (i, channel) in self.channels.iter_mut().enumerate() {
            (values[i], fresh[i]) = channel.read(self.time);
        }
        Ok(self.timing.stamp_ns(self.instant))
    }

    /// The sampled linear model over one control period about the zero state with zero input:
    /// x⁺ = Ad x + Bd u with x in `[[states]]` order and u the model inputs (`model_input`,
    /// mapped to each actuator by its scale and direction, as the controller does), of the robot
    /// as its files describe it (without `[sim] com_offset`). The plant is left in the state it
    /// was in, with the motors off until the next command.
    ///
    /// Each period is sampled from the physics as it runs, except where rapier solves a motor
    /// implicitly (an XM430 in PWM on a floating base's wheel): there the continuous mechanics
    /// with the motors' analytic models are held over the period instead
    /// ([`super::design_model`]).
    pub fn linearize(&mut self) -> DiscreteLinearModel {
        let plant = self.nominal.as_mut().unwrap_or(&mut self.plant);
        let before = plant.state();
        let rest = plant.snapshot();
        let n = before.len();
        let hx = vec![1e-3; n];
        let dt = self.timing.control_period;
        let substeps = self.timing.substeps;
        let map = self.input_map.clone();
        if plant.runs_motors_implicitly() {
            let continuous = continuous_model(plant, &rest, &map, self.inputs_count);
            plant.restore(&rest, &before);
            plant.latch(None);
            return sampled(&continuous, dt);
        }
        let model = linearize_discrete(
            &vec![0.0; n],
            &vec![0.0; self.inputs_count],
            &hx,
            1e-2,
            dt,
            |x, u| {
                // Every evaluation from the same contacts and cached solver impulses.
                plant.restore(&rest, x);
                let command: Vec<f64> = map.iter().map(|&(j, k)| k * u[j]).collect();
                plant.latch(Some(&command));
                for _ in 0..substeps {
                    plant.substep();
                }
                plant.state()
            },
        );
        plant.restore(&rest, &before);
        plant.latch(None);
        model
    }

    /// The continuous model x' = A x + B u about the zero state with zero input, x and u as in
    /// [`Self::linearize`]: the mechanics probed on the physics (their velocity Jacobian taken as
    /// zero, see [`super::design_model`]) with each motor's linear model added analytically, of
    /// the robot as its files describe it, about the posture its actuators' `hold_current`
    /// holds (each probe runs under those holding efforts). The plant is left in the state it
    /// was in.
    pub fn continuous_model(&mut self) -> LinearModel {
        let map = self.input_map.clone();
        let inputs = self.inputs_count;
        self.probe(|plant, rest| continuous_model(plant, rest, &map, inputs))
    }

    /// The mechanics alone, every motor off but for its holding effort: x' = A x + B e about
    /// the zero state, x as in
    /// [`Self::linearize`] (the actuators' internal states' rows and columns zero) and e one
    /// effort per actuator (N·m, or N on a prismatic joint). The actuators that share a model
    /// input are probed together, in the proportions the controller drives them, and each
    /// column is its actuator's share (so the columns of one input sum to the response to a unit
    /// effort on each of them in those proportions). The plant is left in the state it was in.
    pub fn mechanics(&mut self) -> LinearModel {
        let map = self.input_map.clone();
        self.probe(|plant, rest| {
            let m = mechanics(plant, rest, &map);
            LinearModel {
                a: m.a,
                b: m.per_effort,
            }
        })
    }

    /// Runs `probe` on the nominal plant from its current physics, then puts it back with its
    /// motors off until the next command.
    fn probe(
        &mut self,
        probe: impl FnOnce(&mut FilePlant, &WorldSnapshot) -> LinearModel,
    ) -> LinearModel {
        let plant = self.nominal.as_mut().unwrap_or(&mut self.plant);
        let before = plant.state();
        let rest = plant.snapshot();
        let model = probe(plant, &rest);
        plant.restore(&rest, &before);
        plant.latch(None);
        model
    }

    /// The state one physics step after a push of `impulse` N·s on the link of state `state`,
    /// from rest in the zero state with the motors off (what the controller must then catch).
    /// The plant is left in the state it was in.
    pub fn state_after_push(&mut self, state: usize, impulse: f64) -> Vec<f64> {
        let before = self.plant.state();
        self.plant.set_state(&vec![0.0; before.len()]);
        self.plant.latch(None);
        self.plant.push(state, impulse);
        self.plant.substep();
        let after = self.plant.state();
        self.plant.set_state(&before);
        after
    }

    fn sample_sensors(&mut self) {
        if !self.channels.iter().any(|c| c.due(self.time)) {
            return;
        }
        let truth = self.plant.state();
        for (i, (channel, state)) in self.channels.iter_mut().zip(&self.measured).enumerate() {
            if channel.due(self.time) {
                let value = match state {
                    Some(s) => truth[*s],
                    None => self.plant.gyro(i).unwrap_or(0.0),
                };
                channel.sample(self.time, value);
            }
        }
    }
}

/// How sensor `s` of `config` is sampled: at its own rate (else every control period), its
/// samples delivered after its latency with its loss, and (with `[sim] sensor_noise`) its
/// declared noise added.
fn channel_spec(
    config: &RobotConfig,
    s: &upright_robot::SensorConfig,
    timing: &Timing,
) -> ChannelSpec {
    let mut effects = SensorEffects::default();
    let (latency, loss) = (s.latency_s.unwrap_or(0.0), s.loss.unwrap_or(0.0));
    if latency > 0.0 || loss > 0.0 {
        effects.transport = Some(Effect::declared(Transport { latency, loss }));
    }
    if config.sim.sensor_noise {
        let std = s.noise_variance.sqrt();
        effects.noise = Some(Effect::declared(GaussianNoise { std }));
    }
    if let (Some(v), true) = (config.sim.velocity_spikes, reads_joint_rate(config, s)) {
        effects.spikes = Some(Effect::undeclared(crate::effects::Spikes {
            probability: v.probability,
            magnitude: v.magnitude,
        }));
    }
    ChannelSpec {
        period: s.rate_hz.map_or(timing.control_period, |hz| 1.0 / hz),
        effects,
    }
}

/// Whether sensor `s` reads a joint's rate (the encoder velocities `[sim] velocity_spikes`
/// hits), not a link's or a gyro.
fn reads_joint_rate(config: &RobotConfig, s: &upright_robot::SensorConfig) -> bool {
    let state = s.state.and_then(|i| config.states.get(i));
    state.is_some_and(|st| {
        st.link.is_none() && st.quantity == upright_robot::Quantity::Velocity && s.link.is_none()
    })
}

/// The state the config's tilt channel measures.
pub(crate) fn tilt_state(config: &RobotConfig) -> Option<usize> {
    let name = config.safety.tilt_channel.as_ref()?;
    config.sensors.iter().find(|s| &s.name == name)?.state
}

fn frame_size(what: &'static str, expected: usize, actual: usize) -> SimError {
    SimError::FrameSize {
        what,
        expected,
        actual,
    }
}

impl<const NY: usize, const NU: usize> Hardware<NY, NU> for RobotSim {
    type Error = SimError;

    fn read(&mut self, sensors: &mut SensorFrame<NY>) -> Result<()> {
        sensors.stamp_ns = self.read_into(&mut sensors.values, &mut sensors.fresh)?;
        Ok(())
    }

    fn write(&mut self, command: &CommandFrame<NU>) -> Result<()> {
        self.advance(&command.values, command.enable)
    }
}
