//! The delayed-measurement filter: a [`Kalman`] with a fixed-lag buffer, rewound to the cycle a
//! late sample was taken in and run forward again.

use super::channel::Channel;
use super::error::DelayError;
use super::losses::LossTracker;
use super::measurement::{Measurement, StepReport};
use super::ring::Ring;
use super::stats::DelayStats;
use crate::dims::SquareDim;
use crate::hardware::SensorFrame;
use crate::kalman::{Kalman, KalmanAlloc, UpdateReport};
use nalgebra::{Const, DefaultAllocator, OMatrix, OVector};

/// A Kalman filter that fuses each sample against the state of the cycle it was taken in.
///
/// `NX` states, `NU` inputs, `NY` channels, and a buffer of the last `L` cycles: a sample taken
/// up to `L - 1` cycles before the one it arrives in is fused exactly; an older one is rejected
/// and counted. After every step the estimate and covariance are the ones the plain filter
/// would have had with every sample that has arrived so far placed at the cycle it was taken
/// in.
#[derive(Clone, Debug, PartialEq)]
pub struct DelayedKalman<NX: SquareDim, const NU: usize, const NY: usize, const L: usize>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    filter: Kalman<NX, Const<NU>, Const<NY>>,
    channels: [Channel; NY],
    ring: Ring<NX, NU, NY, L>,
    /// The current cycle (0 before the first step).
    now: u64,
    /// Per channel, the newest taken cycle fused so far (0: none).
    newest: [u64; NY],
    losses: [LossTracker; NY],
    stats: DelayStats<NY>,
}

