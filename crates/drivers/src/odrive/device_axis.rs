//! One emulated axis: the `requested_state` → `current_state` state machine, the watchdog, and
//! the command path from torque (or current) command to motor current.

use super::device_store::PropertyStore;
use super::endpoints::EndpointTable;
use super::firmware::{
    AxisSignal, FirmwareVersion, AXIS_ERROR_INVALID_STATE, AXIS_ERROR_WATCHDOG_TIMER_EXPIRED,
    AXIS_STATE_CLOSED_LOOP_CONTROL, AXIS_STATE_ENCODER_INDEX_SEARCH,
    AXIS_STATE_ENCODER_OFFSET_CALIBRATION, AXIS_STATE_FULL_CALIBRATION_SEQUENCE, AXIS_STATE_IDLE,
    AXIS_STATE_MOTOR_CALIBRATION, AXIS_STATE_STARTUP_SEQUENCE, AXIS_STATE_UNDEFINED,
};

/// Endpoint ids of one axis's emulated quantities (where the tree has them), and its state.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AxisModel {
    naming: FirmwareVersion,
    error: Option<u16>,
    current_state: Option<u16>,
    requested_state: Option<u16>,
    torque_command: Option<u16>,
    iq_setpoint: Option<u16>,
    torque_constant: Option<u16>,
    pos_estimate: Option<u16>,
    vel_estimate: Option<u16>,
    enable_watchdog: Option<u16>,
    watchdog_timeout: Option<u16>,
    /// Torque constant (N·m/A) where the tree has none or holds no usable value.
    fallback_torque_constant: f32,
    /// Seconds since the watchdog was last fed.
    watchdog_elapsed: f32,
}

impl AxisModel {
    /// Binds axis `axis` of `table`, or `None` if the tree has no such axis.
    pub(crate) fn bind(
        table: &EndpointTable,
        naming: FirmwareVersion,
        axis: usize,
        fallback_torque_constant: f32,
    ) -> Option<Self> {
        let id_of = |signal: AxisSignal| {
            let path = naming.axis_path(axis, signal)?;
            table.property(&path).ok().map(|property| property.id)
        };
        let current_state = Some(id_of(AxisSignal::CurrentState)?);
        Some(Self {
            naming,
            error: id_of(AxisSignal::Error),
            current_state,
            requested_state: id_of(AxisSignal::RequestedState),
            torque_command: id_of(AxisSignal::TorqueCommand),
            iq_setpoint: id_of(AxisSignal::IqSetpoint),
            torque_constant: id_of(AxisSignal::TorqueConstant),
            pos_estimate: id_of(AxisSignal::PosEstimate),
            vel_estimate: id_of(AxisSignal::VelEstimate),
            enable_watchdog: id_of(AxisSignal::EnableWatchdog),
            watchdog_timeout: id_of(AxisSignal::WatchdogTimeout),
            fallback_torque_constant,
            watchdog_elapsed: 0.0,
        })
    }

    /// Boot state: idle, torque constant at its configured value.
    pub(crate) fn boot(&self, store: &mut PropertyStore) {
        store.store_number(self.current_state, f64::from(AXIS_STATE_IDLE));
        store.store_number(
            self.torque_constant,
            f64::from(self.fallback_torque_constant),
        );
    }

    /// Reacts to a host write of endpoint `id`.
    pub(crate) fn after_write(&mut self, store: &mut PropertyStore, id: u16) {
        if self.requested_state == Some(id) {
            self.take_requested_state(store);
        }
        self.refresh_current(store);
    }

