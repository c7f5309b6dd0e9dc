//! The checks of the config's tables other than the sensor and actuator lists: the loop, the
//! model, the LQR weights, the estimator, the safety limits, the backend and the scenario.
//! One function per table; each returns the first value that is out of range.

use super::checker::Checker;
use super::range::Interval;
use super::spans::Step::{Item, Key};
use super::{
    run_cycles, ConfigError, EstimatorConfig, IntegralConfig, LoopConfig, LqrWeights, ModelConfig,
    ReadingOffset, RobotConfig, SensorConfig, SimScenario, MAX_INPUTS, MAX_RATE_HZ, MAX_STATES,
};

/// Largest |tilt| a tilt cutoff or a starting tilt may be (rad): beyond it the body lies flat.
pub const MAX_TILT_RAD: f64 = 1.5;
/// Largest |push| of a simulated scenario (N·s): about 7.7 m/s on the 1.3 kg Bbot, far beyond
/// any recovery, still well inside what the physics integrates.
pub const MAX_PUSH_IMPULSE: f64 = 10.0;
/// Largest |component| of a simulated centre-of-mass offset (m): 10 cm is most of Bbot's body.
pub const MAX_COM_OFFSET_M: f64 = 0.1;

/// `[loop]`: the rate within (0, [`MAX_RATE_HZ`]], a duration of at least one cycle.
pub(crate) fn check_loop(c: &Checker<'_>, l: &LoopConfig) -> Result<(), ConfigError> {
    let rate = *l.rate_hz.get_ref();
    let at = [Key("loop"), Key("rate_hz")];
    c.number(
        &at,
        "loop.rate_hz",
        rate,
        Interval::positive_up_to(MAX_RATE_HZ, "Hz"),
    )?;
    run_cycles(l.duration_s, rate)
        .map(|_| ())
        .map_err(|allowed| {
            let at = [Key("loop"), Key("duration_s")];
            c.out_of_range(&at, "loop.duration_s", l.duration_s.to_string(), allowed)
        })
}

/// `[model]`: printed matrices are finite, `A` square, `B` with as many rows, and their sizes
/// agree with the LQR weights.
pub(crate) fn check_model(c: &Checker<'_>, config: &RobotConfig) -> Result<(), ConfigError> {
    let ModelConfig::Matrices { a, b } = &config.model else {
        return Ok(());
    };
    let n = a.len();
    c.count(&[Key("model"), Key("A")], "model.A", n, MAX_STATES)?;
    check_rows(c, "A", a, n)?;
    let states = config.lqr.q_diag.get_ref().len();
    if n != states {
        let message = format!("has {n} states, lqr.q_diag has {states}");
        return Err(c.invalid(&[Key("model"), Key("A")], "model.A", message));
    }
    if b.len() != n {
        let message = format!("has {} rows, A has {n}", b.len());
        return Err(c.invalid(&[Key("model"), Key("B")], "model.B", message));
    }
    let m = b.first().map_or(0, Vec::len);
    let first = [Key("model"), Key("B"), Item(0)];
    c.count(&first, "model.B[0]", m, MAX_INPUTS)?;
    check_rows(c, "B", b, m)?;
    let inputs = config.lqr.r_diag.get_ref().len();
    if m != inputs {
        let message = format!("has {m} inputs (columns), lqr.r_diag has {inputs}");
        return Err(c.invalid(&[Key("model"), Key("B")], "model.B", message));
    }
    Ok(())
}

/// Every row of matrix `name` has `width` finite entries.
fn check_rows(
    c: &Checker<'_>,
    name: &str,
    rows: &[Vec<f64>],
    width: usize,
) -> Result<(), ConfigError> {
    let per = if name == "A" {
        "one per state: A is square"
    } else {
        "one per model input, as in row 0"
    };
    for (i, row) in rows.iter().enumerate() {
        let at = [Key("model"), Key(name), Item(i)];
        let key = format!("model.{name}[{i}]");
        if row.len() != width {
            let message = format!("has {} entries, expected {width} ({per})", row.len());
            return Err(c.invalid(&at, &key, message));
        }
        c.entries(&at, &key, row, Interval::FINITE)?;
    }
    Ok(())
}

