//! An emulated bus of XM430-W210 servos (and bus IMUs, see [`EmulatedImu`]), as pure logic:
//! instruction packets (bytes or decoded) go in, and out come the status packets each addressed
//! device would send, in bus order, with the Return Delay Time it would wait first. Timing is
//! applied by whoever serves the bytes (a pseudo-terminal server, a test). It never panics on
//! any input. A [`BusHook`] (a physics simulation) can run after every packet, and replies can
//! be dropped on demand ([`EmulatedBus::drop_replies`]) to test how a host copes with a lost
//! status packet.

mod bus_device;
mod imu;
mod servo;

use core::time::Duration;

pub use super::present_state::PresentState;
pub use imu::{EmulatedImu, IMU_FIRMWARE};
pub use servo::{
    DriveCommand, EmulatedServo, DEFAULT_INPUT_VOLTAGE, DEFAULT_TEMPERATURE, EMULATED_FIRMWARE,
};

use super::control_table::address;
use super::decoder::{DecoderStats, StreamDecoder};
use super::error::{Error, StatusError};
use super::fast_read::{reply_len, FastReadBlock, FastReplyWriter};
use super::instruction::{FactoryResetScope, Instruction, InstructionPacket, ReadTarget};
use super::line_idle::{baud_of_code, DEFAULT_BAUD};
use super::packet::{Frame, BROADCAST_ID, MAX_PACKET_LEN, STATUS_INSTRUCTION};
use super::status::Status;
use bus_device::DeviceMut;

/// Bytes one servo puts on the bus.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reply {
    /// The servo.
    pub id: u8,
    /// Its Return Delay Time, waited before these bytes.
    pub delay: Duration,
    /// The bytes: a status packet, or for Fast Sync/Bulk Read this servo's part of the combined
    /// packet (the first part carries the header).
    pub bytes: Vec<u8>,
}

/// A simulation of the motors behind the servos, for [`EmulatedBus::step_plant`].
pub trait ServoPlant {
    /// Advances servo `id` by `dt` under `command`, and returns what its sensors now read.
    fn step(&mut self, id: u8, command: &DriveCommand, dt: Duration) -> PresentState;
}

/// Something run in step with the host's packets (a physics simulation behind the devices):
/// told of every instruction packet right after the bus executed it, before the next one, with
/// the bus to read goals from and feed present values to.
pub trait BusHook {
    /// `packet` was just executed on `bus`.
    fn after_packet(&mut self, bus: &mut EmulatedBus, packet: &InstructionPacket<'_>);

    /// Bytes arrived and the buffered packets are about to be executed: the moment to bring
    /// the devices' present values up to date from a simulation stepped elsewhere (a body IMU
    /// beside other drives), so the replies carry them. Does nothing unless overridden.
    fn before_packets(&mut self, _bus: &mut EmulatedBus) {}

    /// Whether the hook keeps the bus's time itself ([`EmulatedBus::advance`] by its
    /// simulation's step, in lockstep with the client), so a server must not also let wall-clock
    /// time pass on it. A simulation stepped by the client's commands lives in sim time: judged
    /// by the wall clock, a client descheduled on a loaded machine would trip the servos' bus
    /// watchdogs although, in sim time, it never missed a period.
    fn keeps_time(&self) -> bool {
        false
    }
}

/// No hook.
impl BusHook for () {
    fn after_packet(&mut self, _bus: &mut EmulatedBus, _packet: &InstructionPacket<'_>) {}
}

/// Several emulated servos (and IMUs) on one bus.
#[derive(Debug, Clone, Default)]
pub struct EmulatedBus {
    devices: Devices,
    decoder: StreamDecoder,
    /// Instruction packets still to lose their replies.
    drop_pending: u32,
    /// Instruction packets whose replies were lost so far.
    dropped: u64,
}

impl EmulatedBus {
    /// An empty bus.
    pub fn new() -> Self {
        Self::default()
    }

    /// A bus with one factory-default servo per ID.
    pub fn with_ids(ids: &[u8]) -> Self {
        let mut bus = Self::new();
        ids.iter().for_each(|&id| bus.add(EmulatedServo::new(id)));
        bus
    }

    /// Adds a servo.
    pub fn add(&mut self, servo: EmulatedServo) {
        self.devices.list.push(servo);
    }