impl<NX: SquareDim, const NU: usize, const NY: usize, const L: usize> DelayedKalman<NX, NU, NY, L>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    /// Wraps `filter` (built, gated and started as for on-time use) with the timing of each
    /// of its channels. Every latency must be below `L`.
    pub fn new(
        filter: Kalman<NX, Const<NU>, Const<NY>>,
        channels: [Channel; NY],
    ) -> Result<Self, DelayError> {
        if L == 0 {
            return Err(DelayError::BufferTooShort {
                channel: 0,
                latency: 0,
                capacity: 0,
            });
        }
        for (i, c) in channels.iter().enumerate() {
            c.check(i)?;
            if c.latency as usize >= L {
                return Err(DelayError::BufferTooShort {
                    channel: i,
                    latency: c.latency,
                    capacity: L,
                });
            }
        }
        Ok(Self {
            ring: Ring::new(&filter),
            filter,
            channels,
            now: 0,
            newest: [0; NY],
            losses: [LossTracker::default(); NY],
            stats: DelayStats::default(),
        })
    }

    /// The current estimate (after the last step's update).
    pub fn state(&self) -> &OVector<f64, NX> {
        self.filter.state()
    }

    /// The current covariance.
    pub fn covariance(&self) -> &OMatrix<f64, NX, NX> {
        self.filter.covariance()
    }

    /// The plain filter inside (its gate counters count each update once, replays included).
    pub fn filter(&self) -> &Kalman<NX, Const<NU>, Const<NY>> {
        &self.filter
    }

    /// The current cycle: 0 before the first step, then 1, 2, ...
    pub fn now(&self) -> u64 {
        self.now
    }

    /// Each channel's timing.
    pub fn channels(&self) -> &[Channel; NY] {
        &self.channels
    }

    /// What happened to the samples so far.
    pub fn stats(&self) -> &DelayStats<NY> {
        &self.stats
    }

    /// One cycle: predict with the input applied over the last period, then fuse `arrived`,
    /// the samples that reached the loop since the last step, each against the cycle it was
    /// taken in (at most `now()` after this step begins, i.e. the old `now() + 1`).
    ///
    /// Bad input (a non-finite input or value, an unknown channel, a stamp after the cycle)
    /// is refused before anything changes. A failed update ([`DelayError::Kalman`], a
    /// covariance gone bad) stops the re-propagation where it failed: the estimate is then
    /// not to be trusted, as with the plain filter's failed update (the controller trips).
    pub fn step(
        &mut self,
        input: &OVector<f64, Const<NU>>,
        arrived: &[Measurement],
    ) -> Result<StepReport, DelayError> {
        let now = self.now + 1;
        self.check(input, arrived, now)?;
        self.advance(input, now);
        let mut report = StepReport::default();
        let mut from = now;
        for m in arrived {
            if self.file(m) {
                report.fused += 1;
                from = from.min(m.taken);
            } else {
                report.rejected += 1;
            }
        }
        let (update, replayed) = self.replay(from)?;
        report.update = update;
        report.replayed = replayed;
        Ok(report)
    }

    /// [`Self::step`] for a frame whose fresh channels were each taken their channel's
    /// nominal latency ago (a channel fresh before its latency has elapsed since the start is
    /// too old).
    pub fn step_frame(
        &mut self,
        input: &OVector<f64, Const<NU>>,
        frame: &SensorFrame<NY>,
    ) -> Result<StepReport, DelayError> {
        let now = self.now + 1;
        let mut arrived = [Measurement {
            channel: 0,
            value: 0.0,
            taken: 0,
        }; NY];
        let mut n = 0;
        for (i, c) in self.channels.iter().enumerate() {
            if frame.fresh[i] {
                arrived[n] = Measurement {
                    channel: i,
                    value: frame.values[i],
                    taken: now.saturating_sub(u64::from(c.latency)),
                };
                n += 1;
            }
        }
        self.step(input, &arrived[..n])
    }

    /// Refuses bad input before anything changes.
    fn check(
        &self,
        input: &OVector<f64, Const<NU>>,
        arrived: &[Measurement],
        now: u64,
    ) -> Result<(), DelayError> {
        if let Some(i) = input.iter().position(|u| !u.is_finite()) {
            return Err(DelayError::NonFiniteInput { input: i });
        }
        for m in arrived {
            if m.channel >= NY {
                return Err(DelayError::UnknownChannel {
                    channel: m.channel,
                    channels: NY,
                });
            }
            if !m.value.is_finite() {
                return Err(DelayError::NonFiniteMeasurement {
                    channel: m.channel,
                    taken: m.taken,
                });
            }
            if m.taken > now {
                return Err(DelayError::FromTheFuture {
                    channel: m.channel,
                    taken: m.taken,
                    now,
                });
            }
        }
        Ok(())
    }

    /// Moves to cycle `now`: records last cycle's input, closes the cycle leaving the buffer,
    /// predicts, and saves the prior in a fresh slot.
    fn advance(&mut self, input: &OVector<f64, Const<NU>>, now: u64) {
        if self.now >= 1 {
            self.ring.get_mut(self.now).input.copy_from(input);
        }
        if let Some(leaving) = now.checked_sub(L as u64).filter(|&c| c >= 1) {
            self.close(leaving);
        }
        self.filter.predict(input);
        let slot = self.ring.get_mut(now);
        self.filter.save(&mut slot.prior);
        slot.y.fill(0.0);
        slot.fresh = [false; NY];
        self.now = now;
    }

    /// Cycle `c` leaves the buffer: what it holds can no longer change, so its gaps are losses.
    fn close(&mut self, c: u64) {
        let slot = self.ring.get(c);
        for (i, tracker) in self.losses.iter_mut().enumerate() {
            if slot.fresh[i] {
                self.stats.channels[i].lost += tracker.close(c, self.channels[i].period);
            }
        }
    }

    /// Puts one sample in its cycle's slot; `false` when it is rejected (and counted).
    fn file(&mut self, m: &Measurement) -> bool {
        let stats = &mut self.stats.channels[m.channel];
        if !Ring::<NX, NU, NY, L>::holds(self.now, m.taken) {
            stats.too_old += 1;
            return false;
        }
        let slot = self.ring.get_mut(m.taken);
        if slot.fresh[m.channel] {
            stats.duplicates += 1;
            return false;
        }
        slot.fresh[m.channel] = true;
        slot.y[m.channel] = m.value;
        stats.fused += 1;
        if m.taken < self.now {
            stats.delayed += 1;
        }
        if m.taken < self.newest[m.channel] {
            stats.out_of_order += 1;
        }
        self.newest[m.channel] = self.newest[m.channel].max(m.taken);
        true
    }

    /// Updates cycle `from` and runs forward to `now`, saving each prior on the way; returns
    /// the current cycle's update and the cycles re-propagated.
    fn replay(&mut self, from: u64) -> Result<(UpdateReport, u32), DelayError> {
        let replayed = self.now - from;
        if replayed > 0 {
            self.filter.restore(&self.ring.get(from).prior);
            self.stats.replays += 1;
            self.stats.replayed_cycles += replayed;
        }
        let mut update = self.update(from)?;
        for c in from + 1..=self.now {
            self.filter.predict(&self.ring.get(c - 1).input);
            self.filter.save(&mut self.ring.get_mut(c).prior);
            update = self.update(c)?;
        }
        // `replayed` < L, which the ring's array already holds in memory.
        Ok((update, replayed as u32))
    }

    /// The plain filter's update with cycle `c`'s samples.
    fn update(&mut self, c: u64) -> Result<UpdateReport, DelayError> {
        let slot = self.ring.get(c);
        Ok(self.filter.update(&slot.y, &slot.fresh)?)
    }
}
