//! The Dynamixel bus's time per cycle, from the wire-time model of upright-drivers, against the
//! loop period: a loop faster than its bus cannot run, and the report says what to change.

use super::finding::{Finding, Severity};
use super::CheckInput;
use std::time::Duration;
use upright_drivers::dynamixel::control_table::{address, PRESENT_STATE_LEN};
use upright_drivers::dynamixel::wire_time::{predict_cycle, CycleTime, LinkTiming, Transaction};
use upright_drivers::dynamixel::{
    BulkReadRecord, ImuState, Instruction, InstructionPacket, Records, SyncWriteRecord,
};

/// A Dynamixel bus behind a USB-serial adapter, as the loop uses it every cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct DynamixelBus {
    /// The link: baud, the adapter's latency timer, the servos' Return Delay Time.
    pub link: LinkTiming,
    /// Servos written every cycle (Goal PWM), in actuator order.
    pub driven: Vec<u8>,
    /// Servos read every cycle besides the driven ones that no sensor needs (legs held in
    /// place): reading them once at start is a fix the check may suggest.
    pub read_only: Vec<u8>,
    /// Servos read every cycle as sensors (a torque-off servo used as an encoder): never
    /// suggested away.
    pub encoders: Vec<u8>,
    /// The IMU on the bus, read every cycle.
    pub imu: Option<u8>,
}

impl DynamixelBus {
    /// The bus's predicted time for one cycle: a Sync Write of Goal PWM to the driven servos,
    /// a Fast Sync Read of the present state of every servo, and a Bulk Read of the IMU.
    pub fn cycle(&self) -> Option<CycleTime> {
        let pwm = [0u8; 2];
        let writes: Vec<SyncWriteRecord<'_>> = self
            .driven
            .iter()
            .map(|&id| SyncWriteRecord { id, data: &pwm })
            .collect();
        let read_ids: Vec<u8> = self
            .driven
            .iter()
            .chain(&self.read_only)
            .chain(&self.encoders)
            .copied()
            .collect();
        let mut transactions = Vec::new();
        if !writes.is_empty() {
            let write = InstructionPacket::broadcast(Instruction::SyncWrite {
                address: address::GOAL_PWM,
                length: 2,
                records: Records::new(&writes),
            });
            transactions.push(Transaction::for_packet(&write).ok()?);
        }
        if !read_ids.is_empty() {
            let read = InstructionPacket::broadcast(Instruction::FastSyncRead {
                address: address::PRESENT_PWM,
                length: PRESENT_STATE_LEN,
                ids: &read_ids,
            });
            transactions.push(Transaction::for_packet(&read).ok()?);
        }
        let imu_record;
        if let Some(id) = self.imu {
            imu_record = [BulkReadRecord {
                id,
                address: ImuState::ADDRESS,
                length: ImuState::LEN as u16,
            }];
            let read =
                InstructionPacket::broadcast(Instruction::BulkRead(Records::new(&imu_record)));
            transactions.push(Transaction::for_packet(&read).ok()?);
        }
        Some(predict_cycle(&self.link, &transactions))
    }

    fn with(&self, change: fn(&mut Self)) -> Self {
        let mut other = self.clone();
        change(&mut other);
        other
    }
}

/// The bus findings of `input`: each timed bus against the loop rate, and the buses the model
/// cannot time.
pub fn bus_findings(input: &CheckInput) -> Vec<Finding> {
    let severity = if input.on_hardware {
        Severity::Fail
    } else {
        Severity::Warning
    };
    let mut out: Vec<Finding> = input
        .untimed_buses
        .iter()
        .map(|b| Finding::new(Severity::Ok, "bus", b.clone()))
        .collect();
    if let Some(bus) = &input.dynamixel {
        out.push(dynamixel_finding(bus, input.rate_hz, severity));
    }
    out
}

/// `severity` is what a bus too slow for the loop means for this run: a failure on the
/// hardware, a warning for a run on the simulation.
fn dynamixel_finding(bus: &DynamixelBus, rate_hz: f64, severity: Severity) -> Finding {
    let Some(cycle) = bus.cycle() else {
        return Finding::new(
            Severity::Fail,
            "bus",
            "the bus's cycle cannot be encoded (too many servos for one packet)",
        );
    };
    let text = format!(
        "Dynamixel at {} baud, latency timer {} ms, Return Delay {} µs, {} servos and {}: {} (wire {}, return delays {}, latency timer {}): at most {:.0} Hz",
        bus.link.baud,
        bus.link.latency_timer.as_millis(),
        bus.link.return_delay.as_micros(),
        bus.driven.len() + bus.read_only.len() + bus.encoders.len(),
        if bus.imu.is_some() { "an IMU" } else { "no IMU" },
        ms(cycle.total),
        ms(cycle.wire),
        ms(cycle.return_delays),
        ms(cycle.latency),
        cycle.max_rate_hz()
    );
    if cycle.max_rate_hz() >= rate_hz {
        return Finding::new(
            Severity::Ok,
            "bus",
            format!("{text}, the loop runs at {rate_hz} Hz"),
        );
    }
    Finding::new(
        severity,
        "bus",
        format!("{text}: on this bus the loop cannot run at loop.rate_hz = {rate_hz} Hz, the wire allows at most {:.0} Hz", cycle.max_rate_hz()),
    )
    .with_fix(remedies(bus, rate_hz))
}

/// What each change alone would allow, and the first combination that reaches `rate_hz`.
/// Changes that would change nothing (a baud already that high, no leg servos) are left out.
fn remedies(bus: &DynamixelBus, rate_hz: f64) -> String {
    type Change = fn(&mut DynamixelBus);
    let fastest_baud = 4_000_000;
    let options: Vec<(&str, Change, bool)> = vec![
        (
            "set the adapter's latency timer to 1 ms (echo 1 > /sys/bus/usb-serial/devices/ttyUSB0/latency_timer; backend.latency_timer_ms = 1)",
            |b| b.link.latency_timer = Duration::from_millis(1),
            bus.link.latency_timer > Duration::from_millis(1),
        ),
        (
            "raise the baud rate to 4,000,000 (XM430 Baud Rate item 8 = 6; backend.baud)",
            |b| b.link.baud = 4_000_000,
            bus.link.baud < fastest_baud,
        ),
        (
            "set every servo's Return Delay Time to 0 (item 9; backend.return_delay_us = 0)",
            |b| b.link.return_delay = Duration::ZERO,
            !bus.link.return_delay.is_zero(),
        ),
        (
            "read the servos that are not driven (backend.leg_ids) once at start, not every cycle",
            |b| b.read_only.clear(),
            !bus.read_only.is_empty(),
        ),
    ];
    let mut lines = Vec::new();
    let mut combined = bus.clone();
    let mut reached = None;
    for (what, change, _) in options.into_iter().filter(|o| o.2) {
        let Some(alone) = bus.with(change).cycle() else {
            continue;
        };
        lines.push(format!(
            "{what}: alone, at most {:.0} Hz",
            alone.max_rate_hz()
        ));
        combined = combined.with(change);
        if reached.is_none() && combined.cycle().is_some_and(|c| c.max_rate_hz() >= rate_hz) {
            reached = Some(lines.len());
        }
    }
    let summary = match reached {
        Some(n) => format!("the first {n} of these together reach {rate_hz} Hz"),
        None => format!("even all of these together stay below {rate_hz} Hz: lower loop.rate_hz"),
    };
    format!("{}; {summary}", lines.join("; "))
}

fn ms(d: Duration) -> String {
    format!("{:.2} ms", d.as_secs_f64() * 1e3)
}