    /// Adds an IMU (it answers at its own ID, like a servo).
    pub fn add_imu(&mut self, imu: EmulatedImu) {
        self.devices.imus.push(imu);
    }

    /// The servo with `id`.
    pub fn servo(&self, id: u8) -> Option<&EmulatedServo> {
        self.devices.list.iter().find(|servo| servo.id() == id)
    }

    /// The servo with `id`, to feed it values or read its goals.
    pub fn servo_mut(&mut self, id: u8) -> Option<&mut EmulatedServo> {
        self.devices.list.iter_mut().find(|servo| servo.id() == id)
    }

    /// All servos.
    pub fn servos(&self) -> &[EmulatedServo] {
        &self.devices.list
    }

    /// The IMU with `id`.
    pub fn imu(&self, id: u8) -> Option<&EmulatedImu> {
        self.devices.imus.iter().find(|imu| imu.id() == id)
    }

    /// The IMU with `id`, to feed it samples.
    pub fn imu_mut(&mut self, id: u8) -> Option<&mut EmulatedImu> {
        self.devices.imus.iter_mut().find(|imu| imu.id() == id)
    }

    /// Loses the replies to the next `count` instruction packets that would be answered (as
    /// if their status packets were lost on the wire), on top of those still pending.
    pub fn drop_replies(&mut self, count: u32) {
        self.drop_pending = self.drop_pending.saturating_add(count);
    }

    /// How many instruction packets lost their replies so far.
    pub fn dropped_replies(&self) -> u64 {
        self.dropped
    }

    /// Lets time pass on every servo (Realtime Tick, bus watchdog).
    pub fn advance(&mut self, dt: Duration) {
        self.devices
            .list
            .iter_mut()
            .for_each(|servo| servo.advance(dt));
    }

    /// Lets time pass and runs `plant` for every servo: it gets the goals and returns the
    /// present values the servo will report.
    pub fn step_plant(&mut self, plant: &mut impl ServoPlant, dt: Duration) {
        for servo in &mut self.devices.list {
            servo.advance(dt);
            let present = plant.step(servo.id(), &servo.command(), dt);
            servo.set_present(present);
        }
    }

    /// Bytes from the host, in any chunking: every complete instruction packet is executed.
    /// A packet with a bad CRC addressed to a servo gets a CRC Error status, an undecodable
    /// one an Instruction Error status; status packets (other servos) are ignored.
    pub fn receive(&mut self, bytes: &[u8]) -> Vec<Reply> {
        self.receive_with(bytes, &mut ())
    }

    /// [`Self::receive`], with `hook` run after every instruction packet executed.
    pub fn receive_with(&mut self, mut bytes: &[u8], hook: &mut impl BusHook) -> Vec<Reply> {
        let mut replies = Vec::new();
        loop {
            let taken = self.decoder.feed(bytes);
            bytes = bytes.get(taken..).unwrap_or_default();
            self.execute_buffered(&mut replies, hook);
            if bytes.is_empty() {
                return replies;
            }
        }
    }

    /// The line has been quiet for an inter-byte gap ([`line_idle::idle_gap`] of
    /// [`Self::baud`]): the servos drop the packet they were receiving and hunt for a header
    /// again. Complete packets among the bytes before the pause are still executed (a false
    /// start may have swallowed one), and their replies returned.
    ///
    /// [`line_idle::idle_gap`]: super::line_idle::idle_gap
    pub fn line_idle(&mut self) -> Vec<Reply> {
        self.line_idle_with(&mut ())
    }

    /// [`Self::line_idle`], with `hook` run after every instruction packet executed.
    pub fn line_idle_with(&mut self, hook: &mut impl BusHook) -> Vec<Reply> {
        let mut replies = Vec::new();
        self.decoder.line_idle();
        self.execute_buffered(&mut replies, hook);
        replies
    }

    /// Bytes received that are not a complete packet yet.
    pub fn pending_input(&self) -> usize {
        self.decoder.buffered()
    }

    /// What the servos' decoder did with the bytes received: garbage and bad packets dropped.
    pub fn input_stats(&self) -> DecoderStats {
        self.decoder.stats()
    }

