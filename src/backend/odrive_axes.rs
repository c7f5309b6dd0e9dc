//! What every ODrive backend does with one board, whatever the robot: a client with two
//! pipelined batches per cycle (every axis's `pos_estimate` and `vel_estimate`, every axis's
//! command), arming an axis in current/torque control with its state read back, and idling it.

use upright_drivers::odrive::firmware::{
    AXIS_STATE_CLOSED_LOOP_CONTROL, AXIS_STATE_IDLE, CONTROL_MODE_TORQUE_OR_CURRENT,
};
use upright_drivers::odrive::{
    AxisReading, AxisSignal, Batch, BatchSlot, Client, FirmwareVersion, OdriveError, Transport,
    Value,
};

/// One ODrive board: its client, its two batches, and what its encoders count per turn.
pub(crate) struct Board<T: Transport> {
    pub(crate) client: Client<T>,
    /// Every axis's encoder position and velocity.
    pub(crate) reads: Batch,
    /// Per axis: the slots of its position and velocity.
    pub(crate) read_slots: Vec<(BatchSlot, BatchSlot)>,
    /// Every axis's command.
    pub(crate) writes: Batch,
    /// Per axis: the slot of its command.
    pub(crate) write_slots: Vec<BatchSlot>,
    /// Per axis: encoder units per turn (1 on 0.5.x, `cpr` on 0.4.x).
    pub(crate) units_per_turn: Vec<f64>,
    /// Per axis: the command sent next.
    pub(crate) commands: Vec<f32>,
    /// Whether the last read batch was answered completely.
    pub(crate) fresh: bool,
}

impl<T: Transport> Board<T> {
    /// The readings of `axis` from the last read batch.
    pub(crate) fn reading(&self, axis: usize) -> Option<AxisReading> {
        let &(position, velocity) = self.read_slots.get(axis)?;
        Some(AxisReading {
            position: self.reads.value(position)?.as_f64() as f32,
            velocity: self.reads.value(velocity)?.as_f64() as f32,
        })
    }

    /// Runs the read batch.
    pub(crate) fn run_reads(&mut self) -> Result<(), OdriveError> {
        self.client.run_pipelined(&mut self.reads)
    }

    /// Runs the write batch with the commands held.
    pub(crate) fn run_writes(&mut self) -> Result<(), OdriveError> {
        for (&slot, &command) in self.write_slots.iter().zip(&self.commands) {
            self.writes.set_value(slot, Value::Float(command))?;
        }
        self.client.run_pipelined(&mut self.writes)
    }
}

/// The read batch (position, velocity per axis) and the write batch (command per axis).
pub(crate) type CycleBatches = (Batch, Vec<(BatchSlot, BatchSlot)>, Batch, Vec<BatchSlot>);

/// Both batches of a board with `axes` axes, names from `firmware`.
pub(crate) fn cycle_batches(
    table: &upright_drivers::odrive::EndpointTable,
    firmware: FirmwareVersion,
    axes: usize,
) -> Result<CycleBatches, OdriveError> {
    let (mut reads, mut writes) = (Batch::new(), Batch::new());
    let (mut read_slots, mut write_slots) = (Vec::new(), Vec::new());
    for axis in 0..axes {
        let name = |signal| axis_name(firmware, axis, signal);
        let position = reads.read(table, &name(AxisSignal::PosEstimate)?)?;
        let velocity = reads.read(table, &name(AxisSignal::VelEstimate)?)?;
        read_slots.push((position, velocity));
        let command = name(AxisSignal::TorqueCommand)?;
        write_slots.push(writes.write(table, &command, Value::Float(0.0))?);
    }
    Ok((reads, read_slots, writes, write_slots))
}

/// The endpoint name of `signal` on `axis`, or a typed error where the firmware has none.
pub(crate) fn axis_name(
    firmware: FirmwareVersion,
    axis: usize,
    signal: AxisSignal,
) -> Result<String, OdriveError> {
    firmware
        .axis_path(axis, signal)
        .ok_or(OdriveError::WrongEndpointKind {
            name: format!("axis{axis} {signal}"),
            actual: "signal this firmware lacks",
            expected: "property",
        })
}

/// Why an axis could not be armed.
enum ArmError {
    /// A request failed.
    Wire(OdriveError),
    /// The axis reported this state instead of closed loop.
    NotArmed(u8),
}

impl From<OdriveError> for ArmError {
    fn from(error: OdriveError) -> Self {
        Self::Wire(error)
    }
}

/// Current/torque control mode, command 0, closed loop (checked); returns the encoder units
/// per turn.
fn arm_axis<T: Transport>(
    client: &mut Client<T>,
    firmware: FirmwareVersion,
    axis: usize,
) -> Result<f64, ArmError> {
    let path = |signal| axis_name(firmware, axis, signal);
    let units = match firmware {
        FirmwareVersion::V0_5 => 1.0,
        FirmwareVersion::V0_4 => {
            let name = path(AxisSignal::EncoderCpr)?;
            let cpr = client.read(&name)?.as_f64();
            if !(cpr.is_finite() && cpr > 0.0) {
                return Err(ArmError::Wire(OdriveError::ValueOutOfRange {
                    value: cpr,
                    value_type: upright_drivers::odrive::ValueType::I32,
                }));
            }
            cpr
        }
    };
    let mode = f64::from(CONTROL_MODE_TORQUE_OR_CURRENT);
    client.write_number(&path(AxisSignal::ControlMode)?, mode)?;
    client.write_number(&path(AxisSignal::TorqueCommand)?, 0.0)?;
    let closed_loop = f64::from(AXIS_STATE_CLOSED_LOOP_CONTROL);
    client.write_number(&path(AxisSignal::RequestedState)?, closed_loop)?;
    let state = client.read(&path(AxisSignal::CurrentState)?)?.as_f64() as u8;
    if state != AXIS_STATE_CLOSED_LOOP_CONTROL {
        return Err(ArmError::NotArmed(state));
    }
    Ok(units)
}

