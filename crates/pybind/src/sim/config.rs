//! `Bbot(**effects)` / `Doggo(**effects)`: a built-in robot is a robot file shipped in the
//! package (`upright/robots/*.toml` and the URDF each names, copies of the repository's
//! `robots/`), with its keyword arguments put onto it before it is simulated as any robot file is.
//!
//! The class table ([`CLASSES`]) says which file and what the class's own defaults are where
//! they differ from the file's (the control rate the Python class always had, the drives' limit).
//! The file's `[sim]` scenario is cleared: every effect is off unless named. A number applies to
//! every channel of its kind; a sequence gives one value per channel (`None` = off there).
//! Effects are injected unannounced (`declared=False`, what the identification is scored
//! against) unless `declared=True`.

use std::path::{Path, PathBuf};

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use upright_robot::{Quantity, RobotConfig, SimScenario, MAX_RATE_HZ};
use upright_sim::effects::{
    Backlash, Bias, ComOffset, Deadband, Describe, Effect, EffectRecord, FirstOrderLag, Friction,
    GaussianNoise, InputDelay, Quantization, Saturation, Spikes, Transport,
};
use upright_sim::{InputEffects, RobotSim, SensorEffects, SimError};

use super::kwargs::{count, flag, is_number, is_pair, number, numbers, pair, per_channel, Kwargs};

/// Speed (rad/s) below which a Coulomb friction given as a bare number is smoothed.
pub(crate) const DEFAULT_FRICTION_SMOOTHING: f64 = 0.1;

/// Keywords every built-in robot accepts.
const COMMON: [&str; 17] = [
    "control_hz",
    "max_physics_dt",
    "seed",
    "declared",
    "deadband",
    "saturation",
    "backlash",
    "delay",
    "lag",
    "sensor_noise",
    "sensor_bias",
    "quantization",
    "spikes",
    "transport",
    "friction",
    "com_offset",
    "initial_pitch",
];

/// The conditions a robot's field report describes, which `report_conditions=True` starts from.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Report {
    /// Latency (s) and loss of the sensors sampled at their own rate (motion capture), declared.
    transport: (f64, f64),
    /// Chance and size of the spikes on every joint-rate sensor, undeclared.
    spikes: (f64, f64),
    /// Deadband (actuator units) on every actuator, undeclared.
    deadband: f64,
}

/// A built-in robot class: its file and its own defaults.
#[derive(Debug)]
pub(crate) struct Class {
    /// The Python class.
    pub(crate) name: &'static str,
    /// Its robot TOML, in the package's `robots/` folder.
    file: &'static str,
    /// `control_hz`'s default (Hz).
    rate_hz: f64,
    /// Every actuator's limit (actuator units) where the class's drives differ from the file's.
    limit: Option<f64>,
    /// Whether each actuator's holding command is solved on the physics (the equilibrium's
    /// own, to its round-off) rather than the file's `hold_current` (written to 4 digits).
    hold_from_physics: bool,
    /// Keywords beyond [`COMMON`].
    extra: &'static [&'static str],
    /// What `report_conditions=True` sets, for a class that takes it.
    report: Option<Report>,
}

/// The built-in robots.
pub(crate) const CLASSES: [Class; 2] = [
    Class {
        name: "Bbot",
        file: "bbot.toml",
        // The report's rate, limited by the serial link (the file runs at 1 kHz).
        rate_hz: 80.0,
        limit: None,
        hold_from_physics: false,
        extra: &[],
        report: None,
    },
    Class {
        name: "Doggo",
        file: "doggo.toml",
        rate_hz: 200.0,
        // The ODrive's configured current limit (A) in the dedicated model the class always
        // ran; the file's 20 A is what the team's boards were set to.
        limit: Some(40.0),
        hold_from_physics: true,
        extra: &["initial", "mocap_hz", "mount", "report_conditions"],
        // MoCap 50 ms late with 1.5 % lost, spiky encoder rates, the 0.0241 A deadband.
        report: Some(Report {
            transport: (0.05, 0.015),
            spikes: (0.01, 5.0),
            deadband: 0.0241,
        }),
    },
];

