//! A bus master over any [`Transport`]: Ping, Read and Write of items, Sync Write, Sync Read,
//! Fast Sync Read and Bulk Read, and Bbot's control cycle (Sync Write of Goal PWM, then Fast Sync Read
//! of Present PWM, Current, Velocity and Position) for N servos in one call.
//!
//! Every transaction encodes into a fixed buffer, decodes with the crate's [`StreamDecoder`]
//! and hands out data borrowed from it, so nothing is allocated per call. Each wait for a
//! reply has a deadline derived from the link ([`LinkTiming`]: baud rate, Return Delay Time,
//! USB latency timer) and the packet sizes, with the same model as [`wire_time`], plus a
//! margin for the host. A reply that misses it is an [`Error::Timeout`]; nothing is ever
//! retried inside a call: the caller decides whether the cycle is lost. A partial packet (a
//! false start in line noise) is given up when the line stays quiet for the inter-byte gap, so
//! it cannot swallow the reply behind it, and bytes held from before a request are dropped when
//! it is sent. After a failed transaction the next one first drops any late bytes, and a
//! status from another servo than the one awaited is passed over, so a late reply is not
//! mistaken for the answer to a new request. (A late reply of exactly the awaited shape that is
//! still in flight when the input is dropped cannot be told apart: no protocol field identifies
//! the request.)
//!
//! [`wire_time`]: super::wire_time

use std::time::{Duration, Instant};

use super::control_table::{address, ControlItem, TABLE_LEN};
use super::decoder::StreamDecoder;
use super::error::Error;
use super::fast_read::{decode_reply, FastReadBlock};
use super::instruction::{Instruction, InstructionPacket};
use super::line_idle::idle_gap;
use super::packet::{Frame, BROADCAST_ID, STATUS_INSTRUCTION};
use super::present_state::PresentState;
use super::records::{BulkReadRecord, Records, SyncWriteRecord};
use super::status::{PingReply, Status};
use super::transport::Transport;
use super::wire_time::{predict_cycle, LinkTiming, Transaction};

/// Most servos in one multi-servo call (the size of the master's fixed per-call arrays).
pub const MAX_SERVOS: usize = 32;
/// Margin added to every reply deadline by default, for the host's scheduling.
pub const DEFAULT_MARGIN: Duration = Duration::from_millis(2);
/// Bytes of the transmit buffer: the largest Write (the whole control table) with stuffing.
const TX_CAPACITY: usize = 2 * TABLE_LEN + 32;
/// Bytes read from the transport at a time.
const RX_CHUNK: usize = 256;

/// Which servos of the last call set the alert bit (hardware error: read Hardware Error
/// Status). Bit `i` is the `i`-th ID of the call.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct Alerts(u32);

impl Alerts {
    /// Whether any servo raised its alert.
    pub const fn any(self) -> bool {
        self.0 != 0
    }

    /// Whether the `index`-th servo of the call raised its alert.
    pub const fn contains(self, index: usize) -> bool {
        index < MAX_SERVOS && self.0 & (1 << index) != 0
    }

    /// The bitmask (bit `i` = the `i`-th ID of the call).
    pub const fn bits(self) -> u32 {
        self.0
    }

    fn set(&mut self, index: usize, alert: bool) {
        if alert && index < MAX_SERVOS {
            self.0 |= 1 << index;
        }
    }
}

/// How the present state is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StateRead {
    /// Fast Sync Read: one combined reply (X430 firmware v45+).
    Fast,
    /// Sync Read: one status packet per servo.
    Sync,
}

/// A Dynamixel Protocol 2.0 bus master.
pub struct Master<T> {
    transport: T,
    link: LinkTiming,
    margin: Duration,
    status_return_level: u8,
    decoder: StreamDecoder,
    tx: [u8; TX_CAPACITY],
    rx: [u8; RX_CHUNK],
    /// A transaction failed: late bytes may still arrive and must be dropped first.
    dirty: bool,
    alerts: Alerts,
}