/// Zero command on every axis (one batch), then idle on the driven ones.
pub(crate) fn idle_board<T: Transport>(
    board: &mut Board<T>,
    firmware: FirmwareVersion,
    axes: &[usize],
) -> Result<(), OdriveError> {
    board.commands.fill(0.0);
    let zero = board.run_writes();
    let mut first = zero.err();
    for &axis in axes {
        let Some(name) = firmware.axis_path(axis, AxisSignal::RequestedState) else {
            continue;
        };
        if let Err(error) = board.client.write_number(&name, f64::from(AXIS_STATE_IDLE)) {
            first.get_or_insert(error);
        }
    }
    first.map_or(Ok(()), Err)
}

/// The endpoint ids of the requests in `input` (stream bytes a board received, which may hold
/// several requests or part of one): what an emulator's physics watches for commands.
pub(crate) fn requested_endpoints(
    decoder: &mut upright_drivers::odrive::StreamDecoder,
    input: &[u8],
) -> Vec<u16> {
    let mut endpoints = Vec::new();
    decoder.feed(input, |packet| {
        if let Ok(request) = upright_drivers::odrive::packet::Request::decode(packet) {
            endpoints.push(request.endpoint);
        }
    });
    endpoints
}

/// Why a board could not be set up, before the backend names the board in its own error.
pub(crate) enum SetupError {
    /// A request failed during `step`.
    Wire {
        /// What was being done.
        step: String,
        /// The client's error.
        source: OdriveError,
    },
    /// The board runs another firmware family than the file says: what it reported.
    Firmware(String),
    /// Axis `axis` reported state `actual` instead of closed-loop control.
    NotArmed {
        /// The axis.
        axis: usize,
        /// Its state read back.
        actual: u8,
    },
}

/// One axis a backend uses on a board.
pub(crate) struct AxisUse {
    /// The axis.
    pub(crate) axis: usize,
    /// Armed in current/torque control (it drives a motor); else an encoder input only.
    pub(crate) driven: bool,
    /// The setup step named if arming it fails on the wire (e.g. `axis 0 (left_knee)`).
    pub(crate) step: String,
}

/// Connects a board, checks its firmware, builds its cycle batches over `axes` axes, arms the
/// driven axes and reads every used axis's encoder units per turn: the setup every ODrive
/// backend does, so a board's arming errors are mapped once.
pub(crate) fn setup_board<T: Transport>(
    mut client: Client<T>,
    firmware: FirmwareVersion,
    axes: usize,
    used: &[AxisUse],
) -> Result<Board<T>, SetupError> {
    let wire = |step: &str| {
        let step = step.to_owned();
        move |source| SetupError::Wire { step, source }
    };
    client
        .connect()
        .map_err(wire("download of the endpoint JSON"))?;
    if client.firmware() != Some(firmware) {
        return Err(SetupError::Firmware(
            client
                .firmware()
                .map_or_else(|| "unknown".into(), |f| f.to_string()),
        ));
    }
    let table = client.table().map_err(wire("endpoint table"))?;
    let (reads, read_slots, writes, write_slots) =
        cycle_batches(table, firmware, axes).map_err(wire("cycle batches"))?;
    let mut units_per_turn = vec![1.0; axes];
    for a in used {
        let units = if a.driven {
            arm_axis(&mut client, firmware, a.axis).map_err(|e| match e {
                ArmError::Wire(source) => SetupError::Wire {
                    step: a.step.clone(),
                    source,
                },
                ArmError::NotArmed(actual) => SetupError::NotArmed {
                    axis: a.axis,
                    actual,
                },
            })?
        } else {
            encoder_units(&mut client, firmware, a.axis)
                .map_err(wire("reading an encoder's counts per turn"))?
        };
        if let Some(slot) = units_per_turn.get_mut(a.axis) {
            *slot = units;
        }
    }
    Ok(Board {
        client,
        reads,
        read_slots,
        writes,
        write_slots,
        units_per_turn,
        commands: vec![0.0; axes],
        fresh: false,
    })
}

/// Encoder units per turn of an axis that drives nothing: 1 on 0.5.x (turns), `cpr` on 0.4.x.
fn encoder_units<T: Transport>(
    client: &mut Client<T>,
    firmware: FirmwareVersion,
    axis: usize,
) -> Result<f64, OdriveError> {
    match firmware {
        FirmwareVersion::V0_5 => Ok(1.0),
        FirmwareVersion::V0_4 => Ok(client
            .read(&axis_name(firmware, axis, AxisSignal::EncoderCpr)?)?
            .as_f64()),
    }
}