/// The class called `name`.
pub(crate) fn class(name: &str) -> Option<&'static Class> {
    CLASSES.iter().find(|c| c.name == name)
}

fn known(extra: &[&'static str]) -> Vec<&'static str> {
    COMMON
        .iter()
        .copied()
        .chain(extra.iter().copied())
        .collect()
}

fn wrap<P>(params: P, declared: bool) -> Effect<P> {
    Effect { params, declared }
}

/// Removes keyword `name` and reads it per channel (see [`per_channel`]).
fn take<'py>(
    kw: &mut Kwargs<'py>,
    name: &str,
    len: usize,
    channels: &str,
    single: fn(&Bound<'py, PyAny>) -> bool,
) -> PyResult<Vec<Option<Bound<'py, PyAny>>>> {
    per_channel(name, kw.take(name), len, channels, single)
}

/// Input effects on each actuator (`deadband`, `saturation`, `backlash`, `delay`, `lag`).
fn inputs<'py>(kw: &mut Kwargs<'py>, base: &mut [InputEffects], declared: bool) -> PyResult<()> {
    let nu = base.len();
    let per = |kw: &mut Kwargs<'py>, name: &str| take(kw, name, nu, "actuator", is_number);
    for (i, v) in per(kw, "deadband")?.into_iter().enumerate() {
        if let Some(v) = v {
            let width = number("deadband", &v)?;
            base[i].deadband = Some(wrap(Deadband { width }, declared));
        }
    }
    for (i, v) in per(kw, "saturation")?.into_iter().enumerate() {
        if let Some(v) = v {
            let limit = number("saturation", &v)?;
            base[i].saturation = Some(wrap(Saturation { limit }, declared));
        }
    }
    for (i, v) in per(kw, "backlash")?.into_iter().enumerate() {
        if let Some(v) = v {
            let width = number("backlash", &v)?;
            base[i].backlash = Some(wrap(Backlash { width }, declared));
        }
    }
    for (i, v) in per(kw, "delay")?.into_iter().enumerate() {
        if let Some(v) = v {
            let samples = usize::try_from(count("delay", &v)?)
                .map_err(|_| PyValueError::new_err("delay is too large"))?;
            base[i].delay = Some(wrap(InputDelay { samples }, declared));
        }
    }
    for (i, v) in per(kw, "lag")?.into_iter().enumerate() {
        if let Some(v) = v {
            let time_constant = number("lag", &v)?;
            base[i].lag = Some(wrap(FirstOrderLag { time_constant }, declared));
        }
    }
    Ok(())
}

/// Sensor effects on each channel (`sensor_noise`, `sensor_bias`, `quantization`, `spikes`,
/// `transport`).
fn sensors<'py>(kw: &mut Kwargs<'py>, base: &mut [SensorEffects], declared: bool) -> PyResult<()> {
    let ny = base.len();
    let scalar = |kw: &mut Kwargs<'py>, name: &str| take(kw, name, ny, "sensor channel", is_number);
    for (i, v) in scalar(kw, "sensor_noise")?.into_iter().enumerate() {
        if let Some(v) = v {
            let std = number("sensor_noise", &v)?;
            base[i].noise = Some(wrap(GaussianNoise { std }, declared));
        }
    }
    for (i, v) in scalar(kw, "sensor_bias")?.into_iter().enumerate() {
        if let Some(v) = v {
            let value = number("sensor_bias", &v)?;
            base[i].bias = Some(wrap(Bias { value }, declared));
        }
    }
    for (i, v) in scalar(kw, "quantization")?.into_iter().enumerate() {
        if let Some(v) = v {
            let step = number("quantization", &v)?;
            base[i].quantization = Some(wrap(Quantization { step }, declared));
        }
    }
    let pairs = |kw: &mut Kwargs<'py>, name: &str| take(kw, name, ny, "sensor channel", is_pair);
    for (i, v) in pairs(kw, "spikes")?.into_iter().enumerate() {
        if let Some(v) = v {
            let (probability, magnitude) = pair("spikes (probability, magnitude)", &v)?;
            base[i].spikes = Some(wrap(
                Spikes {
                    probability,
                    magnitude,
                },
                declared,
            ));
        }
    }
    for (i, v) in pairs(kw, "transport")?.into_iter().enumerate() {
        if let Some(v) = v {
            let (latency, loss) = pair("transport (latency, loss)", &v)?;
            base[i].transport = Some(wrap(Transport { latency, loss }, declared));
        }
    }
    Ok(())
}

