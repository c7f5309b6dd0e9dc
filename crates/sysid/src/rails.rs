//! Output saturation: the measured output clipped at a rail (a gyro's range, an ADC's full
//! scale, a tank that overflows). Samples at the rail say only "at least this much", so they
//! are left out of every fit, and the model's simulated output is clipped at the rail before
//! it is compared with the measurement.

use serde::Serialize;

/// Fewest samples at a rail for it to be one.
const MIN_AT_RAIL: usize = 5;
/// Least share of the samples at a rail.
const MIN_RAIL_SHARE: f64 = 0.005;
/// Band below (above) the rail, as a share of the output's range, whose count a rail must
/// exceed twice: a clipped signal piles up at the rail, a quantized or bounded one does not
/// (a quantized sine's top level holds fewer samples than the two below it).
const NEIGHBOUR_BAND: f64 = 0.02;

/// Share of tied samples (equal to another) strictly between the extremes below which the
/// output counts as continuous.
const MAX_TIE_SHARE: f64 = 0.05;

/// Share of the samples strictly between `lo` and `hi` whose value another sample repeats.
fn tie_share(y: &[f64], lo: f64, hi: f64) -> f64 {
    let mut inside: Vec<f64> = y.iter().copied().filter(|v| *v > lo && *v < hi).collect();
    if inside.len() < 2 {
        return 0.0;
    }
    inside.sort_by(f64::total_cmp);
    let tied = (0..inside.len())
        .filter(|&i| (i > 0 && inside[i - 1] == inside[i]) || inside.get(i + 1) == Some(&inside[i]))
        .count();
    tied as f64 / inside.len() as f64
}

/// The rails of an output; either may be absent.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Rails {
    /// Lower rail.
    pub low: Option<f64>,
    /// Upper rail.
    pub high: Option<f64>,
    /// Samples exactly at the lower rail, where the data were searched.
    pub at_low: usize,
    /// Samples exactly at the upper rail.
    pub at_high: usize,
}

impl Rails {
    /// The rails of `y`: an extreme value that many samples share exactly (for a quantized
    /// output, more than lie just inside it). None when neither extreme is a rail.
    pub fn find(y: &[f64]) -> Option<Self> {
        let (lo, hi) = y
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(*v), b.max(*v))
            });
        let range = hi - lo;
        if range.is_nan() || range <= 0.0 {
            return None;
        }
        // The band reaches at least one and a half steps of a quantized output, whose extreme
        // level would otherwise have no neighbour inside it.
        let gap = |extreme: f64| {
            y.iter()
                .map(|v| (v - extreme).abs())
                .filter(|d| *d > 0.0)
                .fold(f64::INFINITY, f64::min)
        };
        let band_high = (NEIGHBOUR_BAND * range).max(1.5 * gap(hi));
        let band_low = (NEIGHBOUR_BAND * range).max(1.5 * gap(lo));
        // A continuous measurement has no ties: then any pile-up at an extreme is a rail. A
        // quantized one ties everywhere: then the rail must also out-count its neighbours.
        let continuous = tie_share(y, lo, hi) < MAX_TIE_SHARE;
        let is_rail = |rail: f64, inside: &dyn Fn(f64) -> bool| {
            let at = y.iter().filter(|v| **v == rail).count();
            let near = y.iter().filter(|v| inside(**v)).count();
            let rail = at >= MIN_AT_RAIL
                && at as f64 >= MIN_RAIL_SHARE * y.len() as f64
                && (continuous || at > 2 * near);
            (rail, at)
        };
        let (high, at_high) = is_rail(hi, &|v| v < hi && v >= hi - band_high);
        let (low, at_low) = is_rail(lo, &|v| v > lo && v <= lo + band_low);
        let rails = Rails {
            high: high.then_some(hi),
            low: low.then_some(lo),
            at_high: if high { at_high } else { 0 },
            at_low: if low { at_low } else { 0 },
        };
        (rails.high.is_some() || rails.low.is_some()).then_some(rails)
    }

    /// Whether a measured sample sits at a rail.
    pub fn at_rail(&self, v: f64) -> bool {
        self.high.is_some_and(|h| v >= h) || self.low.is_some_and(|l| v <= l)
    }

    /// A simulated output as the sensor would report it.
    pub fn clip(&self, v: f64) -> f64 {
        let v = self.high.map_or(v, |h| v.min(h));
        self.low.map_or(v, |l| v.max(l))
    }

    /// Number of rails (each is a parameter read from the data).
    pub fn count(&self) -> usize {
        usize::from(self.low.is_some()) + usize::from(self.high.is_some())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clipped_sine_has_its_rail_a_quantized_one_has_none() {
        let sine: Vec<f64> = (0..1000).map(|k| 2.0 * (k as f64 * 0.05).sin()).collect();
        let clipped: Vec<f64> = sine.iter().map(|v| v.min(1.5)).collect();
        let rails = Rails::find(&clipped).expect("rail");
        assert_eq!(rails.high, Some(1.5));
        assert_eq!(rails.low, None);
        assert!(rails.at_rail(1.5) && !rails.at_rail(1.4));
        assert_eq!(rails.clip(3.0), 1.5);
        let quantized: Vec<f64> = sine.iter().map(|v| (v * 10.0).round() / 10.0).collect();
        assert_eq!(Rails::find(&quantized), None);
    }
}