    /// The bus' bit rate: the Baud Rate item of its first servo (all servos on a bus share
    /// one), the factory 57,600 bit/s without servos or with a code the servo does not know.
    pub fn baud(&self) -> u32 {
        self.devices
            .list
            .first()
            .and_then(|servo| servo.value_at(address::BAUD_RATE))
            .and_then(|code| u8::try_from(code).ok())
            .and_then(baud_of_code)
            .unwrap_or(DEFAULT_BAUD)
    }

    /// Executes every packet the decoder holds, running `hook` after each instruction packet.
    fn execute_buffered(&mut self, replies: &mut Vec<Reply>, hook: &mut impl BusHook) {
        hook.before_packets(self);
        while let Some(executed) = self.execute_next(replies) {
            if let Some(frame) = executed {
                let frame = frame.as_frame();
                if let Ok(packet) = InstructionPacket::decode(&frame) {
                    hook.after_packet(self, &packet);
                }
            }
        }
    }

    /// Executes one decoded instruction packet.
    pub fn execute(&mut self, packet: &InstructionPacket<'_>) -> Vec<Reply> {
        self.devices.execute(packet)
    }

    /// Executes the next buffered packet, adding its replies (unless they are to be lost).
    /// `None`: more bytes are needed; `Some(None)`: a status packet or a rejected one, nothing
    /// for the hook; `Some(Some(frame))`: the instruction packet executed, for the hook.
    fn execute_next(&mut self, replies: &mut Vec<Reply>) -> Option<Option<OwnedFrame>> {
        let Self {
            devices,
            decoder,
            drop_pending,
            dropped,
        } = self;
        let (answer, executed) = match decoder.poll()? {
            Ok(frame) if frame.instruction == STATUS_INSTRUCTION => (Vec::new(), None),
            Ok(frame) => (devices.execute_frame(&frame), Some(OwnedFrame::of(&frame))),
            Err(rejected) => match (&rejected.error, rejected.id) {
                (Error::CrcMismatch { .. }, Some(id)) => {
                    (devices.refuse(id, StatusError::CrcError), None)
                }
                _ => (Vec::new(), None),
            },
        };
        if !answer.is_empty() && *drop_pending > 0 {
            *drop_pending -= 1;
            *dropped += 1;
        } else {
            replies.extend(answer);
        }
        Some(executed)
    }
}

/// A copy of an executed packet's frame, so the hook can have the bus while it looks at it.
#[derive(Debug, Clone)]
struct OwnedFrame {
    id: u8,
    instruction: u8,
    params: Vec<u8>,
}

impl OwnedFrame {
    fn of(frame: &Frame<'_>) -> Self {
        Self {
            id: frame.id,
            instruction: frame.instruction,
            params: frame.params.to_vec(),
        }
    }

    fn as_frame(&self) -> Frame<'_> {
        Frame {
            id: self.id,
            instruction: self.instruction,
            params: &self.params,
        }
    }
}

/// The devices, apart from the decoder so both can be borrowed at once.
#[derive(Debug, Clone, Default)]
struct Devices {
    list: Vec<EmulatedServo>,
    imus: Vec<EmulatedImu>,
}

impl Devices {
    /// The device with `id` (servos first).
    fn find(&mut self, id: u8) -> Option<DeviceMut<'_>> {
        let Self { list, imus } = self;
        match list.iter_mut().find(|servo| servo.id() == id) {
            Some(servo) => Some(DeviceMut::Servo(servo)),
            None => imus
                .iter_mut()
                .find(|imu| imu.id() == id)
                .map(DeviceMut::Imu),
        }
    }

