//! Designing the loop's controller from a [`RobotConfig`] and a continuous model: ZOH at the
//! loop rate, LQR on the model's inputs, the Kalman filter on the configured sensors, actuator
//! maps with their directions, and the safety limits.
//!
//! Several actuators may realize one model input (Bbot's two wheels drive one common-mode
//! input): the gain is copied to each of them, and the estimator's input matrix splits the
//! model's input column between them, so it predicts with what the actuators really received.

use crate::config::{ActuatorKind, RobotConfig};
use nalgebra::{Const, DMatrix, DVector, DefaultAllocator, Dim, OMatrix, OVector, U1};
use upright_core::dims::SquareDim;
use upright_core::kalman::KalmanAlloc;
use upright_core::{
    dlqr, zoh, ActuatorMap, Controller, Gate, IntegralAction, Kalman, LqrSolution,
    OffsetFreeController, Safety, SafetyLimits, Window,
};

/// Why a controller could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The config and the model disagree on a size.
    #[error("{what}: config has {config}, the model has {model}")]
    Size {
        /// What disagrees.
        what: &'static str,
        /// The config's count.
        config: usize,
        /// The model's count.
        model: usize,
    },
    /// The LQR design failed.
    #[error("LQR design: {0}")]
    Lqr(upright_core::LqrError),
    /// The discretization failed.
    #[error("discretization: {0}")]
    Model(upright_core::model::ModelError),
    /// The estimator could not be built.
    #[error("estimator: {0}")]
    Kalman(upright_core::KalmanError),
    /// The safety limits are unusable.
    #[error("safety limits: {}", limits_text(.0))]
    Limits(upright_core::safety::LimitsError),
    /// The integral action (`[lqr] integral`) could not be built, or the run path has none.
    #[error("lqr.integral: {0}")]
    Integral(String),
    /// The MPC (`[controller] kind = "mpc"`) could not be built.
    #[error("controller: MPC: {0}")]
    Mpc(String),
    /// `[estimator] reading_offset` on a run path without it.
    #[error(
        "estimator.reading_offset: the delayed-measurement filter (a sensor's latency_s) and \
         the MPC have no offset state yet: remove the key"
    )]
    ReadingOffset,
}

/// What a [`upright_core::safety::LimitsError`] means, in the config's terms (the core crate has
/// no text of its own: it is `no_std`).
fn limits_text(e: &upright_core::safety::LimitsError) -> String {
    use upright_core::safety::LimitsError;
    match e {
        LimitsError::EmptyCommandWindow { actuator } => format!(
            "actuator {actuator}: its command window is empty or NaN (actuators[{actuator}].limit must be a finite number > 0)"
        ),
        LimitsError::BadRate { actuator } => format!(
            "actuator {actuator}: its rate limit is negative or NaN (actuators[{actuator}].rate_limit must be a finite number > 0)"
        ),
        LimitsError::BadTilt => "the tilt cutoff is unusable: safety.tilt_channel must name a sensor and safety.tilt_limit be a finite number > 0".into(),
    }
}

/// The design behind a controller, for reports.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// Discrete state matrix.
    pub ad: DMatrix<f64>,
    /// Discrete input matrix (model inputs).
    pub bd: DMatrix<f64>,
    /// The LQR solution on the model inputs; with `[lqr] integral`, on the model augmented by
    /// the integrator (its last state), so its stability is the whole loop's.
    pub lqr: LqrSolution<nalgebra::Dyn, nalgebra::Dyn>,
}

fn size(what: &'static str, config: usize, model: usize) -> Result<(), BuildError> {
    if config == model {
        Ok(())
    } else {
        Err(BuildError::Size {
            what,
            config,
            model,
        })
    }
}

/// Builds the controller for `config` on the continuous model `(a, b)`.
pub fn build_controller<NX, const NU: usize, const NY: usize>(
    config: &RobotConfig,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
) -> Result<(Controller<NX, NU, NY>, Design), BuildError>
where
    NX: SquareDim,
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    plain_only(config)?;
    let nx = state_count::<NX>(a.nrows());
    size("states (model vs type)", a.nrows(), nx)?;
    size("states (lqr.q_diag)", config.lqr.q_diag.get_ref().len(), nx)?;
    size(
        "model inputs (lqr.r_diag)",
        config.lqr.r_diag.get_ref().len(),
        b.ncols(),
    )?;
    size("actuators", config.actuators.len(), NU)?;
    size("sensors", config.sensors.len(), NY)?;
    let dt = 1.0 / *config.loop_.rate_hz.get_ref();
    let (ad, bd) = zoh::<nalgebra::Dyn, nalgebra::Dyn>(a, b, dt).map_err(BuildError::Model)?;
    build_controller_discrete(config, ad, bd)
}