/// `[lqr]`: one weight per state (each >= 0) and per model input (each > 0).
pub(crate) fn check_lqr(c: &Checker<'_>, lqr: &LqrWeights) -> Result<(), ConfigError> {
    let q = [Key("lqr"), Key("q_diag")];
    c.count(&q, "lqr.q_diag", lqr.q_diag.get_ref().len(), MAX_STATES)?;
    c.entries(
        &q,
        "lqr.q_diag",
        lqr.q_diag.get_ref(),
        Interval::NON_NEGATIVE,
    )?;
    let r = [Key("lqr"), Key("r_diag")];
    c.count(&r, "lqr.r_diag", lqr.r_diag.get_ref().len(), MAX_INPUTS)?;
    c.entries(&r, "lqr.r_diag", lqr.r_diag.get_ref(), Interval::POSITIVE)?;
    lqr.integral.map_or(Ok(()), |i| {
        check_integral(c, &i, lqr.q_diag.get_ref().len())
    })
}

/// `[lqr] integral`: a state of the model, a weight > 0, a bound > 0 if given.
fn check_integral(c: &Checker<'_>, i: &IntegralConfig, states: usize) -> Result<(), ConfigError> {
    let at = [Key("lqr"), Key("integral"), Key("state")];
    if i.state >= states {
        let message = format!(
            "is state {}, the model has {states} (0 to {})",
            i.state,
            states - 1
        );
        return Err(c.invalid(&at, "lqr.integral.state", message));
    }
    c.number(
        &[Key("lqr"), Key("integral"), Key("weight")],
        "lqr.integral.weight",
        i.weight,
        Interval::POSITIVE,
    )?;
    c.optional(
        &[Key("lqr"), Key("integral"), Key("limit")],
        "lqr.integral.limit",
        i.limit,
        Interval::POSITIVE,
    )
}

/// `[estimator]`: one process noise per state (each >= 0), a positive gate, a reading offset on
/// a sensor that measures a state.
pub(crate) fn check_estimator(
    c: &Checker<'_>,
    e: &EstimatorConfig,
    states: usize,
    sensors: &[SensorConfig],
) -> Result<(), ConfigError> {
    let at = [Key("estimator"), Key("process_noise_diag")];
    let key = "estimator.process_noise_diag";
    let noise = e.process_noise_diag.get_ref();
    if noise.len() != states {
        let message = format!("has {} entries, q_diag has {states}", noise.len());
        return Err(c.invalid(&at, key, message));
    }
    c.entries(&at, key, noise, Interval::NON_NEGATIVE)?;
    let gate = [Key("estimator"), Key("gate_chi2")];
    c.optional(
        &gate,
        "estimator.gate_chi2",
        e.gate_chi2,
        Interval::POSITIVE,
    )?;
    e.reading_offset
        .as_ref()
        .map_or(Ok(()), |o| check_reading_offset(c, o, sensors))
}

