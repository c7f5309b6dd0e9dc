//! The live view as the monitor's source: a small blocking Foxglove WebSocket client on
//! `tungstenite` that subscribes to every advertised channel, also one advertised later (the
//! live view advertises `/solver` when the run first solves).

use super::source::{Sample, SourceError, TelemetrySource};
use serde_json::Value;
use std::collections::HashMap;
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::http::HeaderValue;
use tokio_tungstenite::tungstenite::{self, Message, WebSocket};

/// The subprotocol of the Foxglove WebSocket protocol.
const SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// How long connecting may take.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(3);

/// A connected, subscribed live view.
pub(crate) struct LiveSource {
    ws: WebSocket<TcpStream>,
    robot: String,
    /// Subscription id (the channel id) -> topic.
    topics: HashMap<u32, String>,
}

impl LiveSource {
    /// Connects to the live view at `addr`, reads its greeting and, if it serves `wanted` (any
    /// robot without), subscribes to every channel.
    pub(crate) fn connect(addr: &str, wanted: Option<&str>) -> Result<Self, SourceError> {
        let fail = |message: String| SourceError::Connect {
            addr: addr.to_string(),
            message: format!("{message} (is `upright run --live {addr}` running?)"),
        };
        let socket: SocketAddr = addr
            .parse()
            .map_err(|e| fail(format!("{e}; expected ADDR:PORT such as 127.0.0.1:8765")))?;
        let stream = TcpStream::connect_timeout(&socket, CONNECT_TIMEOUT)
            .map_err(|e| fail(e.to_string()))?;
        stream
            .set_read_timeout(Some(CONNECT_TIMEOUT))
            .map_err(|e| fail(e.to_string()))?;
        let mut request = format!("ws://{addr}")
            .into_client_request()
            .map_err(|e| fail(e.to_string()))?;
        request.headers_mut().insert(
            "sec-websocket-protocol",
            HeaderValue::from_static(SUBPROTOCOL),
        );
        let (mut ws, _) = tungstenite::client(request, stream).map_err(|e| fail(e.to_string()))?;
        let info = read_json(&mut ws).map_err(|e| fail(e.to_string()))?;
        let name = info["name"].as_str().unwrap_or_default();
        let robot = name.strip_prefix("upright ").unwrap_or(name).to_string();
        // Refused before subscribing: a run waiting for a subscriber keeps waiting.
        if let Some(wanted) = wanted.filter(|w| *w != robot) {
            return Err(SourceError::OtherRobot {
                addr: addr.to_string(),
                found: robot,
                wanted: wanted.to_string(),
            });
        }
        let advertise = read_json(&mut ws).map_err(|e| fail(e.to_string()))?;
        let mut source = Self {
            ws,
            robot,
            topics: HashMap::new(),
        };
        source
            .subscribe(&advertise)
            .map_err(|e| fail(e.to_string()))?;
        Ok(source)
    }

    /// Subscribes to every channel `advertise` names (subscription id = channel id).
    fn subscribe(&mut self, advertise: &Value) -> Result<(), tungstenite::Error> {
        let mut subscriptions = Vec::new();
        for channel in advertise["channels"].as_array().into_iter().flatten() {
            let (Some(id), Some(topic)) = (channel["id"].as_u64(), channel["topic"].as_str())
            else {
                continue;
            };
            let Ok(id) = u32::try_from(id) else { continue };
            self.topics.insert(id, topic.to_string());
            subscriptions.push(serde_json::json!({"id": id, "channelId": id}));
        }
        if subscriptions.is_empty() {
            return Ok(());
        }
        let subscribe = serde_json::json!({"op": "subscribe", "subscriptions": subscriptions});
        self.ws.send(Message::text(subscribe.to_string()))
    }
}

/// The next text message as JSON (binary ones before it are skipped).
fn read_json(ws: &mut WebSocket<TcpStream>) -> Result<Value, SourceError> {
    loop {
        match ws.read() {
            Ok(Message::Text(text)) => {
                return serde_json::from_str(text.as_str())
                    .map_err(|e| SourceError::Protocol(format!("a JSON message: {e}")));
            }
            Ok(_) => continue,
            Err(e) => return Err(SourceError::Protocol(e.to_string())),
        }
    }
}

impl TelemetrySource for LiveSource {
    fn robot(&self) -> String {
        self.robot.clone()
    }

    fn next_sample(&mut self, wait: Duration) -> Result<Option<Sample>, SourceError> {
        let _ = self.ws.get_ref().set_read_timeout(Some(wait));
        match self.ws.read() {
            Ok(Message::Binary(frame)) => Ok(self.decode(&frame)),
            Ok(Message::Text(text)) => {
                // A later `advertise` (another op, or text that is not JSON, is ignored).
                let message: Value = serde_json::from_str(text.as_str()).unwrap_or_default();
                if message["op"] == "advertise" && self.subscribe(&message).is_err() {
                    return Err(SourceError::Ended);
                }
                Ok(None)
            }
            Ok(Message::Close(_)) => Err(SourceError::Ended),
            Ok(_) => Ok(None),
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                Ok(None)
            }
            Err(_) => Err(SourceError::Ended),
        }
    }
}

impl LiveSource {
    /// A `messageData` frame: opcode 1, subscription id (u32 LE), log time (u64 LE), JSON.
    fn decode(&self, frame: &[u8]) -> Option<Sample> {
        if frame.len() < 13 || frame[0] != 1 {
            return None;
        }
        let id = u32::from_le_bytes(frame[1..5].try_into().ok()?);
        let topic = self.topics.get(&id)?.clone();
        let message = serde_json::from_slice(&frame[13..]).ok()?;
        Some(Sample { topic, message })
    }
}
