//! The batch a balancing controller runs every cycle: for each axis, read the encoder position
//! and velocity and write the motor command. Doggo's 4 axes make it 12 requests.

use super::batch::{Batch, BatchSlot};
use super::endpoints::EndpointTable;
use super::error::OdriveError;
use super::firmware::{AxisSignal, FirmwareVersion};
use super::value::Value;

/// Encoder readings of one axis, in the firmware's units ([`FirmwareVersion::position_unit`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AxisReading {
    /// `encoder.pos_estimate`.
    pub position: f32,
    /// `encoder.vel_estimate`.
    pub velocity: f32,
}

/// Slots of one axis in the batch.
#[derive(Debug, Clone, Copy)]
struct AxisSlots {
    position: BatchSlot,
    velocity: BatchSlot,
    command: BatchSlot,
}

/// Per-axis read position, read velocity, write command, resolved once from the table.
#[derive(Debug, Clone)]
pub struct AxisCycle {
    batch: Batch,
    axes: Vec<AxisSlots>,
}

impl AxisCycle {
    /// The cycle for axes `0..axes` with `firmware`'s names. Commands are acked writes, so a
    /// lost command is detected in the same cycle.
    pub fn new(
        table: &EndpointTable,
        firmware: FirmwareVersion,
        axes: usize,
    ) -> Result<Self, OdriveError> {
        let mut batch = Batch::new();
        let mut slots = Vec::with_capacity(axes);
        for axis in 0..axes {
            let name = |signal| {
                firmware
                    .axis_path(axis, signal)
                    .ok_or_else(|| OdriveError::WrongEndpointKind {
                        // Named as 0.5.x names it: this firmware has no name for it.
                        name: FirmwareVersion::V0_5
                            .axis_path(axis, signal)
                            .unwrap_or_else(|| format!("axis{axis} signal")),
                        actual: "signal this firmware lacks",
                        expected: "property",
                    })
            };
            let position = batch.read(table, &name(AxisSignal::PosEstimate)?)?;
            let velocity = batch.read(table, &name(AxisSignal::VelEstimate)?)?;
            let command_name = name(AxisSignal::TorqueCommand)?;
            let command = batch.write(table, &command_name, Value::Float(0.0))?;
            slots.push(AxisSlots {
                position,
                velocity,
                command,
            });
        }
        Ok(Self { batch, axes: slots })
    }

    /// Number of axes.
    pub fn axes(&self) -> usize {
        self.axes.len()
    }

    /// Sets the command each axis gets next run (torque in N·m on 0.5.x, current in A on 0.4.x,
    /// see [`FirmwareVersion::torque_command`]). Extra entries are an error, missing ones keep
    /// their previous value.
    pub fn set_commands(&mut self, commands: &[f32]) -> Result<(), OdriveError> {
        if commands.len() > self.axes.len() {
            return Err(OdriveError::AxisOutOfRange {
                actual: commands.len() - 1,
                available: self.axes.len(),
            });
        }
        for (slots, &command) in self.axes.iter().zip(commands) {
            self.batch.set_value(slots.command, Value::Float(command))?;
        }
        Ok(())
    }

    /// The readings of `axis` from the last run; `None` before one, or if it failed.
    pub fn reading(&self, axis: usize) -> Option<AxisReading> {
        let slots = self.axes.get(axis)?;
        Some(AxisReading {
            position: self.batch.value(slots.position)?.as_f64() as f32,
            velocity: self.batch.value(slots.velocity)?.as_f64() as f32,
        })
    }

    /// The batch, to run with [`Client::run_pipelined`] or [`Client::run_sequential`].
    ///
    /// [`Client::run_pipelined`]: super::client::Client::run_pipelined
    /// [`Client::run_sequential`]: super::client::Client::run_sequential
    pub fn batch_mut(&mut self) -> &mut Batch {
        &mut self.batch
    }

    /// Requests per run (3 per axis).
    pub fn len(&self) -> usize {
        self.batch.len()
    }

    /// Whether the cycle has no axes.
    pub fn is_empty(&self) -> bool {
        self.batch.is_empty()
    }
}