impl<T: Transport> Master<T> {
    /// A master on `transport`, whose timing is `link` (set `link.return_delay` to the
    /// largest Return Delay Time on the bus: 500 µs until the servos are set up).
    pub fn new(transport: T, link: LinkTiming) -> Self {
        Self {
            transport,
            link,
            margin: DEFAULT_MARGIN,
            status_return_level: 2,
            decoder: StreamDecoder::new(),
            tx: [0; TX_CAPACITY],
            rx: [0; RX_CHUNK],
            dirty: false,
            alerts: Alerts::default(),
        }
    }

    /// Sets the margin added to every reply deadline (default [`DEFAULT_MARGIN`]).
    pub fn with_margin(mut self, margin: Duration) -> Self {
        self.margin = margin;
        self
    }

    /// Changes the margin added to every reply deadline.
    pub fn set_margin(&mut self, margin: Duration) {
        self.margin = margin;
    }

    /// The link timing the deadlines are derived from.
    pub fn link(&self) -> LinkTiming {
        self.link
    }

    /// Changes the link timing (after changing the baud rate or the Return Delay Time).
    pub fn set_link(&mut self, link: LinkTiming) {
        self.link = link;
    }

    /// The margin added to every reply deadline.
    pub fn margin(&self) -> Duration {
        self.margin
    }

    /// Tells the master the servos' Status Return Level (0 = Ping only, 1 = Ping and reads,
    /// 2 = everything, the default), so it waits only for replies that will come.
    pub fn set_status_return_level(&mut self, level: u8) {
        self.status_return_level = level;
    }

    /// The transport.
    pub fn transport(&self) -> &T {
        &self.transport
    }

