//! An emulated ODrive as pure logic: request packets in, response packets out, over an object
//! tree whose JSON is served from endpoint 0 exactly as the firmware serves it.
//!
//! Modelled: typed property storage with exchange semantics, function calls, the silent drop of
//! requests with a wrong trailer or unknown endpoint, per-firmware response size limits, the
//! 0.5.x JSON version id, the axis state machine, the watchdog, and the current/torque command
//! path. Not modelled: motor and encoder calibration (calibration states complete at once),
//! the motor itself (a physics simulation drives the encoder through [`EmulatedOdrive::set_encoder`]
//! and reads the command through [`EmulatedOdrive::commanded_current`]), unless an unloaded
//! motor is put on an axis ([`EmulatedOdrive::attach_free_rotor`]), as on a bench.

use std::collections::BTreeMap;

use super::crc::crc16;
use super::device_axis::AxisModel;
use super::device_rotor::Rotor;
use super::device_store::PropertyStore;
use super::device_tree::{odrive_tree, render_json};
use super::endpoints::{Endpoint, EndpointTable, Function};
use super::error::OdriveError;
use super::firmware::{
    AxisSignal, FirmwareVersion, PositionUnit, FW_VERSION_MAJOR, FW_VERSION_MINOR,
};
use super::packet::{trailer_for, Request, Response};
use super::stream::{encode_stream_frame, StreamDecoder, MAX_STREAM_FRAME_LEN};
use super::value::Value;

/// Which link a request came over; it bounds the response size on 0.5.x.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Link {
    /// UART / stream framing.
    Stream,
    /// USB native interface, packet framing.
    Usb,
}

/// How to build an emulated device.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceConfig {
    /// Names and command semantics: 0.5.x torque in N·m, 0.4.x current in A.
    pub naming: FirmwareVersion,
    /// Protocol engine: response size limits and the 0.5.x JSON version id. The spec's vectors
    /// were captured from the 0.4.12 engine serving a tree with 0.5.x names.
    pub protocol: FirmwareVersion,
    /// Axes in the built-in tree (a real board has 2).
    pub axes: usize,
    /// `serial_number` at boot.
    pub serial_number: u64,
    /// `vbus_voltage` at boot.
    pub vbus_voltage: f32,
    /// Motor torque constant in N·m/A: the boot value of `motor.config.torque_constant`, and
    /// the constant used where the tree has none (0.4.x, the test tree).
    pub torque_constant: f32,
}

impl DeviceConfig {
    /// Defaults for `firmware`: 2 axes, the serial number and bus voltage of the spec's vectors,
    /// and the torque constant (0.04 N·m/A) they imply (0.5 N·m read back as 12.5 A).
    pub const fn new(firmware: FirmwareVersion) -> Self {
        Self {
            naming: firmware,
            protocol: firmware,
            axes: 2,
            serial_number: 0x0000_3548_375A_3234,
            vbus_voltage: 24.0,
            torque_constant: 0.04,
        }
    }
}

/// What a function does when triggered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Behavior {
    /// Adds its input to a running count and returns the count, as the firmware's does.
    TestFunction,
    /// `axisN.watchdog_feed()`.
    WatchdogFeed(usize),
    /// 0.4.x `controller.set_current_setpoint(current_setpoint)`: writes the sibling
    /// `current_setpoint` property (this id).
    SetCurrentSetpoint(Option<u16>),
    /// `clear_errors()`: clears every error field (the board's, each axis's and each of its
    /// motor's, encoder's and controller's), as 0.5.x does.
    ClearErrors,
    /// `save_configuration()`: reports success.
    SaveConfiguration,
    /// Accepted and acknowledged, nothing emulated (reboot, anticogging, ...).
    Nothing,
}

/// Counters of what the device saw.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DeviceStats {
    /// Requests answered or applied.
    pub handled: u64,
    /// Requests dropped silently (malformed, wrong trailer, unknown endpoint).
    pub dropped: u64,
    /// Responses lost on purpose ([`EmulatedOdrive::lose_responses`]): the request was
    /// applied, its answer never sent.
    pub lost_responses: u64,
}

/// The emulated ODrive.
#[derive(Debug, Clone)]
pub struct EmulatedOdrive {
    config: DeviceConfig,
    json: Vec<u8>,
    table: EndpointTable,
    store: PropertyStore,
    functions: BTreeMap<u16, (Function, Behavior)>,
    axes: Vec<AxisModel>,
    /// Unloaded motors, by axis.
    rotors: BTreeMap<usize, Rotor>,
    /// Every error field of the tree, cleared by `clear_errors()`.
    error_ids: Vec<u16>,
    test_count: i64,
    stream_decoder: StreamDecoder,
    stats: DeviceStats,
    /// Responses still to lose.
    lose_responses: u32,
}

