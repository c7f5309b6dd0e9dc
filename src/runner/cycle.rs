//! One control cycle, the same wherever it runs: read the sensors, decide the command, write
//! it, and describe the cycle for the log. In one process the decision is the controller's
//! (estimate, regulate, its own safety layer); in the hardware node of a two-process run it is
//! the safety layer's screening of the command a remote controller sent for this cycle.

use super::loop_controller::CycleOutput;
use crate::log::record::fill;
use crate::log::CycleRecord;
use upright_core::{CommandFrame, Hardware, SensorFrame};

/// Why a cycle failed; the safe command was written first when the hardware took it.
#[derive(Debug)]
pub enum CycleError<H, D> {
    /// The hardware failed to read or write.
    Hardware(H),
    /// The decision failed (a controller fault, a transport failure).
    Decide(D),
}

/// Reads `sensors` from `hardware`, lets `decide` turn them into a command, and writes it.
pub fn run_cycle<H, D, const NY: usize, const NU: usize>(
    hardware: &mut H,
    sensors: &mut SensorFrame<NY>,
    decide: impl FnOnce(&SensorFrame<NY>) -> Result<CycleOutput<NU>, D>,
) -> Result<CycleOutput<NU>, CycleError<H::Error, D>>
where
    H: Hardware<NY, NU>,
{
    if let Err(e) = hardware.read(sensors) {
        let _ = hardware.write(&CommandFrame::SAFE);
        return Err(CycleError::Hardware(e));
    }
    let out = match decide(sensors) {
        Ok(out) => out,
        Err(e) => {
            let _ = hardware.write(&CommandFrame::SAFE);
            return Err(CycleError::Decide(e));
        }
    };
    if let Err(e) = hardware.write(&out.command) {
        let _ = hardware.write(&CommandFrame::SAFE);
        return Err(CycleError::Hardware(e));
    }
    Ok(out)
}

/// How a cycle went in time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CycleTiming {
    /// Measured period since the previous cycle, ns.
    pub period_ns: u64,
    /// Time from the cycle's start to its command written, ns.
    pub compute_ns: u64,
    /// Whether the cycle finished after its deadline.
    pub overrun: bool,
}

/// The log's record of cycle `cycle`.
pub fn cycle_record<const NY: usize, const NU: usize>(
    cycle: u64,
    sensors: &SensorFrame<NY>,
    out: &CycleOutput<NU>,
    timing: CycleTiming,
) -> CycleRecord {
    let mut r = CycleRecord {
        cycle,
        t_ns: sensors.stamp_ns,
        enabled: out.command.enable,
        period_ns: timing.period_ns,
        compute_ns: timing.compute_ns,
        overrun: timing.overrun,
        trip: out.trip,
        rejected: out.rejected,
        readmitted: out.readmitted,
        solver: out.solver,
        estimate: out.estimate,
        ..Default::default()
    };
    fill(&mut r.sensors, &sensors.values);
    fill(&mut r.fresh, &sensors.fresh);
    fill(&mut r.requested, &out.requested);
    fill(&mut r.applied, &out.command.values);
    r
}