    /// The `index`-th device: servos, then IMUs.
    fn at(&mut self, index: usize) -> Option<DeviceMut<'_>> {
        let servos = self.list.len();
        match self.list.get_mut(index) {
            Some(servo) => Some(DeviceMut::Servo(servo)),
            None => self
                .imus
                .get_mut(index.wrapping_sub(servos))
                .map(DeviceMut::Imu),
        }
    }

    fn id_at(&self, index: usize) -> Option<u8> {
        match self.list.get(index) {
            Some(servo) => Some(servo.id()),
            None => self
                .imus
                .get(index.wrapping_sub(self.list.len()))
                .map(EmulatedImu::id),
        }
    }

    /// Indices of the devices an ID addresses, in bus (ID) order.
    fn addressed(&self, id: u8) -> Vec<usize> {
        let mut indices: Vec<usize> = (0..self.list.len() + self.imus.len())
            .filter(|&i| {
                self.id_at(i)
                    .is_some_and(|device| id == BROADCAST_ID || device == id)
            })
            .collect();
        indices.sort_by_key(|&i| self.id_at(i));
        indices
    }

    fn execute_frame(&mut self, frame: &Frame<'_>) -> Vec<Reply> {
        if frame.instruction == STATUS_INSTRUCTION {
            return Vec::new();
        }
        match InstructionPacket::decode(frame) {
            Ok(packet) => self.execute(&packet),
            Err(_) => self.refuse(frame.id, StatusError::InstructionError),
        }
    }

    /// The error status a unicast packet gets when it cannot be executed at all.
    fn refuse(&mut self, id: u8, error: StatusError) -> Vec<Reply> {
        if id == BROADCAST_ID {
            return Vec::new();
        }
        self.find(id)
            .filter(|device| device.status_return_level() >= 2)
            .and_then(|device| status_reply(&device, Err(error)))
            .into_iter()
            .collect()
    }

    fn execute(&mut self, packet: &InstructionPacket<'_>) -> Vec<Reply> {
        self.note_instruction(packet);
        let instruction = &packet.instruction;
        if let Some(writes) = multi_writes(instruction) {
            for (id, address, data) in writes {
                if let Some(mut device) = self.find(id) {
                    // No reply: a failed write is silently dropped, as on the bus.
                    let _ = device.write(address, data);
                }
            }
            return Vec::new();
        }
        match instruction.read_targets() {
            Some(targets) if instruction.has_combined_reply() => self.fast_read(targets),
            Some(targets) => self.separate_reads(targets),
            None => self.single(packet),
        }
    }

    /// Restarts the watchdog of every servo the packet addresses: those listed in a
    /// multi-servo instruction, else those the header ID addresses.
    fn note_instruction(&mut self, packet: &InstructionPacket<'_>) {
        let instruction = &packet.instruction;
        let listed: Vec<u8> = if let Some(writes) = multi_writes(instruction) {
            writes.iter().map(|&(id, _, _)| id).collect()
        } else if let Some(targets) = instruction.read_targets() {
            targets.map(|target| target.id).collect()
        } else {
            self.addressed(packet.id)
                .iter()
                .filter_map(|&i| self.id_at(i))
                .collect()
        };
        for id in listed {
            if let Some(mut device) = self.find(id) {
                device.note_instruction();
            }
        }
    }

    /// Instructions addressed by the header ID (unicast or broadcast).
    fn single(&mut self, packet: &InstructionPacket<'_>) -> Vec<Reply> {
        let broadcast = packet.id == BROADCAST_ID;
        let mut replies = Vec::new();
        for index in self.addressed(packet.id) {
            let Some(mut device) = self.at(index) else {
                continue;
            };
            let reply = device.run_single(&packet.instruction, broadcast);
            let answers = matches!(packet.instruction, Instruction::Ping)
                || (!broadcast && may_answer(device.status_return_level(), &packet.instruction));
            if let (true, Some(outcome)) = (answers, reply) {
                replies.extend(status_reply(&device, outcome.as_deref().map_err(|e| *e)));
            }
        }
        replies
    }

    /// Sync Read and Bulk Read: one status per listed device, in list order.
    fn separate_reads(&mut self, targets: impl Iterator<Item = ReadTarget>) -> Vec<Reply> {
        let mut replies = Vec::new();
        for target in targets {
            let Some(device) = self.find(target.id) else {
                continue;
            };
            if device.status_return_level() >= 1 {
                let data = device.read(target.address, target.length);
                replies.extend(status_reply(&device, data));
            }
        }
        replies
    }

    /// Fast Sync Read and Fast Bulk Read: the devices chain their blocks into one packet. A
    /// device that is missing (or silent) breaks the chain: the packet stays short, as it
    /// would on the bus, and the host sees a truncated reply.
    fn fast_read(&mut self, targets: impl Iterator<Item = ReadTarget> + Clone) -> Vec<Reply> {
        let lens = targets.clone().map(|target| usize::from(target.length));
        let total = reply_len(lens.clone());
        if total > MAX_PACKET_LEN {
            return Vec::new(); // LEN cannot describe it: no servo would start such a reply
        }
        let mut buf = vec![0u8; total];
        let Ok(mut writer) = FastReplyWriter::new(&mut buf, lens) else {
            return Vec::new();
        };
        let mut replies = Vec::new();
        for target in targets {
            let Some(device) = self.find(target.id) else {
                break;
            };
            if device.status_return_level() < 1 {
                break;
            }
            let zeros = vec![0u8; usize::from(target.length)];
            let (error, data) = match device.read(target.address, target.length) {
                Ok(data) => (None, data),
                // The block keeps its length so that the rest of the reply still parses.
                Err(error) => (Some(error), zeros.as_slice()),
            };
            let block = FastReadBlock {
                id: target.id,
                error: device.error_field(error),
                data,
            };
            // The first device also sends the header.
            let start = if replies.is_empty() { 0 } else { writer.len() };
            let Ok(end) = writer.push(&block) else {
                break;
            };
            replies.push(Reply {
                id: target.id,
                delay: device.return_delay(),
                bytes: writer
                    .as_bytes()
                    .get(start..end)
                    .unwrap_or_default()
                    .to_vec(),
            });
        }
        replies
    }
}