    /// Takes `requested_state`, as the axis thread does, and resets it to UNDEFINED.
    fn take_requested_state(&mut self, store: &mut PropertyStore) {
        let requested = store.number(self.requested_state) as u8;
        let error = self.error(store);
        let next = match requested {
            AXIS_STATE_UNDEFINED => return,
            AXIS_STATE_IDLE => AXIS_STATE_IDLE,
            // Refused while an error is latched, as on the real axis.
            AXIS_STATE_CLOSED_LOOP_CONTROL if error != 0 => AXIS_STATE_IDLE,
            AXIS_STATE_CLOSED_LOOP_CONTROL => AXIS_STATE_CLOSED_LOOP_CONTROL,
            // Calibration is not modelled: it completes at once and the axis returns to idle.
            AXIS_STATE_STARTUP_SEQUENCE
            | AXIS_STATE_FULL_CALIBRATION_SEQUENCE
            | AXIS_STATE_MOTOR_CALIBRATION
            | AXIS_STATE_ENCODER_INDEX_SEARCH
            | AXIS_STATE_ENCODER_OFFSET_CALIBRATION => AXIS_STATE_IDLE,
            _ => {
                store.store_number(self.error, f64::from(error | AXIS_ERROR_INVALID_STATE));
                AXIS_STATE_IDLE
            }
        };
        store.store_number(self.current_state, f64::from(next));
        store.store_number(self.requested_state, f64::from(AXIS_STATE_UNDEFINED));
        self.watchdog_elapsed = 0.0;
    }

    /// Advances time: a starved watchdog latches its error and disarms the axis.
    pub(crate) fn advance(&mut self, store: &mut PropertyStore, dt: f32) {
        let timeout = store.number(self.watchdog_timeout) as f32;
        // 0.4.x has no enable flag: a non-zero timeout arms the watchdog.
        let enabled = match self.naming {
            FirmwareVersion::V0_4 => self.watchdog_timeout.is_some(),
            FirmwareVersion::V0_5 => store.number(self.enable_watchdog) != 0.0,
        };
        if !enabled || timeout <= 0.0 {
            return;
        }
        self.watchdog_elapsed += dt;
        if self.watchdog_elapsed > timeout && self.is_armed(store) {
            let error = self.error(store) | AXIS_ERROR_WATCHDOG_TIMER_EXPIRED;
            store.store_number(self.error, f64::from(error));
            store.store_number(self.current_state, f64::from(AXIS_STATE_IDLE));
        }
    }

    pub(crate) fn feed_watchdog(&mut self) {
        self.watchdog_elapsed = 0.0;
    }

    /// Recomputes the current setpoint from the command (0.5.x: torque / torque constant;
    /// 0.4.x: the current command itself). The reference server reports it whether or not the
    /// axis is armed, so the emulator does too; what reaches the motor is
    /// [`AxisModel::commanded_current`].
    pub(crate) fn refresh_current(&self, store: &mut PropertyStore) {
        let command = store.number(self.torque_command) as f32;
        let current = match self.naming {
            FirmwareVersion::V0_5 => command / self.torque_constant(store),
            FirmwareVersion::V0_4 => command,
        };
        store.store_number(self.iq_setpoint, f64::from(current));
    }

    pub(crate) fn set_encoder(&self, store: &mut PropertyStore, position: f32, velocity: f32) {
        store.store_number(self.pos_estimate, f64::from(position));
        store.store_number(self.vel_estimate, f64::from(velocity));
    }

    /// Motor current (A), zero unless in closed loop.
    pub(crate) fn commanded_current(&self, store: &PropertyStore) -> f32 {
        self.when_armed(store, store.number(self.iq_setpoint) as f32)
    }

    /// Motor torque (N·m), zero unless in closed loop.
    pub(crate) fn commanded_torque(&self, store: &PropertyStore) -> f32 {
        let command = store.number(self.torque_command) as f32;
        let torque = self
            .naming
            .command_torque(command, self.torque_constant(store));
        self.when_armed(store, torque)
    }

    pub(crate) fn current_state(&self, store: &PropertyStore) -> u8 {
        store.number(self.current_state) as u8
    }

    pub(crate) fn error(&self, store: &PropertyStore) -> u32 {
        store.number(self.error) as u32
    }

    fn torque_constant(&self, store: &PropertyStore) -> f32 {
        let from_tree = store.number(self.torque_constant) as f32;
        if from_tree.is_finite() && from_tree > 0.0 {
            from_tree
        } else {
            self.fallback_torque_constant
        }
    }

    fn is_armed(&self, store: &PropertyStore) -> bool {
        self.current_state(store) == AXIS_STATE_CLOSED_LOOP_CONTROL
    }

    fn when_armed(&self, store: &PropertyStore, value: f32) -> f32 {
        if self.is_armed(store) {
            value
        } else {
            0.0
        }
    }
}