/// `[estimator] reading_offset`: a sensor by name that measures a state, a prior variance > 0,
/// a process noise >= 0.
fn check_reading_offset(
    c: &Checker<'_>,
    o: &ReadingOffset,
    sensors: &[SensorConfig],
) -> Result<(), ConfigError> {
    let at = [Key("estimator"), Key("reading_offset"), Key("sensor")];
    let key = "estimator.reading_offset.sensor";
    match sensors.iter().find(|s| s.name == o.sensor) {
        None => {
            let names: Vec<&str> = sensors.iter().map(|s| s.name.as_str()).collect();
            let message = format!(
                "`{}` is not a sensor (sensors: {})",
                o.sensor,
                names.join(", ")
            );
            return Err(c.invalid(&at, key, message));
        }
        Some(s) if s.state.is_none() => {
            let message = format!("`{}` measures no model state", o.sensor);
            return Err(c.invalid(&at, key, message));
        }
        Some(_) => {}
    }
    c.number(
        &[
            Key("estimator"),
            Key("reading_offset"),
            Key("prior_variance"),
        ],
        "estimator.reading_offset.prior_variance",
        o.prior_variance,
        Interval::POSITIVE,
    )?;
    c.optional(
        &[
            Key("estimator"),
            Key("reading_offset"),
            Key("process_noise"),
        ],
        "estimator.reading_offset.process_noise",
        o.process_noise,
        Interval::NON_NEGATIVE,
    )
}

/// `[safety]`: the tilt channel is a sensor; the cutoff is within (0, [`MAX_TILT_RAD`]] and
/// comes with a channel.
pub(crate) fn check_safety(c: &Checker<'_>, config: &RobotConfig) -> Result<(), ConfigError> {
    let safety = &config.safety;
    if let Some(tilt) = &safety.tilt_channel {
        if !config.sensors.iter().any(|s| &s.name == tilt) {
            let names: Vec<&str> = config.sensors.iter().map(|s| s.name.as_str()).collect();
            let message = format!("`{tilt}` is not a sensor (sensors: {})", names.join(", "));
            let at = [Key("safety"), Key("tilt_channel")];
            return Err(c.invalid(&at, "safety.tilt_channel", message));
        }
    }
    let at = [Key("safety"), Key("tilt_limit")];
    let range = Interval::positive_up_to(MAX_TILT_RAD, "rad");
    c.optional(&at, "safety.tilt_limit", safety.tilt_limit, range)?;
    if safety.tilt_limit.is_some() && safety.tilt_channel.is_none() {
        let message = "a tilt cutoff needs safety.tilt_channel, the sensor it watches".into();
        return Err(c.invalid(&at, "safety.tilt_limit", message));
    }
    Ok(())
}

/// `[backend]`: what can be checked without the hardware (the backends check the rest when
/// they connect): a positive baud rate, ODrive axes 0 and 1, ±1 motor and encoder directions.
pub(crate) fn check_backend(c: &Checker<'_>, config: &RobotConfig) -> Result<(), ConfigError> {
    let backend = &config.backend;
    if backend.baud == Some(0) {
        let at = [Key("backend"), Key("baud")];
        return Err(c.out_of_range(&at, "backend.baud", "0".into(), "a rate > 0".into()));
    }
    c.optional(
        &[Key("backend"), Key("latency_timer_ms")],
        "backend.latency_timer_ms",
        backend.latency_timer_ms.map(f64::from),
        Interval {
            lo: Some(1.0),
            lo_closed: true,
            hi: Some(255.0),
            unit: "ms",
        },
    )?;
    if let Some(us) = backend.return_delay_us {
        if us > 508 || us % 2 != 0 {
            let at = [Key("backend"), Key("return_delay_us")];
            let allowed = "an even number of µs in [0, 508] (the servo counts in 2 µs units)";
            return Err(c.out_of_range(
                &at,
                "backend.return_delay_us",
                us.to_string(),
                allowed.into(),
            ));
        }
    }
    let motors = backend.odrive.as_ref().map_or(&[][..], |o| &o.motors[..]);
    if let Some((i, m)) = motors.iter().enumerate().find(|(_, m)| m.axis > 1) {
        let at = [
            Key("backend"),
            Key("odrive"),
            Key("motors"),
            Item(i),
            Key("axis"),
        ];
        let key = format!("backend.odrive.motors.{}.axis", m.name);
        return Err(c.out_of_range(&at, &key, m.axis.to_string(), "0 or 1".into()));
    }
    // A sign, not a gain: a 2 would drive the motor at twice the loop's current.
    for (i, m) in motors.iter().enumerate() {
        for (field, sign) in [
            ("direction", m.direction),
            ("encoder_direction", m.encoder_direction),
        ] {
            if sign != 1 && sign != -1 {
                let at = [
                    Key("backend"),
                    Key("odrive"),
                    Key("motors"),
                    Item(i),
                    Key(field),
                ];
                let key = format!("backend.odrive.motors.{}.{field}", m.name);
                return Err(c.out_of_range(&at, &key, sign.to_string(), "1 or -1".into()));
            }
        }
    }
    let boards = backend.odrive.as_ref().map_or(0, |o| o.ports.len());
    if let Some((i, m)) = motors.iter().enumerate().find(|(_, m)| m.board >= boards) {
        let at = [
            Key("backend"),
            Key("odrive"),
            Key("motors"),
            Item(i),
            Key("board"),
        ];
        let key = format!("backend.odrive.motors.{}.board", m.name);
        let allowed = format!("a board index below {boards} (backend.odrive.ports)");
        return Err(c.out_of_range(&at, &key, m.board.to_string(), allowed));
    }
    Ok(())
}