/// One joint's friction: a Coulomb level (N·m), or a dict `{coulomb, viscous, smoothing}`.
fn friction(ob: &Bound<'_, PyAny>) -> PyResult<Friction> {
    if let Ok(d) = ob.cast::<PyDict>() {
        let mut f = Friction {
            coulomb: 0.0,
            viscous: 0.0,
            smoothing: DEFAULT_FRICTION_SMOOTHING,
        };
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let value = number(&format!("friction['{key}']"), &v)?;
            match key.as_str() {
                "coulomb" => f.coulomb = value,
                "viscous" => f.viscous = value,
                "smoothing" => f.smoothing = value,
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "friction: unknown key '{key}' (coulomb, viscous, smoothing)"
                    )))
                }
            }
        }
        return Ok(f);
    }
    Ok(Friction {
        coulomb: number("friction", ob)?,
        viscous: 0.0,
        smoothing: DEFAULT_FRICTION_SMOOTHING,
    })
}

fn frictions(
    kw: &mut Kwargs<'_>,
    base: &mut [Option<Effect<Friction>>],
    declared: bool,
) -> PyResult<()> {
    let single = |ob: &Bound<'_, PyAny>| is_number(ob) || ob.cast::<PyDict>().is_ok();
    let items = per_channel("friction", kw.take("friction"), base.len(), "joint", single)?;
    for (i, v) in items.into_iter().enumerate() {
        if let Some(v) = v {
            base[i] = Some(wrap(friction(&v)?, declared));
        }
    }
    Ok(())
}

fn com_offset(kw: &mut Kwargs<'_>, declared: bool) -> PyResult<Option<Effect<ComOffset>>> {
    let Some(v) = kw.take("com_offset") else {
        return Ok(None);
    };
    let xyz = numbers("com_offset (x, y, z in m)", &v, 3)?;
    Ok(Some(wrap(
        ComOffset {
            x: xyz[0],
            y: xyz[1],
            z: xyz[2],
        },
        declared,
    )))
}

fn declared(kw: &mut Kwargs<'_>) -> PyResult<bool> {
    kw.take("declared")
        .map_or(Ok(false), |v| flag("declared", &v))
}

/// A built-in robot's file with its keywords put onto it, and what the simulation of the file
/// gets beyond the file (applied by [`Built::setup`] before the first step).
pub(crate) struct Built {
    /// The robot file, its scenario and drives as the keywords say.
    pub(crate) config: RobotConfig,
    inputs: Vec<InputEffects>,
    sensors: Vec<SensorEffects>,
    friction: Vec<Option<Friction>>,
    max_physics_dt: Option<f64>,
    gravity: bool,
    hold_from_physics: bool,
    /// A whole initial state (`initial=`), set once the robot is built at rest.
    pub(crate) initial: Option<Vec<f64>>,
    /// The effects that are on, in the order the class always listed them: per actuator, per
    /// sensor, the centre-of-mass offset, each joint's friction.
    pub(crate) records: Vec<EffectRecord>,
}

impl Built {
    /// Where the class holds its posture by the physics' own holding commands: solves them on
    /// the simulation of the file as the keywords make it and writes them as the file's
    /// `hold_current`.
    pub(crate) fn solve_holds(&mut self) -> Result<(), SimError> {
        if !(self.hold_from_physics && self.gravity) {
            return Ok(());
        }
        let mut sim = RobotSim::new(&self.config)?;
        self.setup(&mut sim)?;
        let holds = sim.holding_commands();
        for (a, hold) in self.config.actuators.iter_mut().zip(holds) {
            a.hold_current = hold;
        }
        Ok(())
    }