/// The (ID, address, data) writes of a Sync Write or Bulk Write; `None` for other instructions.
fn multi_writes<'a>(instruction: &Instruction<'a>) -> Option<Vec<(u8, u16, &'a [u8])>> {
    match *instruction {
        Instruction::SyncWrite {
            address, records, ..
        } => Some(records.iter().map(|r| (r.id, address, r.data)).collect()),
        Instruction::BulkWrite(records) => {
            Some(records.iter().map(|r| (r.id, r.address, r.data)).collect())
        }
        _ => None,
    }
}

/// Runs an instruction addressed by the header on one servo. `None`: nothing to report (the
/// instruction is refused silently); otherwise the data or error for the status.
fn run_single(
    servo: &mut EmulatedServo,
    instruction: &Instruction<'_>,
    broadcast: bool,
) -> Option<Result<Vec<u8>, StatusError>> {
    let done = |result: Result<(), StatusError>| Some(result.map(|()| Vec::new()));
    match *instruction {
        Instruction::Ping => Some(Ok(servo.ping_reply().to_bytes().to_vec())),
        // Read has no broadcast form.
        Instruction::Read { .. } if broadcast => None,
        Instruction::Read { address, length } => {
            Some(servo.read(address, length).map(<[u8]>::to_vec))
        }
        Instruction::Write { address, data } => done(servo.write(address, data)),
        Instruction::RegWrite { address, data } => done(servo.reg_write(address, data)),
        Instruction::Action => done(servo.action()),
        Instruction::Reboot => {
            servo.reboot();
            done(Ok(()))
        }
        // Refused by firmware v42+: it would reset every ID on the bus to 1.
        Instruction::FactoryReset(FactoryResetScope::All) if broadcast => None,
        Instruction::FactoryReset(scope) => {
            servo.factory_reset(scope);
            done(Ok(()))
        }
        Instruction::ClearMultiTurn => done(servo.clear_multi_turn()),
        Instruction::ControlTableBackup(operation) => done(servo.backup(operation)),
        _ => None,
    }
}

/// Status Return Level: 0 = Ping only, 1 = Ping and reads, 2 = everything.
fn may_answer(level: u8, instruction: &Instruction<'_>) -> bool {
    match instruction {
        Instruction::Ping => true,
        Instruction::Read { .. } => level >= 1,
        _ => level >= 2,
    }
}

/// The status packet a device sends for an outcome.
fn status_reply(device: &DeviceMut<'_>, outcome: Result<&[u8], StatusError>) -> Option<Reply> {
    let (error, params) = match outcome {
        Ok(data) => (None, data),
        Err(error) => (Some(error), &[][..]),
    };
    let status = Status {
        id: device.id(),
        error: device.error_field(error),
        params,
    };
    let mut bytes = vec![0u8; status.encoded_len().ok()?];
    let len = status.encode(&mut bytes).ok()?;
    bytes.truncate(len);
    Some(Reply {
        id: device.id(),
        delay: device.return_delay(),
        bytes,
    })
}