/// `[sim]`: a starting tilt within ±[`MAX_TILT_RAD`], a push at a time >= 0 of at most
/// ±[`MAX_PUSH_IMPULSE`], a deadband >= 0, velocity spikes of chance 0 to 0.5 and height 0 to
/// 1000, each centre-of-mass offset component within
/// ±[`MAX_COM_OFFSET_M`].
/// `shifts_com`: the config's simulation applies `com_offset` (to a floating base's root link).
pub(crate) fn check_sim(
    c: &Checker<'_>,
    sim: &SimScenario,
    shifts_com: bool,
) -> Result<(), ConfigError> {
    c.number(
        &[Key("sim"), Key("initial_pitch")],
        "sim.initial_pitch",
        sim.initial_pitch,
        Interval::symmetric(MAX_TILT_RAD, "rad"),
    )?;
    c.optional(
        &[Key("sim"), Key("push_at_s")],
        "sim.push_at_s",
        sim.push_at_s,
        Interval {
            unit: "s",
            ..Interval::NON_NEGATIVE
        },
    )?;
    c.optional(
        &[Key("sim"), Key("push_impulse")],
        "sim.push_impulse",
        sim.push_impulse,
        Interval::symmetric(MAX_PUSH_IMPULSE, "N·s"),
    )?;
    c.optional(
        &[Key("sim"), Key("undeclared_deadband")],
        "sim.undeclared_deadband",
        sim.undeclared_deadband,
        Interval::NON_NEGATIVE,
    )?;
    if let Some(spikes) = sim.velocity_spikes {
        let at = |f| [Key("sim"), Key("velocity_spikes"), Key(f)];
        let chance = Interval {
            hi: Some(0.5),
            ..Interval::NON_NEGATIVE
        };
        let (p, m) = (spikes.probability, spikes.magnitude);
        c.number(
            &at("probability"),
            "sim.velocity_spikes.probability",
            p,
            chance,
        )?;
        let height = Interval {
            hi: Some(1000.0),
            ..Interval::NON_NEGATIVE
        };
        c.number(&at("magnitude"), "sim.velocity_spikes.magnitude", m, height)?;
    }
    let offset = [Key("sim"), Key("com_offset")];
    if sim.com_offset.is_some() && !shifts_com {
        let message = "only Bbot's simulation and those of floating-base robot files (`urdf` \
                       with base = \"floating\") can shift the centre of mass (of the root \
                       link); remove the key"
            .to_string();
        return Err(c.invalid(&offset, "sim.com_offset", message));
    }
    c.entries(
        &offset,
        "sim.com_offset",
        &sim.com_offset.unwrap_or_default(),
        Interval::symmetric(MAX_COM_OFFSET_M, "m"),
    )
}
