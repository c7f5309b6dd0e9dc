//! upright-robot: a robot described by files. A robot TOML (`robots/*.toml`) says what the loop
//! needs to run a robot; it is read with serde and rejected loudly when wrong: unknown keys are
//! errors, and every error names the file, the line and the key.
//!
//! Motor directions are explicit per actuator (`direction = 1` or `-1`): Doggo's team lost
//! a week to conventions that differed between motors and encoders.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

mod bus;
mod chain;
mod channels;
mod checker;
mod controller_section;
mod range;
mod sections;
mod spans;
mod states;
pub mod toml_span;
mod urdf_check;

use crate::toml_span::line_of;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::Spanned;

pub use bus::{EncoderConfig, MAX_DYNAMIXEL_ID};
pub use chain::{link_chain, root_link, ChainJoint, LinkChain};
pub use controller_section::{ControllerConfig, ControllerKind, StateBound, MAX_HORIZON};
pub use sections::{MAX_COM_OFFSET_M, MAX_PUSH_IMPULSE, MAX_TILT_RAD};
pub use states::{Base, MotorModel, Quantity, StateConfig, StateRef};

/// Highest loop rate (Hz): beyond it no backend keeps up, and the simulation's settling alone
/// would take millions of physics steps.
pub const MAX_RATE_HZ: f64 = 100_000.0;
/// Longest run (s), about 11.6 days.
pub const MAX_DURATION_S: f64 = 1e6;
/// Most model states (`lqr.q_diag`, `model.A`).
pub const MAX_STATES: usize = 64;
/// Most model inputs (`lqr.r_diag`, columns of `model.B`).
pub const MAX_INPUTS: usize = 64;
/// Most sensors, and most actuators.
pub const MAX_CHANNELS: usize = 64;

/// A whole robot config.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Robot name (`bbot`, `doggo`).
    pub name: String,
    /// One line on what this config is.
    #[serde(default)]
    pub description: String,
    /// Loop rate and duration.
    #[serde(rename = "loop")]
    pub loop_: LoopConfig,
    /// Where the linear model comes from.
    pub model: ModelConfig,
    /// LQR weights.
    pub lqr: LqrWeights,
    /// Kalman filter.
    pub estimator: EstimatorConfig,
    /// Sensor channels, in frame order.
    pub sensors: Vec<SensorConfig>,
    /// Actuators, in command order.
    pub actuators: Vec<ActuatorConfig>,
    /// Safety limits beyond the per-actuator and per-sensor ones.
    pub safety: SafetyConfig,
    /// Which backend runs the robot.
    pub backend: BackendConfig,
    /// Simulation scenario (used by the `sim` backend).
    #[serde(default)]
    pub sim: SimScenario,
    /// The robot's URDF, relative to this file. Given, the simulation builds the robot from it
    /// (with [`Self::states`] and each actuator's `joint` and `motor`).
    pub urdf: Option<String>,
    /// How the URDF's root link is held (`fixed` to the world, or `floating`).
    #[serde(default)]
    pub base: Base,
    /// The model's state vector by name, in order (`[[states]]`); empty: states by index only.
    #[serde(default)]
    pub states: Vec<StateConfig>,
    /// Which regulator runs the loop (`[controller]`; absent: the LQR gain).
    #[serde(default)]
    pub controller: ControllerConfig,
    /// The live view's settings for this robot (`[live]`; absent: the defaults).
    #[serde(default)]
    pub live: LiveConfig,
    /// The folder of the file this config was read from (URDF paths are relative to it).
    #[serde(skip)]
    pub dir: PathBuf,
}

/// `[live]`: the live view (`upright run --live`, `upright node hardware --live`).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct LiveConfig {
    /// Clients only watch: no parameters (LQR weights, safety limits, the stop latch) can be
    /// read or set, whatever the command line says (`--live-read-only` is the same switch).
    #[serde(default)]
    pub read_only: bool,
}

/// Loop timing.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LoopConfig {
    /// Control rate.
    pub rate_hz: Spanned<f64>,
    /// How long `upright run` runs by default.
    pub duration_s: f64,
}