    /// Puts what the file does not say onto its simulation.
    pub(crate) fn setup(&self, sim: &mut RobotSim) -> Result<(), SimError> {
        if let Some(dt) = self.max_physics_dt {
            sim.set_max_physics_dt(&self.config, dt)?;
        }
        sim.set_input_effects(&self.inputs)?;
        sim.add_sensor_effects(&self.config, &self.sensors)?;
        sim.set_friction(&self.friction);
        if !self.gravity {
            sim.without_gravity();
        }
        Ok(())
    }
}

/// The robot file of `class`, in the installed package.
pub(crate) fn robot_file(py: Python<'_>, class: &Class) -> PyResult<PathBuf> {
    let init: PathBuf = py.import("upright")?.getattr("__file__")?.extract()?;
    let dir = init.parent().unwrap_or(Path::new("."));
    Ok(dir.join("robots").join(class.file))
}

/// `class(**kwargs)`: its file read from `path`, the keywords put onto it.
pub(crate) fn builtin(
    class: &Class,
    path: &Path,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Built> {
    let mut config = super::file_robot::read(path)?;
    let mut kw = Kwargs::new(class.name, kwargs)?;
    config.sim = SimScenario::default();
    config.set_rate_hz(class.rate_hz);
    if let Some(limit) = class.limit {
        config.actuators.iter_mut().for_each(|a| a.limit = limit);
    }
    let (ny, nu) = (config.sensors.len(), config.actuators.len());
    let mut b = Built {
        inputs: vec![InputEffects::default(); nu],
        sensors: vec![SensorEffects::default(); ny],
        friction: Vec::new(),
        max_physics_dt: None,
        gravity: true,
        hold_from_physics: class.hold_from_physics,
        initial: None,
        records: Vec::new(),
        config,
    };
    let report = kw
        .take("report_conditions")
        .map_or(Ok(false), |v| flag("report_conditions", &v))?;
    if let (true, Some(r)) = (report, class.report) {
        report_conditions(&mut b, r);
    }
    let declared = declared(&mut kw)?;
    let pitch_given = rates(&mut kw, &mut b)?;
    inputs(&mut kw, &mut b.inputs, declared)?;
    sensors(&mut kw, &mut b.sensors, declared)?;
    let mut friction = vec![None; nu];
    frictions(&mut kw, &mut friction, declared)?;
    let offset = com_offset(&mut kw, declared)?;
    if let Some(o) = &offset {
        b.config.sim.com_offset = Some([o.params.x, o.params.y, o.params.z]);
    }
    if let Some(v) = kw.take("mount") {
        b.gravity = mount(&v)?;
        if !b.gravity {
            // Nothing to hold on the stand.
            b.config
                .actuators
                .iter_mut()
                .for_each(|a| a.hold_current = 0.0);
        }
    }
    initial(&mut kw, &mut b, pitch_given)?;
    kw.finish(&known(class.extra))?;
    b.records = effect_records(&b, &offset, &friction)?;
    b.friction = friction.iter().map(|f| f.map(|e| e.params)).collect();
    Ok(b)
}

/// The report's conditions: the transport on every sensor sampled at its own rate, the spikes
/// on every joint-rate sensor, the deadband on every actuator.
fn report_conditions(b: &mut Built, r: Report) {
    let (latency, loss) = r.transport;
    let (probability, magnitude) = r.spikes;
    for (s, effects) in b.config.sensors.iter().zip(&mut b.sensors) {
        if s.rate_hz.is_some() {
            effects.transport = Some(Effect::declared(Transport { latency, loss }));
        }
        let state = s.state.and_then(|i| b.config.states.get(i));
        if state.is_some_and(|st| st.quantity == Quantity::Velocity && st.link.is_none()) {
            effects.spikes = Some(Effect::undeclared(Spikes {
                probability,
                magnitude,
            }));
        }
    }
    for effects in &mut b.inputs {
        effects.deadband = Some(Effect::undeclared(Deadband { width: r.deadband }));
    }
}

/// `control_hz`, `max_physics_dt`, `seed`, `mocap_hz` (the rate of every sensor the file samples
/// at its own rate) and `initial_pitch`; whether `initial_pitch` was given.
fn rates(kw: &mut Kwargs<'_>, b: &mut Built) -> PyResult<bool> {
    if let Some(v) = kw.take("control_hz") {
        let hz = number("control_hz", &v)?;
        if !(hz > 0.0 && hz <= MAX_RATE_HZ) {
            return Err(PyValueError::new_err(format!(
                "control_hz = {hz}: expected a rate in (0, {MAX_RATE_HZ}] Hz"
            )));
        }
        b.config.set_rate_hz(hz);
    }
    if let Some(v) = kw.take("max_physics_dt") {
        b.max_physics_dt = Some(number("max_physics_dt", &v)?);
    }
    if let Some(v) = kw.take("seed") {
        b.config.sim.seed = count("seed", &v)?;
    }
    if let Some(v) = kw.take("mocap_hz") {
        let hz = number("mocap_hz", &v)?;
        for s in b.config.sensors.iter_mut().filter(|s| s.rate_hz.is_some()) {
            s.rate_hz = Some(hz);
        }
    }
    let pitch = kw.take("initial_pitch");
    if let Some(v) = &pitch {
        b.config.sim.initial_pitch = number("initial_pitch", v)?;
    }
    Ok(pitch.is_some())
}

/// `mount`: whether gravity acts in the robot's plane ('pinned', as it balances) or not
/// ('stand': lying on its side, for characterizing the motors).
fn mount(v: &Bound<'_, PyAny>) -> PyResult<bool> {
    let mount: String = v
        .extract()
        .map_err(|_| PyTypeError::new_err("mount must be 'pinned' or 'stand'"))?;
    match mount.as_str() {
        "pinned" => Ok(true),
        "stand" => Ok(false),
        other => Err(PyValueError::new_err(format!(
            "mount must be 'pinned' or 'stand', got '{other}'"
        ))),
    }
}

/// `initial`: the whole state at t = 0 (its tilt entry `initial_pitch`, if that is given too).
fn initial(kw: &mut Kwargs<'_>, b: &mut Built, pitch_given: bool) -> PyResult<()> {
    let Some(v) = kw.take("initial") else {
        return Ok(());
    };
    let names: Vec<&str> = b.config.states.iter().map(|s| s.name.as_str()).collect();
    let what = format!("initial (state [{}])", names.join(", "));
    let mut x = numbers(&what, &v, names.len())?;
    if let (Some(t), true) = (super::file_robot::tilt_state(&b.config), pitch_given) {
        x[t] = b.config.sim.initial_pitch;
    }
    b.initial = Some(x);
    Ok(())
}

/// The effects of `b` as the class lists them.
fn effect_records(
    b: &Built,
    offset: &Option<Effect<ComOffset>>,
    friction: &[Option<Effect<Friction>>],
) -> PyResult<Vec<EffectRecord>> {
    let bad = |e: SimError| PyValueError::new_err(e.to_string());
    let mut out = Vec::new();
    for (a, e) in b.config.actuators.iter().zip(&b.inputs) {
        out.extend(e.records(&a.name).map_err(bad)?);
    }
    for (s, e) in b.config.sensors.iter().zip(&b.sensors) {
        out.extend(e.records(&s.name).map_err(bad)?);
    }
    let body = super::file_robot::tilt_state(&b.config)
        .and_then(|t| b.config.states.get(t))
        .and_then(|s| s.link.clone())
        .unwrap_or_default();
    record(offset, &body, &mut out).map_err(bad)?;
    for (a, f) in b.config.actuators.iter().zip(friction) {
        let joint = a.joint.as_deref().unwrap_or(&a.name);
        record(f, joint, &mut out).map_err(bad)?;
    }
    Ok(out)
}

/// Checks an effect of the plant and, if it is on, appends its record.
fn record<P: Describe>(
    effect: &Option<Effect<P>>,
    target: &str,
    out: &mut Vec<EffectRecord>,
) -> Result<(), SimError> {
    if let Some(e) = effect {
        e.params.validate()?;
        out.push(EffectRecord {
            kind: e.params.kind(),
            target: target.to_string(),
            parameters: e.params.parameters(),
            declared: e.declared,
        });
    }
    Ok(())
}
