//! The server against a client of this crate's own websocket library: subscriptions filter
//! the channels, a client that subscribes late gets the current safety state first, and
//! `/solver` is advertised once to each client, in its greeting or when the run first solves.

use super::{LiveOptions, LiveServer};
use crate::log::{CycleRecord, LogLayout, RecordTee};
use futures_util::{SinkExt, StreamExt};
use std::sync::atomic::AtomicBool;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::http::HeaderValue;
use tokio_tungstenite::tungstenite::Message;
use upright_core::TripReason;

/// A Foxglove client connected to the server on `port`.
async fn connect(
    port: u16,
) -> tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>> {
    let mut request = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .expect("request");
    request.headers_mut().insert(
        "sec-websocket-protocol",
        HeaderValue::from_static("foxglove.websocket.v1"),
    );
    let (ws, _) = tokio_tungstenite::connect_async(request)
        .await
        .expect("connect");
    ws
}

/// Connects to `port`, subscribes to channel 5 (`/safety`) as subscription 7 and returns every
/// binary frame until the server closes.
fn safety_watcher(port: u16) -> std::thread::JoinHandle<Vec<Vec<u8>>> {
    std::thread::spawn(move || {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .expect("runtime");
        runtime.block_on(async move {
            let mut ws = connect(port).await;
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
        solver: false,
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

/// Connects to `port`; subscribes to channel 4 (`/timing`) at once if `early`; waits for the
/// `/solver` advertisement (in the greeting or after it); subscribes to channel 6 (`/solver`)
/// as subscription 3, raising `got` at its first frame; returns the texts and the `/solver`
/// frames until the server closes.
fn solver_watcher(
    port: u16,
    early: bool,
    got: std::sync::Arc<AtomicBool>,
) -> std::thread::JoinHandle<(Vec<String>, Vec<Vec<u8>>)> {
    std::thread::spawn(move || {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .expect("runtime");
        runtime.block_on(async move {
            let mut ws = connect(port).await;
            let (mut texts, mut frames) = (Vec::<String>::new(), Vec::new());
            while texts.len() < 2 {
                if let Some(Ok(Message::Text(t))) = ws.next().await {
                    texts.push(t.to_string());
                }
            }
            if early {
                let timing = r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":4}]}"#;
                ws.send(Message::text(timing)).await.expect("subscribe");
            }
            while !texts.iter().any(|t| t.contains("/solver")) {
                if let Some(Ok(Message::Text(t))) = ws.next().await {
                    texts.push(t.to_string());
                }
            }
            let subscribe = r#"{"op":"subscribe","subscriptions":[{"id":3,"channelId":6}]}"#;
            ws.send(Message::text(subscribe)).await.expect("subscribe");
            while let Some(Ok(message)) = ws.next().await {
                match message {
                    Message::Binary(b) if b[1..5] == 3u32.to_le_bytes() => {
                        frames.push(b.to_vec());
                        got.store(true, std::sync::atomic::Ordering::Release);
                    }
                    Message::Text(t) => texts.push(t.to_string()),
                    _ => {}
                }
            }
            (texts, frames)
        })
    })
}

/// A solve of `iterations` at `cycle` (a fallback above 100 iterations).
fn solved(cycle: u64, iterations: u32) -> CycleRecord {
    CycleRecord {
        cycle,
        solver: Some(crate::log::SolverSample {
            iterations,
            primal_residual: 1e-6,
            dual_residual: 2e-6,
            fallback: iterations > 100,
        }),
        ..CycleRecord::default()
    }
}

/// The (cycle, iterations, fallback) of `/solver` frames.
fn solves(frames: &[Vec<u8>]) -> Vec<(u64, u64, bool)> {
    frames
        .iter()
        .map(|f| {
            let m: serde_json::Value = serde_json::from_slice(&f[13..]).expect("json");
            let n = |k: &str| m[k].as_u64().expect(k);
            (n("cycle"), n("iterations"), m["fallback"] == true)
        })
        .collect()
}

fn read_only() -> LiveOptions {
    LiveOptions {
        addr: "127.0.0.1:0".parse().expect("addr"),
        wait_clients: 1,
        backlog: 100,
        read_only: true,
        solver: false,
    }
}

/// Offers solves from cycle `from` on until `got` is raised; the next cycle.
fn offer_until(tap: &mut super::LiveTap, got: &AtomicBool, from: u64) -> u64 {
    let mut cycle = from;
    while !got.load(std::sync::atomic::Ordering::Acquire) {
        tap.offer(&solved(cycle, 7));
        cycle += 1;
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    cycle
}

#[test]
fn a_client_that_comes_after_the_first_solve_is_greeted_with_solver() {
    let (server, mut tap, _) =
        LiveServer::start(&read_only(), &LogLayout::default(), None).expect("start");
    tap.offer(&CycleRecord::default());
    tap.offer(&solved(1, 12));
    while server.records() < 2 {
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let got = std::sync::Arc::new(AtomicBool::new(false));
    let watcher = solver_watcher(server.addr().port(), false, got.clone());
    tap.offer(&solved(2, 150));
    let end = offer_until(&mut tap, &got, 3);
    tap.offer(&solved(end, 150));
    server.finish();
    let (texts, frames) = watcher.join().expect("watcher");
    // serverInfo, then one advertisement of the per-cycle channels and /solver; no other.
    assert_eq!(texts.len(), 2, "{texts:?}");
    let advertise: serde_json::Value = serde_json::from_str(&texts[1]).expect("json");
    assert_eq!(advertise["op"], "advertise");
    let channels: Vec<(u64, &str)> = advertise["channels"]
        .as_array()
        .expect("channels")
        .iter()
        .map(|c| {
            (
                c["id"].as_u64().expect("id"),
                c["topic"].as_str().expect("topic"),
            )
        })
        .collect();
    assert_eq!(
        channels,
        [
            (1, "/sensors"),
            (2, "/estimate"),
            (3, "/command"),
            (4, "/timing"),
            (5, "/safety"),
            (6, "/solver")
        ]
    );
    let got = solves(&frames);
    assert_eq!(got.last(), Some(&(end, 150, true)), "{got:?}");
    assert!(
        got.iter().all(|s| s.0 >= 2),
        "nothing from before it came: {got:?}"
    );
}

#[test]
fn a_client_there_before_the_first_solve_gets_solver_advertised_once_after_its_greeting() {
    let (server, mut tap, _) =
        LiveServer::start(&read_only(), &LogLayout::default(), None).expect("start");
    let got = std::sync::Arc::new(AtomicBool::new(false));
    let watcher = solver_watcher(server.addr().port(), true, got.clone());
    // Subscribed to /timing: the client is there, and nothing has solved yet.
    assert!(server.wait_for_clients(1, &AtomicBool::new(false)));
    let end = offer_until(&mut tap, &got, 0);
    tap.offer(&solved(end, 101));
    server.finish();
    let (texts, frames) = watcher.join().expect("watcher");
    let advertised: Vec<usize> = (0..texts.len())
        .filter(|&i| texts[i].contains("/solver"))
        .collect();
    assert_eq!(advertised, [2], "once, after the greeting: {texts:?}");
    assert_eq!(solves(&frames).last(), Some(&(end, 101, true)));
}