/// Where the model comes from.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, tag = "source", rename_all = "snake_case")]
pub enum ModelConfig {
    /// The simulation's own linearization about upright.
    Sim,
    /// Printed continuous-time matrices (arrays of rows).
    Matrices {
        /// State matrix.
        #[serde(rename = "A")]
        a: Vec<Vec<f64>>,
        /// Input matrix.
        #[serde(rename = "B")]
        b: Vec<Vec<f64>>,
    },
}

/// Diagonal LQR weights.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LqrWeights {
    /// Diagonal of Q (one per state).
    pub q_diag: Spanned<Vec<f64>>,
    /// Diagonal of R (one per model input).
    pub r_diag: Spanned<Vec<f64>>,
    /// Integral action on one state (offset-free regulation); absent: none.
    pub integral: Option<IntegralConfig>,
}

/// `[lqr] integral = { state, weight, limit }`: an integrator of one model state, weighted in the
/// LQR designed on the model augmented by it, so a constant unknown disturbance is regulated
/// away instead of leaving that state off its reference.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct IntegralConfig {
    /// Index of the integrated model state (Bbot: 0, the wheel angle).
    pub state: usize,
    /// Its weight in the augmented LQR's Q (per (state unit · s)²).
    pub weight: f64,
    /// Bound on |integrator| (state unit · s); absent: unbounded.
    pub limit: Option<f64>,
}

/// Kalman filter settings.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EstimatorConfig {
    /// Diagonal of the per-step process noise covariance (one per state).
    pub process_noise_diag: Spanned<Vec<f64>>,
    /// Use the fixed steady-state gain instead of propagating the covariance.
    #[serde(default)]
    pub steady_state: bool,
    /// Per-channel innovation gate (chi-square, 1 dof); absent: no gating.
    pub gate_chi2: Option<f64>,
    /// A constant unknown offset on one sensor's reading, estimated as an extra state; absent:
    /// none.
    pub reading_offset: Option<ReadingOffset>,
}

/// `[estimator] reading_offset = { sensor, prior_variance, process_noise }`: the named sensor
/// reads its state plus a constant `d` the filter estimates (one more state, not fed back). For
/// a balancing robot's pitch it is the balance lean an offset centre of mass, a payload or a
/// slope puts the robot at.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ReadingOffset {
    /// The sensor (by name) whose reading carries the offset; it must measure a state.
    pub sensor: String,
    /// Prior variance of `d` (sensor unit²): how large an offset to expect.
    pub prior_variance: f64,
    /// Per-step process noise of `d` (sensor unit²); absent: 0 (a constant).
    pub process_noise: Option<f64>,
}

/// One sensor channel.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Channel name (log field name).
    pub name: String,
    /// Index of the model state this channel measures; absent: not used by the estimator.
    /// Resolved from `state` as written (an index, or a name from `[[states]]`).
    #[serde(skip)]
    pub state: Option<usize>,
    /// The state as the file writes it: an index, or a name from `[[states]]`.
    #[serde(rename = "state")]
    pub state_ref: Option<StateRef>,
    /// Measurement noise variance.
    pub noise_variance: f64,
    /// Allowed range `[min, max]`; leaving it trips the safety layer.
    pub window: Option<[f64; 2]>,
    /// Most cycles without a fresh sample before the watchdog trips.
    pub max_stale_cycles: Option<u32>,
    /// The sensor's own sample rate (Hz); absent: every cycle (the loop's rate). The
    /// simulation samples it so (MoCap at 100 Hz under a 500 Hz loop).
    pub rate_hz: Option<f64>,
    /// Time from sampling to delivery (s); absent: 0. The simulation delivers each sample so
    /// late (MoCap over Wi-Fi: about 0.05 s).
    pub latency_s: Option<f64>,
    /// Fraction of samples that never arrive, [0, 1); absent: 0.
    pub loss: Option<f64>,
    /// A gyro that measures no state: the URDF link it is fixed to (with `gyro_axis`). The
    /// simulation reads that link's angular rate (rad/s) in its own frame, as an IMU does.
    pub link: Option<String>,
    /// The axis of the link's frame the gyro measures about.
    pub gyro_axis: Option<GyroAxis>,
    /// The one joint of its state's `joints` this reading comes from (each wheel's own encoder
    /// of a state that is two wheels' mean); absent: the state's only joint. A bus backend reads
    /// it from the servo on that joint.
    pub joint: Option<String>,
}