    /// The transport, mutably.
    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.transport
    }

    /// Gives the transport back.
    pub fn into_transport(self) -> T {
        self.transport
    }

    /// Alert bits of the last call's replies (bit `i` = its `i`-th ID).
    pub fn alerts(&self) -> Alerts {
        self.alerts
    }

    /// The deadline a packet's replies get when sent now: the predicted bus time of the
    /// transaction plus the margin.
    pub fn reply_deadline(&self, packet: &InstructionPacket<'_>) -> Result<Duration, Error> {
        let transaction = Transaction::for_packet(packet)?;
        Ok(self.deadline_of(&transaction))
    }

    /// How long a read must see nothing before a partial packet is given up: the bus'
    /// inter-byte gap, plus what the host adds between bytes that were back to back on the
    /// wire (the adapter's latency timer, the margin for scheduling).
    fn idle_wait(&self) -> Duration {
        idle_gap(self.link.baud)
            .saturating_add(self.link.latency_timer)
            .saturating_add(self.margin)
    }

    fn deadline_of(&self, transaction: &Transaction) -> Duration {
        let bus = predict_cycle(&self.link, core::slice::from_ref(transaction)).total;
        bus.saturating_add(self.margin)
    }

    /// Ping: the model number and firmware version of servo `id`.
    pub fn ping(&mut self, id: u8) -> Result<PingReply, Error> {
        if id == BROADCAST_ID {
            return Err(Error::InvalidId { id });
        }
        let packet = InstructionPacket::new(id, Instruction::Ping);
        let exchange = self.send(&packet)?;
        self.receive(exchange, |alerts, frame| {
            status_from(frame, id).map(|status| {
                let status = status?;
                alerts.set(0, status.error.alert);
                PingReply::from_status(&status, id)
            })
        })
    }

    /// Read: fills `out` with `out.len()` bytes from `address` of servo `id`.
    pub fn read(&mut self, id: u8, address: u16, out: &mut [u8]) -> Result<(), Error> {
        let length = u16::try_from(out.len()).map_err(|_| Error::PacketTooLong {
            max: usize::from(u16::MAX),
            actual: out.len(),
        })?;
        if id == BROADCAST_ID {
            return Err(Error::InvalidId { id }); // Read has no broadcast form
        }
        let packet = InstructionPacket::new(id, Instruction::Read { address, length });
        let exchange = self.send(&packet)?;
        self.receive(exchange, |alerts, frame| {
            status_from(frame, id).map(|status| {
                let status = status?;
                out.copy_from_slice(status.checked_data(id, out.len())?);
                alerts.set(0, status.error.alert);
                Ok(())
            })
        })
    }

    /// Reads a control table item of servo `id` and returns its raw value.
    pub fn read_item(&mut self, id: u8, item: &ControlItem) -> Result<i64, Error> {
        let mut bytes = [0u8; 4];
        let size = usize::from(item.size);
        let buf = bytes.get_mut(..size).ok_or(Error::Truncated {
            needed: size,
            got: 4,
        })?;
        self.read(id, item.address, buf)?;
        Ok(item.decode(buf))
    }

    /// Write: `data` at `address` of servo `id` (or of every servo, with [`BROADCAST_ID`]: no
    /// reply then). Waits for the status when the Status Return Level says one comes.
    pub fn write(&mut self, id: u8, address: u16, data: &[u8]) -> Result<(), Error> {
        let packet = InstructionPacket::new(id, Instruction::Write { address, data });
        let exchange = self.send(&packet)?;
        if id == BROADCAST_ID || self.status_return_level < 2 {
            return Ok(());
        }
        self.receive(exchange, |alerts, frame| {
            status_from(frame, id).map(|status| {
                let status = status?;
                status.checked_data(id, 0)?;
                alerts.set(0, status.error.alert);
                Ok(())
            })
        })
    }

    /// Writes a control table item of servo `id`, after checking `value` fits the item.
    pub fn write_item(&mut self, id: u8, item: &ControlItem, value: i64) -> Result<(), Error> {
        let mut bytes = [0u8; 4];
        let size = usize::from(item.size);
        let buf = bytes.get_mut(..size).ok_or(Error::Truncated {
            needed: size,
            got: 4,
        })?;
        item.encode(value, buf)?;
        self.write(id, item.address, buf)
    }

    /// Sync Write: each record's data (exactly `length` bytes) at `address` of its servo. No
    /// reply.
    pub fn sync_write(
        &mut self,
        address: u16,
        length: u16,
        records: &[SyncWriteRecord<'_>],
    ) -> Result<(), Error> {
        let packet = InstructionPacket::broadcast(Instruction::SyncWrite {
            address,
            length,
            records: Records::new(records),
        });
        self.send(&packet).map(|_| ())
    }

    /// Sync Read of `length` bytes at `address` from each of `ids`: `on_data(index, id, data)`
    /// is called for each servo, in order, with data borrowed from the receive buffer.
    pub fn sync_read(
        &mut self,
        address: u16,
        length: u16,
        ids: &[u8],
        on_data: impl FnMut(usize, u8, &[u8]) -> Result<(), Error>,
    ) -> Result<(), Error> {
        self.sync_read_after(None, address, length, ids, on_data)
    }

    /// [`Self::sync_read`], its request sent in one write after `first` (a packet without
    /// reply).
    fn sync_read_after(
        &mut self,
        first: Option<&InstructionPacket<'_>>,
        address: u16,
        length: u16,
        ids: &[u8],
        on_data: impl FnMut(usize, u8, &[u8]) -> Result<(), Error>,
    ) -> Result<(), Error> {
        check_count(ids.len())?;
        let instruction = Instruction::SyncRead {
            address,
            length,
            ids,
        };
        self.separate_reads_after(first, instruction, on_data)
    }

    /// Bulk Read: `record.length` bytes at `record.address` of each record's device, one
    /// status packet each. `on_data(index, id, data)` is called for each record, in order.
    pub fn bulk_read(
        &mut self,
        records: &[BulkReadRecord],
        on_data: impl FnMut(usize, u8, &[u8]) -> Result<(), Error>,
    ) -> Result<(), Error> {
        check_count(records.len())?;
        let instruction = Instruction::BulkRead(Records::new(records));
        self.separate_reads_after(None, instruction, on_data)
    }

    /// A read with one status packet per target (Sync Read, Bulk Read), its request sent in
    /// one write after `first`.
    fn separate_reads_after(
        &mut self,
        first: Option<&InstructionPacket<'_>>,
        instruction: Instruction<'_>,
        mut on_data: impl FnMut(usize, u8, &[u8]) -> Result<(), Error>,
    ) -> Result<(), Error> {
        let count = instruction.read_targets().map_or(0, Iterator::count);
        let packet = InstructionPacket::broadcast(instruction);
        let exchange = self.send_after(first, &packet)?;
        if count == 0 {
            return Ok(());
        }
        let mut index = 0;
        self.receive(exchange, |alerts, frame| {
            let target = instruction.read_targets()?.nth(index)?;
            let status = match status_from(frame, target.id)? {
                Ok(status) => status,
                Err(error) => return Some(Err(error)),
            };
            let result = status
                .checked_data(target.id, usize::from(target.length))
                .and_then(|data| on_data(index, target.id, data));
            alerts.set(index, status.error.alert);
            index += 1;
            match result {
                Ok(()) if index < count => None,
                done => Some(done),
            }
        })
    }

    /// Fast Sync Read of `length` bytes at `address` from each of `ids`: one combined reply.
    /// `on_data(index, id, data)` is called for each servo, in order.
    pub fn fast_sync_read(
        &mut self,
        address: u16,
        length: u16,
        ids: &[u8],
        on_data: impl FnMut(usize, u8, &[u8]) -> Result<(), Error>,
    ) -> Result<(), Error> {
        self.fast_sync_read_after(None, address, length, ids, on_data)
    }

    /// [`Self::fast_sync_read`], its request sent in one write after `first` (a packet
    /// without reply).
    fn fast_sync_read_after(
        &mut self,
        first: Option<&InstructionPacket<'_>>,
        address: u16,
        length: u16,
        ids: &[u8],
        mut on_data: impl FnMut(usize, u8, &[u8]) -> Result<(), Error>,
    ) -> Result<(), Error> {
        check_count(ids.len())?;
        let instruction = Instruction::FastSyncRead {
            address,
            length,
            ids,
        };
        let packet = InstructionPacket::broadcast(instruction);
        let exchange = self.send_after(first, &packet)?;
        if ids.is_empty() {
            return Ok(());
        }
        self.receive(exchange, |alerts, frame| {
            if frame.instruction != STATUS_INSTRUCTION || frame.id != BROADCAST_ID {
                return None; // an echo, or a late reply to an earlier request
            }
            let targets = instruction.read_targets()?;
            Some(decode_reply(frame, targets).and_then(|blocks| {
                for (index, block) in blocks.enumerate() {
                    let FastReadBlock { id, error, data } = block?;
                    error.check(id)?;
                    alerts.set(index, error.alert);
                    on_data(index, id, data)?;
                }
                Ok(())
            }))
        })
    }

    /// Sync Write of Goal PWM: `goals[i]` to `ids[i]` (raw, 0.113 % units). No reply.
    pub fn write_goal_pwm(&mut self, ids: &[u8], goals: &[i16]) -> Result<(), Error> {
        check_count(ids.len())?;
        check_same_count("goal PWM", ids.len(), goals.len())?;
        let data = goal_pwm_bytes(goals);
        let records = sync_records(ids, &data);
        let packet = goal_pwm_packet(records.get(..ids.len()).unwrap_or_default());
        self.send(&packet).map(|_| ())
    }

    /// Reads Present PWM, Current, Velocity and Position of `ids` into `out` (one per ID).
    pub fn read_present(
        &mut self,
        ids: &[u8],
        out: &mut [PresentState],
        mode: StateRead,
    ) -> Result<(), Error> {
        self.read_present_after(None, ids, out, mode)
    }

    /// One control cycle: Sync Write of Goal PWM (`goals[i]` to `ids[i]`), then Fast Sync Read
    /// of the present state of every ID into `present`. Both packets go out in one write (one
    /// USB transfer on an adapter), and the read's deadline counts both. Allocates nothing;
    /// never retries.
    pub fn cycle(
        &mut self,
        ids: &[u8],
        goals: &[i16],
        present: &mut [PresentState],
    ) -> Result<(), Error> {
        self.cycle_with(ids, goals, present, StateRead::Fast)
    }

    /// [`Self::cycle`] with the present state read by `mode`.
    pub fn cycle_with(
        &mut self,
        ids: &[u8],
        goals: &[i16],
        present: &mut [PresentState],
        mode: StateRead,
    ) -> Result<(), Error> {
        check_count(ids.len())?;
        check_same_count("goal PWM", ids.len(), goals.len())?;
        check_same_count("present states", ids.len(), present.len())?;
        let data = goal_pwm_bytes(goals);
        let records = sync_records(ids, &data);
        let write = goal_pwm_packet(records.get(..ids.len()).unwrap_or_default());
        self.read_present_after(Some(&write), ids, present, mode)
    }

    /// [`Self::read_present`], its request sent in one write after `first`.
    fn read_present_after(
        &mut self,
        first: Option<&InstructionPacket<'_>>,
        ids: &[u8],
        out: &mut [PresentState],
        mode: StateRead,
    ) -> Result<(), Error> {
        check_same_count("present states", ids.len(), out.len())?;
        let store = |index: usize, _id: u8, data: &[u8]| {
            let slot = out.get_mut(index).ok_or(Error::CountMismatch {
                what: "present states",
                expected: ids.len(),
                actual: index + 1,
            })?;
            *slot = PresentState::from_le_bytes(data)?;
            Ok(())
        };
        let (address, length) = (PresentState::ADDRESS, PresentState::LEN as u16);
        match mode {
            StateRead::Fast => self.fast_sync_read_after(first, address, length, ids, store),
            StateRead::Sync => self.sync_read_after(first, address, length, ids, store),
        }
    }

    /// Encodes and sends a packet (dropping late bytes first if the last transaction
    /// failed), and returns when it went out and when its replies are due.
    fn send(&mut self, packet: &InstructionPacket<'_>) -> Result<Exchange, Error> {
        self.send_after(None, packet)
    }

    /// [`Self::send`], with `first` (a packet without reply) in the same write before it.
    fn send_after(
        &mut self,
        first: Option<&InstructionPacket<'_>>,
        packet: &InstructionPacket<'_>,
    ) -> Result<Exchange, Error> {
        self.alerts = Alerts::default();
        let mut transaction = Transaction::for_packet(packet)?;
        let offset = match first {
            Some(first) => first.encode(&mut self.tx)?,
            None => 0,
        };
        transaction.request_bytes += offset;
        let deadline = self.deadline_of(&transaction);
        let capacity = self.tx.len();
        let rest = self.tx.get_mut(offset..).ok_or(Error::BufferTooSmall {
            needed: offset,
            capacity,
        })?;
        let len = offset + packet.encode(rest)?;
        if self.dirty {
            self.transport.discard_input()?;
            self.dirty = false;
        }
        // Bytes held from before this request (a partial packet after the last reply) cannot
        // belong to its answer on a half-duplex bus: they would swallow it.
        self.decoder.clear();
        let sent = self
            .transport
            .write_all(self.tx.get(..len).unwrap_or_default());
        if sent.is_err() {
            self.dirty = true;
        }
        sent?;
        let start = Instant::now();
        Ok(Exchange {
            start,
            deadline: later(start, deadline),
            expected_bytes: transaction.reply_bytes,
        })
    }

    /// Reads until `on_frame` returns `Some` for a frame (`None`: not the last one yet), the
    /// decoder rejects a packet, or the deadline passes.
    fn receive<R>(
        &mut self,
        exchange: Exchange,
        mut on_frame: impl FnMut(&mut Alerts, &Frame<'_>) -> Option<Result<R, Error>>,
    ) -> Result<R, Error> {
        let result = self.receive_inner(&exchange, &mut on_frame);
        if result.is_err() {
            self.dirty = true;
        }
        result
    }

    fn receive_inner<R>(
        &mut self,
        exchange: &Exchange,
        on_frame: &mut impl FnMut(&mut Alerts, &Frame<'_>) -> Option<Result<R, Error>>,
    ) -> Result<R, Error> {
        let gap = self.idle_wait();
        let Self {
            transport,
            decoder,
            rx,
            alerts,
            ..
        } = self;
        let mut received = 0usize;
        let (mut fed, mut filled) = (0usize, 0usize);
        loop {
            let taken = decoder.feed(rx.get(fed..filled).unwrap_or_default());
            fed += taken;
            let mut progressed = taken > 0;
            while let Some(result) = decoder.poll() {
                progressed = true;
                match result {
                    Ok(frame) => {
                        if let Some(done) = on_frame(alerts, &frame) {
                            return done;
                        }
                    }
                    Err(rejected) => return Err(rejected.error),
                }
            }
            if fed < filled {
                if !progressed {
                    // Cannot happen with the decoder's rules; never spin on it.
                    decoder.clear();
                }
                continue;
            }
            // While part of a packet is held, a read that sees nothing for the inter-byte gap
            // means the line went idle: the partial packet is given up (a reply it swallowed
            // is still found) and the wait for the deadline goes on.
            let holding = decoder.buffered() > 0;
            let until = if holding {
                exchange.deadline.min(later(Instant::now(), gap))
            } else {
                exchange.deadline
            };
            let n = transport.read_until(rx, until)?;
            if n == 0 && holding {
                decoder.line_idle();
                continue;
            }
            if n == 0 {
                return Err(Error::Timeout {
                    expected_bytes: exchange.expected_bytes,
                    received,
                    waited: exchange.start.elapsed(),
                });
            }
            received += n;
            (fed, filled) = (0, n);
        }
    }
}

/// `by` after `start`; a day after it when `by` is beyond what an `Instant` holds (a link at
/// 0 bit/s, whose bytes never arrive), rather than a panic.
fn later(start: Instant, by: Duration) -> Instant {
    start
        .checked_add(by)
        .or_else(|| start.checked_add(Duration::from_secs(86_400)))
        .unwrap_or(start)
}

/// A request on its way: when it went out, when its replies are due, how many bytes they are.
#[derive(Debug, Clone, Copy)]
struct Exchange {
    start: Instant,
    deadline: Instant,
    expected_bytes: usize,
}

/// A frame as the status packet of servo `id`; `None` for anything else, which is not the
/// answer awaited: an instruction packet (an adapter's echo), or another servo's status (a
/// late reply to an earlier request, whose bytes were still in flight when it was dropped).
fn status_from<'a>(frame: &Frame<'a>, id: u8) -> Option<Result<Status<'a>, Error>> {
    (frame.instruction == STATUS_INSTRUCTION && frame.id == id).then(|| Status::decode(frame))
}