impl EmulatedOdrive {
    /// A device with the built-in tree of `config.naming` ([`odrive_tree`]).
    pub fn new(config: DeviceConfig) -> Result<Self, OdriveError> {
        let json = render_json(&odrive_tree(config.naming, config.axes)).into_bytes();
        Self::from_json(json, config)
    }

    /// A device serving exactly `json`; emulated behaviour attaches to the names it knows.
    pub fn from_json(json: Vec<u8>, config: DeviceConfig) -> Result<Self, OdriveError> {
        let table = EndpointTable::from_json(&json)?;
        // axis0, axis1, ... for as long as the tree has them.
        let axes: Vec<AxisModel> = (0..)
            .map_while(|axis| AxisModel::bind(&table, config.naming, axis, config.torque_constant))
            .collect();
        let functions = table
            .iter()
            .filter_map(|(name, endpoint)| match endpoint {
                Endpoint::Function(function) => {
                    let behavior = behavior_of(&table, config.naming, axes.len(), name);
                    Some((function.trigger, (function.clone(), behavior)))
                }
                Endpoint::Property(_) => None,
            })
            .collect();
        let error_ids = table
            .iter()
            .filter(|(name, _)| *name == "error" || name.ends_with(".error"))
            .filter_map(|(_, endpoint)| match endpoint {
                Endpoint::Property(property) => Some(property.id),
                Endpoint::Function(_) => None,
            })
            .collect();
        let mut device = Self {
            store: PropertyStore::for_table(&table),
            functions,
            axes,
            rotors: BTreeMap::new(),
            error_ids,
            test_count: 0,
            stream_decoder: StreamDecoder::new(),
            stats: DeviceStats::default(),
            lose_responses: 0,
            config,
            json,
            table,
        };
        device.boot();
        Ok(device)
    }

    /// The endpoint JSON served from endpoint 0.
    pub fn json(&self) -> &[u8] {
        &self.json
    }

    /// The JSON CRC the device expects in request trailers.
    pub const fn json_crc(&self) -> u16 {
        self.table.json_crc()
    }

    /// The device's own endpoint table.
    pub const fn table(&self) -> &EndpointTable {
        &self.table
    }

    /// The configuration it was built with.
    pub const fn config(&self) -> &DeviceConfig {
        &self.config
    }

    /// Number of axes with emulated behaviour.
    pub fn axis_count(&self) -> usize {
        self.axes.len()
    }

    /// Counters so far.
    pub const fn stats(&self) -> DeviceStats {
        self.stats
    }

    /// Loses the next `count` responses the device would send (each request is still
    /// applied): a response lost on the wire, for tests of a host's timeouts.
    pub fn lose_responses(&mut self, count: u32) {
        self.lose_responses = count;
    }

    /// Handles one request packet; returns the response packet, or `None` when the firmware
    /// would send nothing (no ack asked, or the request was dropped).
    pub fn handle_packet(&mut self, packet: &[u8], link: Link) -> Option<Vec<u8>> {
        let answer = self.process(packet, link);
        match answer {
            Some(_) => self.stats.handled += 1,
            None => self.stats.dropped += 1,
        }
        let (seq, ack, payload) = answer?;
        if !ack {
            return None;
        }
        if self.lose_responses > 0 {
            self.lose_responses -= 1;
            self.stats.lost_responses += 1;
            return None;
        }
        let response = Response {
            seq,
            payload: &payload,
        };
        let mut out = vec![0; response.encoded_len()];
        let len = response.encode(&mut out).ok()?;
        out.truncate(len);
        Some(out)
    }

    /// Handles bytes from a stream link; returns the framed responses to send back.
    pub fn handle_stream_bytes(&mut self, bytes: &[u8]) -> Vec<u8> {
        let mut packets = Vec::new();
        self.stream_decoder
            .feed(bytes, |packet| packets.push(packet.to_vec()));
        let mut out = Vec::new();
        for packet in packets {
            if let Some(response) = self.handle_packet(&packet, Link::Stream) {
                let mut frame = [0u8; MAX_STREAM_FRAME_LEN];
                if let Ok(len) = encode_stream_frame(&response, &mut frame) {
                    out.extend_from_slice(frame.get(..len).unwrap_or_default());
                }
            }
        }
        out
    }

    /// Handles one USB bulk OUT transfer; returns the IN transfer, if any.
    pub fn handle_usb_transfer(&mut self, transfer: &[u8]) -> Option<Vec<u8>> {
        self.handle_packet(transfer, Link::Usb)
    }

    /// The current value of property `name`.
    pub fn value(&self, name: &str) -> Result<Value, OdriveError> {
        let property = self.table.property(name)?;
        // The store holds every property of the table, so this only guards the invariant.
        self.store
            .get(property.id)
            .ok_or_else(|| OdriveError::UnknownEndpoint {
                name: name.to_owned(),
                nearest: self.table.nearest_names(name, 3),
            })
    }