/// An axis of a link's own frame.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum GyroAxis {
    /// Roll (the link's x axis).
    X,
    /// Pitch (y).
    Y,
    /// Yaw (z).
    Z,
}

impl GyroAxis {
    /// The axis's index in a vector (x = 0).
    pub fn index(self) -> usize {
        self as usize
    }
}

/// What an actuator takes.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ActuatorKind {
    /// Dynamixel Goal PWM (±885).
    Pwm,
    /// Current (A), e.g. ODrive.
    Current,
    /// Torque (N·m).
    Torque,
}

impl std::fmt::Display for ActuatorKind {
    /// The kind as the TOML writes it (`pwm`, `current`, `torque`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Pwm => "pwm",
            Self::Current => "current",
            Self::Torque => "torque",
        })
    }
}

/// One actuator.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ActuatorConfig {
    /// Name (log field name).
    pub name: String,
    /// Unit of the command.
    pub kind: ActuatorKind,
    /// The model input this actuator realizes (several actuators may share one: Bbot's wheels).
    pub model_input: usize,
    /// Actuator units per model unit (39.5388 A/N·m for Doggo; 1 for PWM-in, PWM-out).
    pub scale: f64,
    /// `1` or `-1`: the motor's positive direction relative to the model's.
    pub direction: Spanned<i8>,
    /// Largest |command|.
    pub limit: f64,
    /// Largest change per cycle; absent: none.
    pub rate_limit: Option<f64>,
    /// Deadband to compensate, in actuator units (Doggo: 0.0241 A); absent or 0: none.
    #[serde(default)]
    pub deadband_compensation: f64,
    /// Current (A) the drive carries on top of every enabled command: the feed-forward that
    /// holds a posture which is not an equilibrium without torque (Doggo's bent knee: 10.28 A).
    /// The backend adds it to the command it writes (after `limit`, which bounds the loop's
    /// command about it), the simulation's motor likewise, and the model is linearized about
    /// it. Absent: 0.
    #[serde(default)]
    pub hold_current: f64,
    /// The URDF joint it drives (robots simulated from their URDF).
    pub joint: Option<String>,
    /// The motor behind the command, as the simulation models it.
    pub motor: Option<MotorModel>,
    /// Pulley radius (m) of a belt or rack turning motor torque into force on a prismatic joint.
    pub pulley_radius: Option<f64>,
    /// Torque per ampere (N·m/A) of a current-controlled motor; absent: the motor model's own.
    pub torque_constant: Option<f64>,
    /// The Dynamixel ID of its servo, on the robot's Dynamixel bus.
    pub dynamixel_id: Option<u8>,
}

/// Safety limits not tied to one channel.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    /// Sensor channel holding the body tilt.
    pub tilt_channel: Option<String>,
    /// Largest |tilt| (rad).
    pub tilt_limit: Option<f64>,
}

/// Backend selection and its settings.
#[derive(Clone, Debug, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct BackendConfig {
    /// Serial port for hardware backends.
    pub port: Option<String>,
    /// Baud rate for serial backends.
    pub baud: Option<u32>,
    /// Dynamixel: the USB-serial adapter's latency timer in ms (1–255; absent: Linux's FTDI
    /// default, 16). `upright check` times the bus with it.
    pub latency_timer_ms: Option<u32>,
    /// Dynamixel: every servo's Return Delay Time in µs (0–508, a multiple of 2; absent: the
    /// XM430 default, 500). `upright check` times the bus with it.
    pub return_delay_us: Option<u32>,
    /// Servo or axis ids, in actuator order. Without `[backend.odrive]` they are the actuators'
    /// Dynamixel IDs (an actuator's own `dynamixel_id`, if given, must agree).
    pub ids: Option<Vec<u8>>,
    /// Dynamixel: servos that no actuator drives, read every cycle and held in position mode
    /// where they are at start (Bbot's legs).
    #[serde(default)]
    pub leg_ids: Vec<u8>,
    /// Dynamixel: ID of the IMU on the servo bus (register map in upright-drivers'
    /// `dynamixel::imu_registers`); the sensors that name a `link` read it.
    pub imu_id: Option<u8>,
    /// ODrive: the boards, the motor on each axis, and the MoCap stream (Doggo).
    pub odrive: Option<OdriveBackendConfig>,
    /// Encoders on joints nothing drives (`[[backend.encoders]]`).
    #[serde(default)]
    pub encoders: Vec<EncoderConfig>,
}

