//! The server against a client of this crate's own websocket library: subscriptions filter
//! the channels, and a client that subscribes late gets the current safety state first.

use super::{LiveOptions, LiveServer};
use crate::log::{CycleRecord, LogLayout, RecordTee};
use futures_util::{SinkExt, StreamExt};
use std::sync::atomic::AtomicBool;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::http::HeaderValue;
use tokio_tungstenite::tungstenite::Message;
use upright_core::TripReason;

/// Connects to `port`, subscribes to channel 5 (`/safety`) as subscription 7 and returns every
/// binary frame until the server closes.
fn safety_watcher(port: u16) -> std::thread::JoinHandle<Vec<Vec<u8>>> {
    std::thread::spawn(move || {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .expect("runtime");
        runtime.block_on(async move {
            let mut request = format!("ws://127.0.0.1:{port}")
                .into_client_request()
                .expect("request");
            request.headers_mut().insert(
                "sec-websocket-protocol",
                HeaderValue::from_static("foxglove.websocket.v1"),
            );
            let (mut ws, _) = tokio_tungstenite::connect_async(request)
                .await
                .expect("connect");
            let subscribe = r#"{"op":"subscribe","subscriptions":[{"id":7,"channelId":5}]}"#;
            ws.send(Message::text(subscribe)).await.expect("subscribe");
            let mut frames = Vec::new();
            while let Some(Ok(message)) = ws.next().await {
                if let Message::Binary(b) = message {
                    frames.push(b.to_vec());
                }
            }
            frames
        })
    })
}

#[test]
fn a_late_subscriber_gets_its_channels_only_and_the_current_safety_state_first() {
    let options = LiveOptions {
        addr: "127.0.0.1:0".parse().expect("addr"),
        wait_clients: 1,
        backlog: 100,
        read_only: false,
    };
    let (server, mut tap, _) =
        LiveServer::start(&options, &LogLayout::default(), None).expect("start");
    let tripped = CycleRecord {
        trip: Some(TripReason::EStop),
        ..CycleRecord::default()
    };
    // Before anyone listens: the trip happens, nothing is sent.
    tap.offer(&CycleRecord::default());
    tap.offer(&tripped);
    while server.records() < 2 {
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let watcher = safety_watcher(server.addr().port());
    assert!(server.wait_for_clients(1, &AtomicBool::new(false)));
    for cycle in 2..5 {
        tap.offer(&CycleRecord { cycle, ..tripped });
    }
    let summary = server.finish();
    let frames = watcher.join().expect("watcher");
    // One /safety message (the state as it is, the trip), on subscription 7: no other channel.
    assert_eq!(frames.len(), 1, "{frames:?}");
    let frame = &frames[0];
    assert_eq!(frame[0], 1);
    assert_eq!(u32::from_le_bytes(frame[1..5].try_into().expect("id")), 7);
    let payload: serde_json::Value = serde_json::from_slice(&frame[13..]).expect("json");
    assert_eq!(payload["tripped"], true);
    assert_eq!(payload["cycle"], 2);
    assert_eq!(summary.records, 5);
    assert_eq!(summary.clients.len(), 1);
    assert_eq!((summary.clients[0].offered, summary.lost()), (1, 0));
}
