//! The loop runner: read → control → write, at a fixed rate against a monotonic clock or in
//! lockstep with a simulation, with every cycle's timing measured and logged.
//!
//! It never skips a cycle silently: a cycle that finishes after its deadline is an overrun; if
//! the loop falls more than a whole period behind, the missed deadlines are counted as skipped
//! and the schedule re-anchors (running them back to back would only make things worse).

pub mod cycle;
pub mod loop_controller;
pub mod pacer;
pub mod realtime;
pub mod run;
pub mod stats;

pub use cycle::{cycle_record, run_cycle, CycleError, CycleTiming};
pub use loop_controller::{CycleOutput, LoopController};
pub use pacer::{Pace, Pacer};
pub use realtime::{RealtimeOptions, RealtimeReport};
pub use run::{run_loop, RunError, RunOptions, RunOutcome, SolverTally};
pub use stats::{Percentiles, TimingStats};