/// ODrive boards and the MoCap radio (`[backend.odrive]`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OdriveBackendConfig {
    /// Firmware family of every board: `0.4` (current commands) or `0.5` (torque commands).
    pub firmware: String,
    /// Serial port of each board (native protocol, stream framing), in board order.
    pub ports: Vec<String>,
    /// Serial port of the MoCap radio (32-byte rigid-body packets).
    pub mocap_port: Option<String>,
    /// Rigid-body id of the robot's body in the MoCap stream (absent: 0; unused without a
    /// `mocap_port`).
    #[serde(default)]
    pub mocap_body_id: u8,
    /// One entry per driven motor.
    pub motors: Vec<OdriveMotorConfig>,
}

/// One motor on an ODrive axis (`[[backend.odrive.motors]]`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OdriveMotorConfig {
    /// Name, for errors and logs (`left_knee`).
    pub name: String,
    /// Index of its board in `ports`.
    pub board: usize,
    /// Axis on the board (0 or 1).
    pub axis: usize,
    /// The actuator (by name) whose command it gets and whose joint its encoder measures.
    pub actuator: String,
    /// `1` or `-1`: the motor's positive current relative to the model's positive torque.
    pub direction: i8,
    /// `1` or `-1`: the encoder's positive count relative to the model's positive angle.
    pub encoder_direction: i8,
}

/// A simulation scenario.
#[derive(Clone, Debug, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct SimScenario {
    /// Seed of every random stream.
    #[serde(default)]
    pub seed: u64,
    /// Initial tilt (rad).
    #[serde(default)]
    pub initial_pitch: f64,
    /// When to push the robot (s of sim time).
    pub push_at_s: Option<f64>,
    /// Size of the push (N·s, horizontal, at the body).
    pub push_impulse: Option<f64>,
    /// An input deadband in actuator units, not declared to the model.
    pub undeclared_deadband: Option<f64>,
    /// Shift of the body's centre of mass from the URDF value, `[x, y, z]` in the body frame
    /// (m), not declared to the model (Bbot: x is forward).
    pub com_offset: Option<[f64; 3]>,
    /// Robots simulated from their files: add white noise of each sensor's `noise_variance` to
    /// its readings (absent: exact readings).
    #[serde(default)]
    pub sensor_noise: bool,
    /// Robots simulated from their files: isolated outliers on every sensor of a joint's rate
    /// (an encoder's velocity estimate spiking), not declared to the model.
    pub velocity_spikes: Option<VelocitySpikes>,
}

/// `[sim] velocity_spikes`: each sample of a joint-rate sensor gets ±`magnitude` (random sign)
/// added with chance `probability`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VelocitySpikes {
    /// Chance of a spike per sample, 0 to 0.5.
    pub probability: f64,
    /// Height of a spike (the sensor's unit, rad/s or m/s), 0 to 1000.
    pub magnitude: f64,
}

/// What is wrong with a config.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Not valid TOML, an unknown key, a missing key or a wrong type (the message has the line).
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line the parser points at.
        line: usize,
        /// The parser's message with line, column and key.
        message: String,
    },
    /// A value that parses but cannot be used.
    #[error("{path}:{line}: key `{key}`: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A value outside its allowed range (a number, or an array of the wrong size).
    #[error("{path}:{line}: key `{key}` = {value}: expected {allowed}")]
    OutOfRange {
        /// The file.
        path: PathBuf,
        /// 1-based line of the value.
        line: usize,
        /// The key (`actuators.pwm_left.limit`, `lqr.q_diag[1]`).
        key: String,
        /// The value as written in the file.
        value: String,
        /// What is allowed (`a finite number > 0`).
        allowed: String,
    },
}

