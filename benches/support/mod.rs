//! What the round-trip benchmarks share: the state they send and the command that answers it,
//! the timing of each state→command exchange after an untimed warm-up, and the percentiles
//! line they print.

#![allow(dead_code)] // each benchmark uses part of this

use std::time::Instant;
use upright::log::record::{MAX_ACTUATORS, MAX_CHANNELS};
use upright::runner::Percentiles;
use upright::transport::{CommandMsg, StateMsg};

/// Exchanges before the timed ones, so connections, caches and page faults have settled.
pub const WARMUP: u64 = 2_000;

/// The state every exchange sends (five fresh channels); its `seq` and `done` are set per
/// exchange.
pub fn state() -> StateMsg {
    StateMsg {
        seq: 0,
        stamp_ns: 0,
        values: [0.0; MAX_CHANNELS],
        fresh: [1; MAX_CHANNELS],
        count: 5,
        done: 0,
        controller_id: 1,
    }
}

/// The echo's command numbered `seq`, from controller 1, enabling.
pub fn command(seq: u64) -> CommandMsg {
    CommandMsg {
        controller_id: 1,
        seq,
        values: [0.0; MAX_ACTUATORS],
        estimate: [0.0; MAX_CHANNELS],
        enable: 1,
        rejected: 0,
        readmitted: 0,
        publisher: [0; 2],
        ..CommandMsg::default()
    }
}

/// Runs `WARMUP + samples` exchanges, the states numbered from 0 and the last marked done:
/// `exchange` sends the state and returns once the command answering it is back. Returns the
/// timed exchanges' durations (ns), the warm-up left out.
pub fn time_exchanges(
    samples: u64,
    mut exchange: impl FnMut(&StateMsg) -> Result<(), String>,
) -> Result<Vec<u64>, String> {
    let mut msg = state();
    let total = WARMUP + samples;
    let mut ns = Vec::with_capacity(usize::try_from(samples).unwrap_or(0));
    for seq in 0..total {
        msg.seq = seq;
        msg.done = u32::from(seq + 1 == total);
        let start = Instant::now();
        exchange(&msg)?;
        if seq >= WARMUP {
            ns.push(u64::try_from(start.elapsed().as_nanos()).unwrap_or(u64::MAX));
        }
    }
    Ok(ns)
}

/// `p50 … µs, p99 … µs, p99.9 … µs, max … µs`.
pub fn percentiles_line(p: &Percentiles) -> String {
    format!(
        "p50 {:.2} µs, p99 {:.2} µs, p99.9 {:.2} µs, max {:.1} µs",
        p.p50, p.p99, p.p999, p.max
    )
}