fn check_count(count: usize) -> Result<(), Error> {
    if count > MAX_SERVOS {
        Err(Error::TooManyServos {
            max: MAX_SERVOS,
            actual: count,
        })
    } else {
        Ok(())
    }
}

fn check_same_count(what: &'static str, ids: usize, entries: usize) -> Result<(), Error> {
    if ids == entries {
        Ok(())
    } else {
        Err(Error::CountMismatch {
            what,
            expected: ids,
            actual: entries,
        })
    }
}

/// Goal PWM values as the bytes of Sync Write records.
fn goal_pwm_bytes(goals: &[i16]) -> [[u8; 2]; MAX_SERVOS] {
    let mut data = [[0u8; 2]; MAX_SERVOS];
    for (slot, goal) in data.iter_mut().zip(goals) {
        *slot = goal.to_le_bytes();
    }
    data
}

/// One Sync Write record per ID (the first `ids.len()` are meaningful).
fn sync_records<'a>(
    ids: &[u8],
    data: &'a [[u8; 2]; MAX_SERVOS],
) -> [SyncWriteRecord<'a>; MAX_SERVOS] {
    let mut records = [SyncWriteRecord { id: 0, data: &[] }; MAX_SERVOS];
    for ((record, &id), data) in records.iter_mut().zip(ids).zip(data) {
        *record = SyncWriteRecord { id, data };
    }
    records
}

/// The Sync Write of Goal PWM (address 100, 2 bytes).
fn goal_pwm_packet<'a>(records: &'a [SyncWriteRecord<'a>]) -> InstructionPacket<'a> {
    InstructionPacket::broadcast(Instruction::SyncWrite {
        address: address::GOAL_PWM,
        length: 2,
        records: Records::new(records),
    })
}