/// [`build_controller`] on a model already sampled at the loop rate `(ad, bd)` (e.g. the
/// simulation's own sampled linearization, consistent with its solver where a continuous
/// linearization is not). A config with `[lqr] integral` is refused: the plain controller has no
/// integrator (use [`build_regulator_discrete`]).
pub fn build_controller_discrete<NX, const NU: usize, const NY: usize>(
    config: &RobotConfig,
    ad: DMatrix<f64>,
    bd: DMatrix<f64>,
) -> Result<(Controller<NX, NU, NY>, Design), BuildError>
where
    NX: SquareDim,
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    plain_only(config)?;
    let (controller, _, design) = design_discrete(config, ad, bd)?;
    Ok((controller, design))
}

/// [`build_controller`] with the integral action `[lqr] integral` asks for (none if absent):
/// the LQR designed on the model augmented by the integrator, the integrator's gain beside it.
pub fn build_regulator<NX, const NU: usize, const NY: usize>(
    config: &RobotConfig,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
) -> Result<(OffsetFreeController<NX, NU, NY>, Design), BuildError>
where
    NX: SquareDim,
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    let dt = 1.0 / *config.loop_.rate_hz.get_ref();
    let (ad, bd) = zoh::<nalgebra::Dyn, nalgebra::Dyn>(a, b, dt).map_err(BuildError::Model)?;
    build_regulator_discrete(config, ad, bd)
}

/// [`build_regulator`] on a model already sampled at the loop rate.
pub fn build_regulator_discrete<NX, const NU: usize, const NY: usize>(
    config: &RobotConfig,
    ad: DMatrix<f64>,
    bd: DMatrix<f64>,
) -> Result<(OffsetFreeController<NX, NU, NY>, Design), BuildError>
where
    NX: SquareDim,
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    let (controller, integral, design) = design_discrete(config, ad, bd)?;
    let regulator = OffsetFreeController::new(controller, integral)
        .map_err(|e| BuildError::Integral(e.to_string()))?;
    Ok((regulator, design))
}

/// What a controller is assembled from, designed on `(ad, bd)`: the Kalman filter, the gain and
/// the estimator's input matrix in actuator space, the actuator maps, the safety layer, the
/// integrator (if the config asks for one) and the design.
pub struct Parts<NX: SquareDim, const NU: usize, const NY: usize>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    /// The estimator.
    pub kalman: Kalman<NX, Const<NU>, Const<NY>>,
    /// The LQR gain per actuator.
    pub gain: OMatrix<f64, Const<NU>, NX>,
    /// Each actuator's column of the model's input matrix (its share of its model input).
    pub b_act: OMatrix<f64, NX, Const<NU>>,
    /// Model units to each actuator's command.
    pub maps: [ActuatorMap; NU],
    /// The safety layer.
    pub safety: Safety<NY, NU>,
    /// The integrator `[lqr] integral` asks for.
    pub integral: Option<IntegralAction<NU>>,
    /// The design behind the gain.
    pub design: Design,
}

/// The controller, its integrator (if the config asks for one) and the design, on `(ad, bd)`.
#[allow(clippy::type_complexity)]
fn design_discrete<NX, const NU: usize, const NY: usize>(
    config: &RobotConfig,
    ad: DMatrix<f64>,
    bd: DMatrix<f64>,
) -> Result<(Controller<NX, NU, NY>, Option<IntegralAction<NU>>, Design), BuildError>
where
    NX: SquareDim,
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    let p = design_parts(config, ad, bd)?;
    let controller = Controller::new(p.kalman, p.gain, p.maps, p.safety);
    Ok((controller, p.integral, p.design))
}

