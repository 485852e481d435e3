//! A Foxglove WebSocket client for the live view's tests (`run --live`, `launch --live`): the
//! protocol's own framing, written here from its specification (`foxglove.sdk.v1`, inline
//! schemas, advertise, subscribe, binary message data), not the server's crate.

#![allow(dead_code)] // Each test file uses a different part of this helper.

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::process::{Child, ChildStderr};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// A client's connection.
pub type Socket = WebSocket<MaybeTlsStream<TcpStream>>;

/// Ends the child if the test fails half-way.
pub struct Killed(pub Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The address a live view prints on stderr (`live view: ws://ADDR …`), waited for up to
/// `timeout`; the rest of stderr is passed on to the test's own, so a failure shows it.
pub fn printed_address(stderr: ChildStderr, timeout: Duration) -> String {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(rest) = line.strip_prefix("live view: ws://") {
                let addr = rest.split_whitespace().next().unwrap_or("").to_string();
                let _ = tx.send(addr);
            } else {
                eprintln!("{line}");
            }
        }
    });
    rx.recv_timeout(timeout)
        .expect("the live view prints its address")
}

/// Connects with the protocol's subprotocol and checks the server agreed to it.
pub fn connect(addr: &str) -> Socket {
    let mut req = format!("ws://{addr}").into_client_request().unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, resp) = tungstenite::connect(req).expect("the live view accepts a client");
    assert_eq!(
        resp.headers()
            .get("Sec-WebSocket-Protocol")
            .and_then(|v| v.to_str().ok()),
        Some("foxglove.sdk.v1")
    );
    if let MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    }
    ws
}

/// Topic, channel id and schema name of every advertised channel.
pub fn advertised(ws: &mut Socket) -> Vec<(String, u64, String)> {
    let deadline = Instant::now() + Duration::from_secs(30);
    while Instant::now() < deadline {
        let Message::Text(t) = ws.read().expect("the server speaks") else {
            continue;
        };
        let v: serde_json::Value = serde_json::from_str(&t).unwrap();
        if v["op"] == "advertise" {
            return v["channels"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| {
                    (
                        c["topic"].as_str().unwrap().to_string(),
                        c["id"].as_u64().unwrap(),
                        c["schemaName"].as_str().unwrap().to_string(),
                    )
                })
                .collect();
        }
    }
    panic!("no advertise message");
}

/// The advertised channel of `topic`.
pub fn find<'a>(channels: &'a [(String, u64, String)], topic: &str) -> &'a (String, u64, String) {
    channels
        .iter()
        .find(|c| c.0 == topic)
        .unwrap_or_else(|| panic!("{topic} is not advertised: {channels:?}"))
}

/// Subscribes to channels: `(subscription id, channel id)` pairs.
pub fn subscribe(ws: &mut Socket, subs: &[(u32, u64)]) {
    let subscriptions: Vec<_> = subs
        .iter()
        .map(|(id, ch)| serde_json::json!({"id": id, "channelId": ch}))
        .collect();
    let msg = serde_json::json!({"op": "subscribe", "subscriptions": subscriptions});
    ws.send(Message::text(msg.to_string())).unwrap();
}

/// One message of a subscription.
pub struct Received {
    /// The subscription it came for.
    pub subscription: u32,
    /// Its log time, ns.
    pub log_time: u64,
    /// Its JSON payload.
    pub json: serde_json::Value,
}

/// The next message-data frame; `None` when the server closed the connection.
pub fn next_message(ws: &mut Socket) -> Option<Received> {
    loop {
        // A signal to this process (another test's child exiting) interrupts the read: retry.
        let read = match ws.read() {
            Err(tungstenite::Error::Io(e)) if e.kind() == std::io::ErrorKind::Interrupted => {
                continue;
            }
            Err(
                tungstenite::Error::ConnectionClosed
                | tungstenite::Error::AlreadyClosed
                | tungstenite::Error::Protocol(
                    tungstenite::error::ProtocolError::ResetWithoutClosingHandshake,
                ),
            ) => return None,
            read => read,
        };
        match read.expect("messages keep coming") {
            Message::Binary(b) => {
                // Message data: opcode 1, subscription id (u32 LE), log time (u64 LE), payload.
                assert_eq!(b[0], 1, "a message-data frame");
                return Some(Received {
                    subscription: u32::from_le_bytes(b[1..5].try_into().unwrap()),
                    log_time: u64::from_le_bytes(b[5..13].try_into().unwrap()),
                    json: serde_json::from_slice(&b[13..]).unwrap(),
                });
            }
            Message::Close(_) => return None,
            _ => continue,
        }
    }
}
