//! The simulated Bbot a config describes, and its linear model.

use crate::config::RobotConfig;
use nalgebra::DMatrix;
use upright_sim::effects::{ComOffset, Deadband, Effect};
use upright_sim::{
    bbot_linear_model, Bbot, BbotConfig, BbotPlanarState, Lockstep, Plant, SimError,
};

/// Builds the simulated Bbot at the config's loop rate and returns it with its continuous
/// linearization about upright `(A, B)`, model state `[θ, ψ, θ̇, ψ̇, V]`, input common-mode PWM.
/// Gives up with [`SimError::Stopped`] when the process is asked to stop while it settles
/// ([`super::setup_stop`]).
pub fn bbot_sim(config: &RobotConfig) -> Result<(Bbot, DMatrix<f64>, DMatrix<f64>), SimError> {
    let mut sim = BbotConfig {
        control_hz: *config.loop_.rate_hz.get_ref(),
        seed: config.sim.seed,
        initial_pitch: config.sim.initial_pitch,
        ..BbotConfig::default()
    };
    // A disturbance unknown to the controller (the model below is the nominal robot's).
    sim.com_offset = config
        .sim
        .com_offset
        .map(|[x, y, z]| Effect::undeclared(ComOffset { x, y, z }));
    if let Some(width) = config.sim.undeclared_deadband {
        for input in &mut sim.inputs {
            input.deadband = Some(Effect::undeclared(Deadband { width }));
        }
    }
    let mut bot = Bbot::bbot_until(&sim, &super::setup_stop::setup_stopped)?;
    let model = match sim.com_offset {
        // The offset is a disturbance the controller does not know: design on the robot as
        // described (linearizing the shifted body about upright, where it is not at rest,
        // would also fold part of its gravity torque into a wrong A).
        Some(_) => {
            let nominal = BbotConfig {
                com_offset: None,
                ..sim.clone()
            };
            bbot_linear_model(
                Bbot::bbot_until(&nominal, &super::setup_stop::setup_stopped)?.plant_mut(),
            )
        }
        None => bbot_linear_model(bot.plant_mut()),
    };
    // Linearizing leaves the plant upright at rest; start the run from the configured tilt.
    bot.plant_mut().set_planar_state(&BbotPlanarState {
        pitch: sim.initial_pitch,
        ..BbotPlanarState::default()
    });
    Ok((bot, model.a, model.b))
}

/// The effects that were on in a sim run (any robot's), as JSON for the log (identification
/// ground truth).
pub fn effects_json<P: Plant<NY, NU>, const NY: usize, const NU: usize>(
    bot: &Lockstep<P, NY, NU>,
) -> String {
    super::effects_log::records_json(bot.records())
}
