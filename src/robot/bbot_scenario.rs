//! The simulated Bbot with its scenario: the configured push at its cycle, the pitch statistics
//! of every cycle, and a cycle counter others may watch (the progress bar). The same wrapper
//! runs in one process and in the hardware node, so both see the same push at the same cycle.

use super::balance_stats::BalanceStats;
use crate::config::RobotConfig;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_sim::Bbot;

/// The Bbot sim behind [`Hardware`], pushing and measuring as the config's scenario says.
pub struct BbotScenario {
    bot: Bbot,
    push_cycle: Option<u64>,
    push: f64,
    tail_start: u64,
    reads: u64,
    writes: Arc<AtomicU64>,
    stats: BalanceStats,
}

impl BbotScenario {
    /// Wraps `bot` for a run of `cycles` cycles of `config`.
    pub fn new(bot: Bbot, config: &RobotConfig, cycles: u64) -> Self {
        let rate = *config.loop_.rate_hz.get_ref();
        Self {
            bot,
            push_cycle: config.sim.push_at_s.map(|t| (t * rate).round() as u64),
            push: config.sim.push_impulse.unwrap_or(0.0),
            tail_start: cycles.saturating_sub(rate as u64),
            reads: 0,
            writes: Arc::new(AtomicU64::new(0)),
            stats: BalanceStats::default(),
        }
    }

    /// The simulation.
    pub fn bot(&self) -> &Bbot {
        &self.bot
    }

    /// Commands written so far, shared (for a progress display).
    pub fn counter(&self) -> Arc<AtomicU64> {
        self.writes.clone()
    }

    /// The pitch statistics so far.
    pub fn stats(&self) -> BalanceStats {
        self.stats
    }
}

impl Hardware<5, 2> for BbotScenario {
    type Error = <Bbot as Hardware<5, 2>>::Error;

    fn read(&mut self, sensors: &mut SensorFrame<5>) -> Result<(), Self::Error> {
        self.bot.read(sensors)?;
        let pitch = sensors.values[0];
        self.stats
            .add(self.reads, pitch, self.push_cycle, self.tail_start);
        self.reads += 1;
        Ok(())
    }

    fn write(&mut self, command: &CommandFrame<2>) -> Result<(), Self::Error> {
        self.bot.write(command)?;
        let cycle = self.writes.fetch_add(1, Ordering::Relaxed);
        if self.push_cycle == Some(cycle) {
            self.bot.plant_mut().push(self.push);
        }
        Ok(())
    }
}

impl super::watched::RunWatch for BbotScenario {
    fn counter(&self) -> Arc<AtomicU64> {
        BbotScenario::counter(self)
    }

    fn stats(&self) -> BalanceStats {
        BbotScenario::stats(self)
    }
}
