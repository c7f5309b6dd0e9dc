//! Opening the three services of a session, and asking iceoryx2 whether a peer is still there.

use super::messages::{CommandMsg, EventMsg, StateMsg};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

/// The services of one session (`upright/<session>/state|command|events`).
pub struct Session {
    /// The session's name, as given.
    pub name: String,
    /// The iceoryx2 node (kept alive with its ports).
    pub node: Node<ipc::Service>,
    /// Sensor states: one publisher at most, the session's one hardware node.
    pub state:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, StateMsg, ()>,
    /// Commands.
    pub command: iceoryx2::service::port_factory::publish_subscribe::PortFactory<
        ipc::Service,
        CommandMsg,
        (),
    >,
    /// Safety events.
    pub events:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, EventMsg, ()>,
}

pub use super::link::TransportError;

/// Wraps any iceoryx2 error with what was being done. iceoryx2's errors are enums whose
/// `Display` is their `Debug` (`PublisherCreateError::ExceedsMaxSupportedPublishers`): the
/// variant's name is turned into words so that no Rust type name reaches the user.
pub fn err(what: &'static str) -> impl Fn(&dyn std::fmt::Debug) -> TransportError {
    move |e| TransportError {
        engine: "iceoryx2",
        what,
        message: in_words(&format!("{e:?}")),
    }
}

/// `ExceedsMaxSupportedPublishers` -> `exceeds max supported publishers`; a variant with fields
/// (`Foo { x: 1 }`, `Foo(Bar)`) keeps only the words of its names.
fn in_words(debug: &str) -> String {
    let mut out = String::new();
    for c in debug.chars() {
        if c.is_ascii_uppercase() {
            if !out.is_empty() && !out.ends_with(' ') {
                out.push(' ');
            }
            out.push(c.to_ascii_lowercase());
        } else if c.is_ascii_alphanumeric() {
            out.push(c);
        } else if !out.ends_with(' ') && !out.is_empty() {
            out.push(' ');
        }
    }
    out.trim().to_string()
}

/// The longest session name: iceoryx2's service-name limit less `upright/` and `/command`.
pub fn max_session_len() -> usize {
    ServiceName::max_len().saturating_sub("upright//command".len())
}

/// Checks a session name before any shared memory is touched.
pub fn check_session_name(session: &str) -> Result<(), TransportError> {
    check_session_name_for("iceoryx2", session)
}

/// Checks a session name for `engine`: the same rule for every transport (letters, digits, `-`,
/// `_`, `.`; iceoryx2's length limit), so a session name works over either, and in a Zenoh key
/// it is one chunk with no wildcard.
pub(crate) fn check_session_name_for(
    engine: &'static str,
    session: &str,
) -> Result<(), TransportError> {
    let bad = |message: String| TransportError {
        engine,
        what: "session name",
        message,
    };
    if session.is_empty() {
        return Err(bad("it is empty".into()));
    }
    if session.len() > max_session_len() {
        return Err(bad(format!(
            "`{session}` is {} bytes long; at most {} are allowed",
            session.len(),
            max_session_len()
        )));
    }
    if let Some(c) = session
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.')))
    {
        return Err(bad(format!(
            "`{session}` contains {c:?}; use letters, digits, `-`, `_` and `.`"
        )));
    }
    Ok(())
}

impl Session {
    /// Opens (or creates) the services of `session`.
    pub fn open(session: &str) -> Result<Self, TransportError> {
        check_session_name(session)?;
        let node = NodeBuilder::new()
            .create::<ipc::Service>()
            .map_err(|e| err("node")(&e))?;
        let name = |topic: &str| -> Result<ServiceName, TransportError> {
            format!("upright/{session}/{topic}")
                .as_str()
                .try_into()
                .map_err(|e| err("service name")(&e))
        };
        let state = node
            .service_builder(&name("state")?)
            .publish_subscribe::<StateMsg>()
            .subscriber_max_buffer_size(4)
            .max_publishers(1)
            .open_or_create()
            .map_err(|e| err("state service")(&e))?;
        let command = node
            .service_builder(&name("command")?)
            .publish_subscribe::<CommandMsg>()
            .subscriber_max_buffer_size(16)
            .max_publishers(4)
            .open_or_create()
            .map_err(|e| err("command service")(&e))?;
        let events = node
            .service_builder(&name("events")?)
            .publish_subscribe::<EventMsg>()
            .subscriber_max_buffer_size(16)
            .open_or_create()
            .map_err(|e| err("events service")(&e))?;
        Ok(Self {
            name: session.to_string(),
            node,
            state,
            command,
            events,
        })
    }

    /// Removes the ports of processes that died without cleaning up (killed, crashed), so that
    /// the services' publisher lists say who is really there. iceoryx2 tells a dead node from a
    /// live one by its monitoring token, which the OS releases when the process ends: no timeout
    /// is involved.
    pub fn remove_dead_nodes(&self) {
        let _ = Node::<ipc::Service>::list(self.node.config(), |state| {
            if let NodeState::Dead(view) = state {
                let _ = view.try_remove_stale_resources();
            }
            CallbackProgression::Continue
        });
    }

    /// Whether the command publisher with id `publisher` (from its hello) still exists.
    pub fn command_publisher_alive(&self, publisher: u128) -> bool {
        self.remove_dead_nodes();
        let mut found = false;
        self.command.dynamic_config().list_publishers(|p| {
            found |= p.publisher_id.value() == publisher;
            if found {
                CallbackProgression::Stop
            } else {
                CallbackProgression::Continue
            }
        });
        found
    }

    /// Whether the session has a hardware node (a state publisher), dead ones removed first.
    pub fn hardware_alive(&self) -> bool {
        self.remove_dead_nodes();
        self.state_publishers() > 0
    }

    /// State publishers (hardware nodes) the service lists now.
    pub fn state_publishers(&self) -> usize {
        self.state.dynamic_config().number_of_publishers()
    }
}

/// A `u128` as the two `u64` halves a `#[repr(C)]` message carries (high, low).
pub fn split_id(id: u128) -> [u64; 2] {
    [(id >> 64) as u64, id as u64]
}

/// The `u128` of [`split_id`]'s halves.
pub fn join_id(halves: [u64; 2]) -> u128 {
    (u128::from(halves[0]) << 64) | u128::from(halves[1])
}

/// Publisher of `T` on an opened service.
pub type Pub<T> = Publisher<ipc::Service, T, ()>;
/// Subscriber of `T` on an opened service.
pub type Sub<T> = Subscriber<ipc::Service, T, ()>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iceoryx2_variant_names_become_words() {
        assert_eq!(
            in_words("ExceedsMaxSupportedPublishers"),
            "exceeds max supported publishers"
        );
        assert_eq!(in_words("Foo { bar: Baz }"), "foo bar baz");
    }

    #[test]
    fn session_names_are_checked_before_shared_memory() {
        assert!(check_session_name("run-12-34").is_ok());
        let long = "x".repeat(max_session_len() + 1);
        let e = check_session_name(&long).unwrap_err().to_string();
        assert!(e.contains("bytes long"), "{e}");
        assert!(check_session_name("a/b").is_err());
        assert!(check_session_name("").is_err());
    }

    #[test]
    fn ids_survive_the_split() {
        for id in [
            0u128,
            1,
            u128::MAX,
            0x0123_4567_89ab_cdef_fedc_ba98_7654_3210,
        ] {
            assert_eq!(join_id(split_id(id)), id);
        }
    }
}