    /// Sets property `name` from the device side (ignores access; type must match).
    pub fn set_value(&mut self, name: &str, value: Value) -> Result<(), OdriveError> {
        let property = self.table.property(name)?;
        if !self.store.set(property.id, value) {
            return Err(OdriveError::TypeMismatch {
                name: name.to_owned(),
                actual: value.value_type(),
                expected: property.value_type,
            });
        }
        self.refresh_currents();
        Ok(())
    }

    /// Physics coupling: sets an axis's encoder estimates, in the firmware's units
    /// ([`FirmwareVersion::position_unit`]).
    pub fn set_encoder(
        &mut self,
        axis: usize,
        position: f32,
        velocity: f32,
    ) -> Result<(), OdriveError> {
        let model = *self.axis(axis)?;
        model.set_encoder(&mut self.store, position, velocity);
        Ok(())
    }

    /// Physics coupling: the motor current (A) the axis drives, zero unless in closed loop.
    pub fn commanded_current(&self, axis: usize) -> Result<f32, OdriveError> {
        Ok(self.axis(axis)?.commanded_current(&self.store))
    }

    /// Physics coupling: the motor torque (N·m) the axis produces, zero unless in closed loop.
    pub fn commanded_torque(&self, axis: usize) -> Result<f32, OdriveError> {
        Ok(self.axis(axis)?.commanded_torque(&self.store))
    }

    /// The axis's `current_state`.
    pub fn current_state(&self, axis: usize) -> Result<u8, OdriveError> {
        Ok(self.axis(axis)?.current_state(&self.store))
    }

    /// The axis's `error` bits.
    pub fn axis_error(&self, axis: usize) -> Result<u32, OdriveError> {
        Ok(self.axis(axis)?.error(&self.store))
    }

    /// Puts an unloaded motor on `axis` (see [`super::device_rotor`]): in closed loop its
    /// torque turns the rotor and the axis's encoder follows, positive with positive torque,
    /// or negative when `reversed` (an encoder mounted the other way round). The encoder
    /// reports turns (0.5.x) or counts (0.4.x: `encoder.config.cpr`, set to 8192 when zero).
    pub fn attach_free_rotor(&mut self, axis: usize, reversed: bool) -> Result<(), OdriveError> {
        self.axis(axis)?;
        let units_per_turn = match self.config.naming.position_unit() {
            PositionUnit::Turns => 1.0,
            PositionUnit::Counts => self.counts_per_turn(axis)?,
        };
        let rotor = Rotor::new(reversed, units_per_turn);
        self.rotors.insert(axis, rotor);
        let (position, velocity) = rotor.encoder();
        self.set_encoder(axis, position, velocity)
    }

    /// Advances device time by `dt` seconds: turns the unloaded motors, then runs the
    /// watchdogs (so a watchdog that expires within `dt` stops a motor after it ran).
    pub fn advance(&mut self, dt: f32) {
        for (&axis, rotor) in &mut self.rotors {
            let Some(model) = self.axes.get(axis) else {
                continue;
            };
            rotor.advance(
                f64::from(model.commanded_torque(&self.store)),
                f64::from(dt),
            );
            let (position, velocity) = rotor.encoder();
            model.set_encoder(&mut self.store, position, velocity);
        }
        for model in &mut self.axes {
            model.advance(&mut self.store, dt);
        }
    }

    /// Decodes, checks and executes a request: `(seq, ack, response payload)`, or `None` to drop.
    fn process(&mut self, packet: &[u8], link: Link) -> Option<(u16, bool, Vec<u8>)> {
        let request = Request::decode(packet).ok()?;
        if request.trailer != trailer_for(request.endpoint, self.json_crc()) {
            return None;
        }
        let mut payload = if request.endpoint == 0 {
            self.endpoint0(request.payload)?
        } else if self.functions.contains_key(&request.endpoint) {
            self.run_function(request.endpoint);
            Vec::new()
        } else {
            self.exchange(request.endpoint, request.payload)?
        };
        let limit = self.config.protocol.max_response_payload(link == Link::Usb);
        payload.truncate(usize::from(request.max_response_len).min(limit));
        Some((request.seq, request.ack, payload))
    }

    /// Endpoint 0: a JSON chunk at the u32 offset, or (0.5.x) the JSON version id.
    fn endpoint0(&self, payload: &[u8]) -> Option<Vec<u8>> {
        let offset = u32::from_le_bytes(*payload.first_chunk::<4>()?);
        if offset == u32::MAX && self.config.protocol.has_json_version_id() {
            let crc = self.json_crc();
            let version_id = (u32::from(crc) << 16) | u32::from(crc16(crc, &self.json));
            return Some(version_id.to_le_bytes().to_vec());
        }
        let start = usize::try_from(offset)
            .unwrap_or(usize::MAX)
            .min(self.json.len());
        Some(self.json.get(start..).unwrap_or_default().to_vec())
    }

