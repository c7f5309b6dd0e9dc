//! The Foxglove WebSocket protocol messages the live server sends and reads, built with the
//! official `foxglove` crate's v1 protocol types.

use crate::log::{channel_schema, LogLayout, SOLVER_TOPIC, TOPICS};
use foxglove::ws_protocol::client::ClientMessage;
use foxglove::ws_protocol::parameter::Parameter;
use foxglove::ws_protocol::schema::Schema;
use foxglove::ws_protocol::server::server_info::Capability;
use foxglove::ws_protocol::server::{Advertise, Channel, MessageData, ServerInfo};
use foxglove::ws_protocol::{BinaryMessage, JsonMessage};
use tokio_tungstenite::tungstenite::Message;

/// The subprotocol a client asks for in its handshake.
pub(crate) const SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// The channel id of `TOPICS[index]` (ids start at 1).
pub(crate) fn channel_id(index: usize) -> u64 {
    index as u64 + 1
}

/// The `serverInfo` message: the server's name, and the `parameters` capability unless it is
/// read-only.
pub(crate) fn server_info(robot: &str, parameters: bool) -> String {
    let info = ServerInfo::new(format!("upright {robot}"));
    let info = if parameters {
        info.with_capabilities([Capability::Parameters])
    } else {
        info
    };
    info.to_string()
}

/// The `advertise` message: every per-cycle channel with the log's JSON schema, and
/// `/solver` after them if `solver`.
pub(crate) fn advertise(layout: &LogLayout, solver: bool) -> Result<String, String> {
    let mut channels = TOPICS
        .iter()
        .enumerate()
        .map(|(index, topic)| channel(channel_id(index), topic, layout))
        .collect::<Result<Vec<_>, _>>()?;
    if solver {
        channels.push(channel(SOLVER_CHANNEL, SOLVER_TOPIC, layout)?);
    }
    Ok(Advertise::new(channels).to_string())
}

/// The channel id of `/solver`, after the per-cycle ones.
pub(crate) const SOLVER_CHANNEL: u64 = TOPICS.len() as u64 + 1;

/// The `advertise` message of `/solver` alone: the server sends it when the run first solves,
/// as the log adds the channel with its first solve.
pub(crate) fn advertise_solver(layout: &LogLayout) -> Result<String, String> {
    let solver = channel(SOLVER_CHANNEL, SOLVER_TOPIC, layout)?;
    Ok(Advertise::new([solver]).to_string())
}

/// Channel `id` of `topic`, with the log's JSON schema of its fields in `layout`.
fn channel(id: u64, topic: &str, layout: &LogLayout) -> Result<Channel<'static>, String> {
    let schema = channel_schema(topic, &layout.fields(topic));
    Channel::builder(id, topic.to_string(), "json")
        .with_schema(Schema::new(
            schema.name,
            "jsonschema",
            schema.text.into_bytes(),
        ))
        .build()
        .map_err(|e| format!("{topic}: {e}"))
}

/// A binary `messageData` frame for subscription `subscription` stamped `t_ns`.
pub(crate) fn message_data(subscription: u32, t_ns: u64, payload: &[u8]) -> Message {
    Message::Binary(
        MessageData::new(subscription, t_ns, payload)
            .to_bytes()
            .into(),
    )
}

/// What a client asked for.
pub(crate) enum Request {
    /// Subscriptions (id, channel id) to add.
    Subscribe(Vec<(u32, u64)>),
    /// Subscription ids to end.
    Unsubscribe(Vec<u32>),
    /// `getParameters`: names (empty: all) and the request id.
    GetParameters(Vec<String>, Option<String>),
    /// `setParameters`: the values and the request id.
    SetParameters(Vec<Parameter>, Option<String>),
    /// Anything else: ignored (clients cannot publish or call services).
    Other,
}

/// Reads a client's message.
pub(crate) fn request(message: &Message) -> Request {
    match ClientMessage::try_from(message) {
        Ok(ClientMessage::Subscribe(s)) => Request::Subscribe(
            s.subscriptions
                .iter()
                .map(|s| (s.id, s.channel_id))
                .collect(),
        ),
        Ok(ClientMessage::Unsubscribe(u)) => Request::Unsubscribe(u.subscription_ids),
        Ok(ClientMessage::GetParameters(g)) => Request::GetParameters(g.parameter_names, g.id),
        Ok(ClientMessage::SetParameters(s)) => Request::SetParameters(s.parameters, s.id),
        _ => Request::Other,
    }
}