/// The parts of the controller for `config` on `(ad, bd)`.
pub fn design_parts<NX, const NU: usize, const NY: usize>(
    config: &RobotConfig,
    ad: DMatrix<f64>,
    bd: DMatrix<f64>,
) -> Result<Parts<NX, NU, NY>, BuildError>
where
    NX: SquareDim,
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    let model = ad.nrows();
    // The estimate: the model's states, and the reading offset after them if configured.
    let estimated = model + usize::from(config.estimator.reading_offset.is_some());
    let nx = state_count::<NX>(estimated);
    size(
        "states (model + estimator.reading_offset vs the controller's type)",
        estimated,
        nx,
    )?;
    size(
        "states (lqr.q_diag)",
        config.lqr.q_diag.get_ref().len(),
        model,
    )?;
    size(
        "model inputs (lqr.r_diag)",
        config.lqr.r_diag.get_ref().len(),
        bd.ncols(),
    )?;
    size("actuators", config.actuators.len(), NU)?;
    size("sensors", config.sensors.len(), NY)?;
    let dt = 1.0 / *config.loop_.rate_hz.get_ref();
    let lqr = regulator_lqr(config, &ad, &bd, dt)?;

    // Actuator-space gain and input matrix; the reading offset is not a state to act on (it
    // corrupts a reading), so its columns are zero.
    let shares = input_shares(config, bd.ncols());
    let n = NX::from_usize(nx);
    let k_act = OMatrix::<f64, Const<NU>, NX>::from_fn_generic(Const::<NU>, n, |i, j| {
        if j < model {
            lqr.k[(config.actuators[i].model_input, j)]
        } else {
            0.0
        }
    });
    let b_act = OMatrix::<f64, NX, Const<NU>>::from_fn_generic(n, Const::<NU>, |row, i| {
        let input = config.actuators[i].model_input;
        if row < model {
            bd[(row, input)] * shares[i]
        } else {
            0.0
        }
    });
    let integral = match config.lqr.integral {
        Some(i) => {
            let gain = core::array::from_fn(|a| lqr.k[(config.actuators[a].model_input, model)]);
            let limit = i.limit.unwrap_or(f64::INFINITY);
            Some(
                IntegralAction::new(i.state, dt, gain, limit)
                    .map_err(|e| BuildError::Integral(e.to_string()))?,
            )
        }
        None => None,
    };
    let kalman = estimator::<NX, NU, NY>(config, &ad, b_act.clone())?;
    let maps: [ActuatorMap; NU] = core::array::from_fn(|i| actuator_map(config, i));
    let safety = Safety::new(safety_limits::<NY, NU>(config)).map_err(BuildError::Limits)?;
    Ok(Parts {
        kalman,
        gain: k_act,
        b_act,
        maps,
        safety,
        integral,
        design: Design { ad, bd, lqr },
    })
}

/// The LQR on `(ad, bd)` with the config's weights; with `[lqr] integral`, on the model
/// augmented by `z ← z + dt·x_state` with weight `weight` on `z` (its gain is the last column).
fn regulator_lqr(
    config: &RobotConfig,
    ad: &DMatrix<f64>,
    bd: &DMatrix<f64>,
    dt: f64,
) -> Result<LqrSolution<nalgebra::Dyn, nalgebra::Dyn>, BuildError> {
    let q = DVector::from_vec(config.lqr.q_diag.get_ref().clone());
    let r = DMatrix::from_diagonal(&DVector::from_vec(config.lqr.r_diag.get_ref().clone()));
    let Some(integral) = config.lqr.integral else {
        let q = DMatrix::from_diagonal(&q);
        return dlqr::<nalgebra::Dyn, nalgebra::Dyn>(ad, bd, &q, &r).map_err(BuildError::Lqr);
    };
    let nx = ad.nrows();
    if integral.state >= nx {
        return Err(BuildError::Integral(format!(
            "state {} does not exist: the model has {nx} states",
            integral.state
        )));
    }
    let mut a = DMatrix::zeros(nx + 1, nx + 1);
    a.view_mut((0, 0), (nx, nx)).copy_from(ad);
    a[(nx, integral.state)] = dt;
    a[(nx, nx)] = 1.0;
    let mut b = DMatrix::zeros(nx + 1, bd.ncols());
    b.view_mut((0, 0), (nx, bd.ncols())).copy_from(bd);
    let q = DMatrix::from_diagonal(&q.push(integral.weight));
    dlqr::<nalgebra::Dyn, nalgebra::Dyn>(&a, &b, &q, &r).map_err(BuildError::Lqr)
}

/// Refuses what the plain controller would not run: an integrator, a reading offset.
fn plain_only(config: &RobotConfig) -> Result<(), BuildError> {
    if config.lqr.integral.is_some() {
        return Err(BuildError::Integral(
            "the delayed-measurement filter (a sensor's latency_s) and the MPC have no \
             integral action yet: remove `integral` from [lqr]"
                .into(),
        ));
    }
    if config.estimator.reading_offset.is_some() {
        return Err(BuildError::ReadingOffset);
    }
    Ok(())
}

/// The state count of dimension `NX`: its value for a fixed size, the model's for `Dyn`.
fn state_count<NX: Dim>(model: usize) -> usize {
    NX::try_to_usize().unwrap_or(model)
}

/// For each actuator, the fraction of its model input it provides (1 / number of actuators
/// sharing that input).
fn input_shares(config: &RobotConfig, inputs: usize) -> Vec<f64> {
    let mut count = vec![0usize; inputs];
    for a in &config.actuators {
        if let Some(c) = count.get_mut(a.model_input) {
            *c += 1;
        }
    }
    config
        .actuators
        .iter()
        .map(|a| 1.0 / count.get(a.model_input).copied().unwrap_or(1).max(1) as f64)
        .collect()
}

