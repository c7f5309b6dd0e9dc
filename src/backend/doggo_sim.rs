//! The simulated Doggo a config describes, and its linear model.

use crate::config::RobotConfig;
use nalgebra::DMatrix;
use upright_sim::doggo_model::doggo_discrete_model;
use upright_sim::effects::{Deadband, Effect};
use upright_sim::{Doggo, DoggoConfig, DoggoState, SimError};

/// Builds the simulated Doggo at the config's loop rate (seed, initial body angle and an
/// undeclared deadband from `[sim]`, each actuator's `hold_current` as the drives'
/// feed-forward) and returns it with its linearization about upright (under that hold)
/// sampled over one loop period `(Ad, Bd)` (consistent with the solver, which a continuous
/// linearization is not, see `upright_sim::doggo`): state `[θ1 θ2 φ θ̇1 θ̇2 φ̇]`, inputs the
/// knee and hip torques (N·m), which the config's actuator maps turn into currents. Design on
/// it with [`crate::robot::build_controller_discrete`].
pub fn doggo_sim(config: &RobotConfig) -> Result<(Doggo, DMatrix<f64>, DMatrix<f64>), SimError> {
    let initial = DoggoState {
        phi: config.sim.initial_pitch,
        ..DoggoState::default()
    };
    let mut sim = DoggoConfig {
        control_hz: *config.loop_.rate_hz.get_ref(),
        seed: config.sim.seed,
        initial,
        holding_current: Some(hold_currents(config)),
        ..DoggoConfig::default()
    };
    if let Some(width) = config.sim.undeclared_deadband {
        for input in &mut sim.inputs {
            input.deadband = Some(Effect::undeclared(Deadband { width }));
        }
    }
    let mut bot = Doggo::doggo(&sim)?;
    // Inputs in N·m: one "ampere per N·m" leaves the torque as it is.
    let model = doggo_discrete_model(bot.plant_mut(), 1.0 / sim.control_hz, 1.0);
    // Linearizing leaves the plant upright at rest; start the run from the configured tilt.
    bot.plant_mut().set_state(&initial);
    Ok((bot, model.ad, model.bd))
}

/// The feed-forward current per model input (knee, hip) the actuators' `hold_current` give, in
/// the model's frame (the actuator's direction applied, as its map applies it to commands).
pub fn hold_currents(config: &RobotConfig) -> [f64; 2] {
    std::array::from_fn(|input| {
        config
            .actuators
            .iter()
            .find(|a| a.model_input == input)
            .map_or(0.0, |a| f64::from(*a.direction.get_ref()) * a.hold_current)
    })
}