    /// A property read/write; writes run the hooks the firmware runs on write.
    fn exchange(&mut self, id: u16, payload: &[u8]) -> Option<Vec<u8>> {
        let (old, written) = self.store.exchange(id, payload)?;
        if written {
            for model in &mut self.axes {
                model.after_write(&mut self.store, id);
            }
        }
        Some(old)
    }

    fn run_function(&mut self, trigger: u16) {
        let Some((function, behavior)) = self.functions.get(&trigger) else {
            return;
        };
        let first_input = function.inputs.first().map(|argument| argument.property.id);
        let first_output = function
            .outputs
            .first()
            .map(|argument| argument.property.id);
        match *behavior {
            Behavior::TestFunction => {
                let delta = self.store.number(first_input) as i64;
                self.test_count = self.test_count.saturating_add(delta);
                self.store
                    .store_number(first_output, self.test_count as f64);
            }
            Behavior::WatchdogFeed(axis) => {
                if let Some(model) = self.axes.get_mut(axis) {
                    model.feed_watchdog();
                }
            }
            Behavior::SetCurrentSetpoint(target) => {
                let setpoint = self.store.number(first_input);
                self.store.store_number(target, setpoint);
                self.refresh_currents();
            }
            Behavior::ClearErrors => {
                for &id in &self.error_ids {
                    self.store.store_number(Some(id), 0.0);
                }
            }
            Behavior::SaveConfiguration => self.store.store_number(first_output, 1.0),
            Behavior::Nothing => {}
        }
    }

    fn refresh_currents(&mut self) {
        for model in &self.axes {
            model.refresh_current(&mut self.store);
        }
    }

    /// 0.4.x `encoder.config.cpr` of `axis`, set to the firmware's default 8192 when zero.
    fn counts_per_turn(&mut self, axis: usize) -> Result<f64, OdriveError> {
        let name = self
            .config
            .naming
            .axis_path(axis, AxisSignal::EncoderCpr)
            .ok_or(OdriveError::AxisOutOfRange {
                actual: axis,
                available: self.axes.len(),
            })?;
        let cpr = self.value(&name)?.as_f64();
        if cpr > 0.0 {
            return Ok(cpr);
        }
        self.set_value(
            &name,
            Value::from_f64(self.table.property(&name)?.value_type, 8192.0)?,
        )?;
        Ok(8192.0)
    }

    fn axis(&self, axis: usize) -> Result<&AxisModel, OdriveError> {
        self.axes.get(axis).ok_or(OdriveError::AxisOutOfRange {
            actual: axis,
            available: self.axes.len(),
        })
    }

    /// Boot values: identity and version registers, and every axis idle.
    fn boot(&mut self) {
        let (fw_minor, fw_revision) = match self.config.naming {
            FirmwareVersion::V0_4 => (4.0, 12.0),
            FirmwareVersion::V0_5 => (5.0, 6.0),
        };
        let registers = [
            ("vbus_voltage", f64::from(self.config.vbus_voltage)),
            (FW_VERSION_MAJOR, 0.0),
            (FW_VERSION_MINOR, fw_minor),
            ("fw_version_revision", fw_revision),
            ("hw_version_major", 3.0),
            ("hw_version_minor", 6.0),
        ];
        for (name, number) in registers {
            let id = self.table.property(name).ok().map(|property| property.id);
            self.store.store_number(id, number);
        }
        // u64 does not survive a trip through f64 in general, so it is stored as a value.
        if let Ok(property) = self.table.property("serial_number") {
            self.store
                .set(property.id, Value::U64(self.config.serial_number));
        }
        for model in &self.axes {
            model.boot(&mut self.store);
        }
        self.refresh_currents();
    }
}

/// The emulated behaviour of function `name`, by its name in the tree.
fn behavior_of(
    table: &EndpointTable,
    naming: FirmwareVersion,
    axes: usize,
    name: &str,
) -> Behavior {
    match name {
        "test_function" => return Behavior::TestFunction,
        "save_configuration" => return Behavior::SaveConfiguration,
        _ if naming.clear_errors_function() == Some(name) => return Behavior::ClearErrors,
        _ => {}
    }
    let feeds = (0..axes)
        .find(|&axis| naming.axis_path(axis, AxisSignal::WatchdogFeed).as_deref() == Some(name));
    if let Some(axis) = feeds {
        return Behavior::WatchdogFeed(axis);
    }
    if let Some(controller) = name.strip_suffix(".set_current_setpoint") {
        let target = table.property(&format!("{controller}.current_setpoint"));
        return Behavior::SetCurrentSetpoint(target.ok().map(|property| property.id));
    }
    Behavior::Nothing
}