impl ConfigError {
    /// The 1-based line the error points at (`None`: the file could not be read).
    pub fn line(&self) -> Option<usize> {
        match self {
            Self::Io { .. } => None,
            Self::Parse { line, .. }
            | Self::Invalid { line, .. }
            | Self::OutOfRange { line, .. } => Some(*line),
        }
    }
}

/// The cycles of a run of `duration_s` at `rate_hz`, or what the duration must be instead: a
/// finite number of seconds in (0, [`MAX_DURATION_S`]] that makes at least one cycle.
pub fn run_cycles(duration_s: f64, rate_hz: f64) -> Result<u64, String> {
    let allowed = range::Interval::positive_up_to(MAX_DURATION_S, "s");
    if !allowed.contains(duration_s) {
        return Err(allowed.to_string());
    }
    match (duration_s * rate_hz).round() {
        c if c >= 1.0 => Ok(c as u64),
        _ => Err(format!(
            "at least one cycle: {duration_s} s at {rate_hz} Hz is none, {} s is one",
            0.5 / rate_hz
        )),
    }
}

impl RobotConfig {
    /// Reads and validates `path`.
    pub fn from_path(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_str_at(&text, path)
    }

    /// Parses and validates `text`, naming `path` in errors.
    pub fn from_str_at(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let mut config: RobotConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: path.to_path_buf(),
            line: e.span().map_or(1, |s| line_of(text, s.start)),
            message: e.to_string().trim_end().to_string(),
        })?;
        config.dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let c = checker::Checker::new(text, path);
        states::resolve_sensor_states(&c, &mut config)?;
        config.validate(&c)?;
        urdf_check::check_urdf(&c, &config)?;
        Ok(config)
    }

    /// Checks what serde cannot, table by table in file order: every number in its range,
    /// ±1 directions, consistent sizes, known names. The first fault is returned.
    fn validate(&self, c: &checker::Checker<'_>) -> Result<(), ConfigError> {
        let states = self.lqr.q_diag.get_ref().len();
        let inputs = self.lqr.r_diag.get_ref().len();
        sections::check_loop(c, &self.loop_)?;
        sections::check_lqr(c, &self.lqr)?;
        sections::check_model(c, self)?;
        sections::check_estimator(c, &self.estimator, states, &self.sensors)?;
        channels::check_sensors(c, &self.sensors, states)?;
        channels::check_actuators(c, &self.actuators, inputs)?;
        sections::check_safety(c, self)?;
        sections::check_backend(c, self)?;
        // A centre-of-mass offset needs a body to shift: a floating base, or the built-in
        // wheeled plant a `name = "bbot"` file without a URDF still selects.
        let builtin_wheeled = self.name == "bbot" && matches!(self.model, ModelConfig::Sim);
        let floating_file = self.urdf.is_some() && self.base == Base::Floating;
        sections::check_sim(c, &self.sim, builtin_wheeled || floating_file)?;
        states::check_states(c, self)?;
        controller_section::check_controller(c, self)?;
        bus::check_bus(c, self)
    }

    /// Overrides `loop.rate_hz` (benchmarks and tools that step a robot at another rate). The
    /// caller owns the range: (0, [`MAX_RATE_HZ`]] as in a file.
    pub fn set_rate_hz(&mut self, hz: f64) {
        let span = self.loop_.rate_hz.span();
        self.loop_.rate_hz = Spanned::new(span, hz);
    }

    /// The URDF file this config names, resolved against the config's folder.
    pub fn urdf_path(&self) -> Option<PathBuf> {
        self.urdf.as_ref().map(|u| self.dir.join(u))
    }

    /// Index of the state called `name` in `[[states]]`.
    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }
}
