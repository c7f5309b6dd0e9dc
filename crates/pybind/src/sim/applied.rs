//! What reached the motors of the built-in robots: the command after the input effects
//! (delay, saturation, deadband, backlash, lag) and the drive's own limit.
//!
//! The lockstep loop of `upright-sim` passes each command through one `InputChain` per actuator
//! and does not keep the result; a second chain built from the same effects, fed the same
//! commands, holds the same state and gives the same values (the chains are deterministic).

use upright_sim::{InputChain, InputEffects, SimError};

/// The shadow input chains of a built-in robot and its drives' limit.
pub(crate) struct Applied {
    chains: Vec<InputChain>,
    /// Largest |command| the drive accepts (Bbot: 100 % PWM; Doggo: the ODrive current limit).
    limit: f64,
    last: Vec<f64>,
}

impl Applied {
    /// Chains for `effects` at the control period `dt`, the drive limiting to `limit`.
    pub(crate) fn new(effects: &[InputEffects], dt: f64, limit: f64) -> Result<Self, SimError> {
        let chains = effects
            .iter()
            .map(|e| InputChain::new(e, dt))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            last: vec![0.0; chains.len()],
            chains,
            limit,
        })
    }

    /// Feeds one period's command (as the lockstep loop does: zero when disabled).
    pub(crate) fn apply(&mut self, command: &[f64], enable: bool) {
        for ((chain, out), &u) in self.chains.iter_mut().zip(&mut self.last).zip(command) {
            let applied = chain.apply(if enable { u } else { 0.0 });
            *out = if enable {
                applied.clamp(-self.limit, self.limit)
            } else {
                0.0
            };
        }
    }

    /// The drives' limit.
    pub(crate) fn limit(&self) -> f64 {
        self.limit
    }

    /// The commands of the last period, as the motors received them.
    pub(crate) fn last(&self) -> &[f64] {
        &self.last
    }
}