fn estimator<NX, const NU: usize, const NY: usize>(
    config: &RobotConfig,
    ad: &DMatrix<f64>,
    b_act: OMatrix<f64, NX, Const<NU>>,
) -> Result<Kalman<NX, Const<NU>, Const<NY>>, BuildError>
where
    NX: SquareDim,
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    let model = ad.nrows();
    let offset = config.estimator.reading_offset.as_ref();
    let nx = model + usize::from(offset.is_some());
    let n = NX::from_usize(nx);
    // The offset is a constant: identity beyond the model's block.
    let a = OMatrix::<f64, NX, NX>::from_fn_generic(n, n, |i, j| {
        if i < model && j < model {
            ad[(i, j)]
        } else {
            f64::from(u8::from(i == j))
        }
    });
    let c = OMatrix::<f64, Const<NY>, NX>::from_fn_generic(Const::<NY>, n, |i, j| {
        let sensor = &config.sensors[i];
        let reads = if j < model {
            sensor.state == Some(j)
        } else {
            offset.is_some_and(|o| o.sensor == sensor.name)
        };
        f64::from(u8::from(reads))
    });
    let noise = config.estimator.process_noise_diag.get_ref();
    let offset_noise = offset.and_then(|o| o.process_noise).unwrap_or(0.0);
    let q = OMatrix::<f64, NX, NX>::from_fn_generic(n, n, |i, j| match (i == j, i < model) {
        (false, _) => 0.0,
        (true, true) => noise[i],
        (true, false) => offset_noise,
    });
    let r =
        OMatrix::<f64, Const<NY>, Const<NY>>::from_fn_generic(Const::<NY>, Const::<NY>, |i, j| {
            if i == j {
                config.sensors[i].noise_variance
            } else {
                0.0
            }
        });
    let x0 = OVector::<f64, NX>::zeros_generic(n, U1);
    let kalman = if config.estimator.steady_state {
        Kalman::steady_state(a, b_act, c, q, r, x0)
    } else {
        let prior = offset.map_or(0.0, |o| o.prior_variance);
        let p0 = OMatrix::<f64, NX, NX>::from_fn_generic(n, n, |i, j| match (i == j, i < model) {
            (false, _) => 0.0,
            (true, true) => 1e-4,
            (true, false) => prior,
        });
        Kalman::new(a, b_act, c, q, r, x0, p0)
    }
    .map_err(BuildError::Kalman)?;
    Ok(match config.estimator.gate_chi2 {
        Some(threshold) => kalman.with_gate(Gate::PerChannel(threshold)),
        None => kalman,
    })
}

fn actuator_map(config: &RobotConfig, i: usize) -> ActuatorMap {
    let a = &config.actuators[i];
    let base = match a.kind {
        ActuatorKind::Current | ActuatorKind::Pwm | ActuatorKind::Torque => ActuatorMap {
            scale: a.scale,
            ..ActuatorMap::IDENTITY
        },
    };
    let base = if *a.direction.get_ref() < 0 {
        base.reversed()
    } else {
        base
    };
    if a.deadband_compensation > 0.0 {
        base.with_deadband_compensation(a.deadband_compensation)
    } else {
        base
    }
}

/// The safety limits a config declares.
pub fn safety_limits<const NY: usize, const NU: usize>(
    config: &RobotConfig,
) -> SafetyLimits<NY, NU> {
    let tilt = match (&config.safety.tilt_channel, config.safety.tilt_limit) {
        (Some(name), Some(limit)) => config
            .sensors
            .iter()
            .position(|s| &s.name == name)
            .map(|i| (i, limit)),
        _ => None,
    };
    SafetyLimits {
        command: core::array::from_fn(|i| {
            let l = config.actuators.get(i).map_or(0.0, |a| a.limit.abs());
            Window { min: -l, max: l }
        }),
        rate: core::array::from_fn(|i| {
            config
                .actuators
                .get(i)
                .and_then(|a| a.rate_limit)
                .unwrap_or(f64::INFINITY)
        }),
        sensor: core::array::from_fn(|i| match config.sensors.get(i).and_then(|s| s.window) {
            Some([min, max]) => Window { min, max },
            None => Window::UNBOUNDED,
        }),
        tilt,
        max_stale_cycles: core::array::from_fn(|i| {
            config
                .sensors
                .get(i)
                .and_then(|s| s.max_stale_cycles)
                .unwrap_or(u32::MAX)
        }),
    }
}
