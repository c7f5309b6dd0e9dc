//! `Bbot(**effects)` / `Doggo(**effects)`: keyword arguments to `BbotConfig` / `DoggoConfig`.
//!
//! Every effect is off unless named. A number applies to every channel of its kind; a sequence
//! gives one value per channel (`None` = off there). Effects are injected unannounced
//! (`declared=False`, what the identification is scored against) unless `declared=True`.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use upright_sim::effects::{
    Backlash, Bias, ComOffset, Deadband, Effect, FirstOrderLag, Friction, GaussianNoise,
    InputDelay, Quantization, Saturation, Spikes, Transport,
};
use upright_sim::{BbotConfig, DoggoConfig, DoggoState, InputEffects, Mount, SensorEffects};

use super::kwargs::{count, flag, is_number, is_pair, number, numbers, pair, per_channel, Kwargs};

/// Speed (rad/s) below which a Coulomb friction given as a bare number is smoothed.
pub(crate) const DEFAULT_FRICTION_SMOOTHING: f64 = 0.1;

/// Keywords both robots accept.
const COMMON: [&str; 16] = [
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
];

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
fn inputs<'py, const NU: usize>(
    kw: &mut Kwargs<'py>,
    base: &mut [InputEffects; NU],
    declared: bool,
) -> PyResult<()> {
    let per = |kw: &mut Kwargs<'py>, name: &str| take(kw, name, NU, "actuator", is_number);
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
fn sensors<'py, const NY: usize>(
    kw: &mut Kwargs<'py>,
    base: &mut [SensorEffects; NY],
    declared: bool,
) -> PyResult<()> {
    let scalar = |kw: &mut Kwargs<'py>, name: &str| take(kw, name, NY, "sensor channel", is_number);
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
    let pairs = |kw: &mut Kwargs<'py>, name: &str| take(kw, name, NY, "sensor channel", is_pair);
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
    base: &mut [Option<Effect<Friction>>; 2],
    declared: bool,
) -> PyResult<()> {
    let single = |ob: &Bound<'_, PyAny>| is_number(ob) || ob.cast::<PyDict>().is_ok();
    let items = per_channel("friction", kw.take("friction"), 2, "joint", single)?;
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

/// Rates and seed, shared by both robots.
fn timing(kw: &mut Kwargs<'_>, hz: &mut f64, dt: &mut f64, seed: &mut u64) -> PyResult<()> {
    if let Some(v) = kw.take("control_hz") {
        *hz = number("control_hz", &v)?;
    }
    if let Some(v) = kw.take("max_physics_dt") {
        *dt = number("max_physics_dt", &v)?;
    }
    if let Some(v) = kw.take("seed") {
        *seed = count("seed", &v)?;
    }
    Ok(())
}

fn declared(kw: &mut Kwargs<'_>) -> PyResult<bool> {
    kw.take("declared")
        .map_or(Ok(false), |v| flag("declared", &v))
}

/// `Bbot(**effects)`.
pub(crate) fn bbot_config(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<BbotConfig> {
    let mut kw = Kwargs::new("Bbot", kwargs)?;
    let mut c = BbotConfig::default();
    let declared = declared(&mut kw)?;
    timing(
        &mut kw,
        &mut c.control_hz,
        &mut c.max_physics_dt,
        &mut c.seed,
    )?;
    inputs(&mut kw, &mut c.inputs, declared)?;
    sensors(&mut kw, &mut c.sensors, declared)?;
    frictions(&mut kw, &mut c.wheel_friction, declared)?;
    c.com_offset = com_offset(&mut kw, declared)?;
    if let Some(v) = kw.take("initial_pitch") {
        c.initial_pitch = number("initial_pitch", &v)?;
    }
    kw.finish(&known(&["initial_pitch"]))?;
    Ok(c)
}

/// `Doggo(**effects)`.
pub(crate) fn doggo_config(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<DoggoConfig> {
    let mut kw = Kwargs::new("Doggo", kwargs)?;
    let report = kw
        .take("report_conditions")
        .map_or(Ok(false), |v| flag("report_conditions", &v))?;
    let mut c = if report {
        DoggoConfig::report_conditions()
    } else {
        DoggoConfig::default()
    };
    let declared = declared(&mut kw)?;
    timing(
        &mut kw,
        &mut c.control_hz,
        &mut c.max_physics_dt,
        &mut c.seed,
    )?;
    inputs(&mut kw, &mut c.inputs, declared)?;
    sensors(&mut kw, &mut c.sensors, declared)?;
    frictions(&mut kw, &mut c.motor_friction, declared)?;
    c.com_offset = com_offset(&mut kw, declared)?;
    if let Some(v) = kw.take("mocap_hz") {
        c.mocap_hz = number("mocap_hz", &v)?;
    }
    if let Some(v) = kw.take("mount") {
        let mount: String = v.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err("mount must be 'pinned' or 'stand'")
        })?;
        c.mount = match mount.as_str() {
            "pinned" => Mount::PinnedFoot,
            "stand" => Mount::Stand,
            other => {
                return Err(PyValueError::new_err(format!(
                    "mount must be 'pinned' or 'stand', got '{other}'"
                )))
            }
        };
    }
    if let Some(v) = kw.take("initial") {
        let x = numbers(
            "initial (state [theta1, theta2, phi, theta1_rate, theta2_rate, phi_rate])",
            &v,
            6,
        )?;
        c.initial = DoggoState {
            theta: [x[0], x[1]],
            phi: x[2],
            theta_rate: [x[3], x[4]],
            phi_rate: x[5],
        };
    }
    if let Some(v) = kw.take("initial_pitch") {
        c.initial.phi = number("initial_pitch", &v)?;
    }
    kw.finish(&known(&[
        "initial_pitch",
        "initial",
        "mocap_hz",
        "mount",
        "report_conditions",
    ]))?;
    Ok(c)
}
