//! `cellctl view` on a running cell, through a WebSocket client of the Foxglove
//! protocol written here: every channel is advertised with its schema, and a
//! message of each decodes as its schema says; a client that comes after the cell
//! has gone still gets the map and the structure; a port in use, a bad port and
//! a bad address are refused with a clear error.

use cell_tests::*;
use foxglove::Decode;
use std::collections::BTreeMap;
use std::net::TcpStream;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::Message;

/// A channel as the server advertised it.
#[derive(Debug, Clone)]
struct Advertised {
    topic: String,
    encoding: String,
    schema_name: String,
    schema: String,
}

/// A client of the view: what it was told, and the messages it got by channel.
struct Client {
    ws: tungstenite::WebSocket<TcpStream>,
    channels: BTreeMap<u64, Advertised>,
    /// Subscription id → channel id.
    subscribed: BTreeMap<u32, u64>,
    got: BTreeMap<String, Vec<Vec<u8>>>,
}

impl Client {
    fn connect(address: &str) -> Self {
        let hostport = address.trim_start_matches("ws://");
        let stream = TcpStream::connect(hostport).expect("the view listens");
        stream
            .set_read_timeout(Some(Duration::from_millis(200)))
            .expect("a read timeout");
        let mut req = address.into_client_request().expect("a request");
        req.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            "foxglove.sdk.v1".parse().expect("a header"),
        );
        let (ws, resp) = tungstenite::client(req, stream).expect("a WebSocket handshake");
        assert_eq!(
            resp.headers()
                .get("Sec-WebSocket-Protocol")
                .and_then(|v| v.to_str().ok()),
            Some("foxglove.sdk.v1")
        );
        Self {
            ws,
            channels: BTreeMap::new(),
            subscribed: BTreeMap::new(),
            got: BTreeMap::new(),
        }
    }

    /// Reads what comes until `done` holds (at most `timeout`), subscribing to
    /// every channel as it is advertised.
    fn read_until(&mut self, timeout: Duration, done: impl Fn(&Self) -> bool) -> bool {
        let deadline = Instant::now() + timeout;
        while !done(self) {
            if Instant::now() > deadline {
                return false;
            }
            match self.ws.read() {
                Ok(Message::Text(t)) => self.on_text(&t),
                Ok(Message::Binary(b)) => self.on_binary(&b),
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) => {}
                Err(e) => panic!("the connection failed: {e}"),
            }
        }
        true
    }

    fn on_text(&mut self, text: &str) {
        let v: serde_json::Value = serde_json::from_str(text).expect("JSON from the server");
        if v["op"] != "advertise" {
            return;
        }
        let mut subscriptions = Vec::new();
        for c in v["channels"].as_array().expect("channels") {
            let id = c["id"].as_u64().expect("a channel id");
            let s = |k: &str| c[k].as_str().unwrap_or_default().to_string();
            self.channels.insert(
                id,
                Advertised {
                    topic: s("topic"),
                    encoding: s("encoding"),
                    schema_name: s("schemaName"),
                    schema: s("schema"),
                },
            );
            let sub = self.subscribed.len() as u32 + 1;
            self.subscribed.insert(sub, id);
            subscriptions.push(serde_json::json!({"id": sub, "channelId": id}));
        }
        let msg = serde_json::json!({"op": "subscribe", "subscriptions": subscriptions});
        self.ws
            .send(Message::text(msg.to_string()))
            .expect("subscribe");
    }

    fn on_binary(&mut self, b: &[u8]) {
        // Message data: opcode 1, subscription id (u32), log time (u64), payload.
        if b.first() != Some(&1) || b.len() < 13 {
            return;
        }
        let sub = u32::from_le_bytes([b[1], b[2], b[3], b[4]]);
        let Some(c) = self
            .subscribed
            .get(&sub)
            .and_then(|id| self.channels.get(id))
        else {
            panic!("a message of subscription {sub}, never made");
        };
        self.got
            .entry(c.topic.clone())
            .or_default()
            .push(b[13..].to_vec());
    }

    fn channel(&self, topic: &str) -> Option<&Advertised> {
        self.channels.values().find(|c| c.topic == topic)
    }
}

/// The first message of `topic` decodes as its advertisement says.
fn check_decodes(client: &Client, topic: &str) {
    let c = client.channel(topic).expect("advertised");
    let data = &client.got[topic][0];
    match (c.encoding.as_str(), c.schema_name.as_str()) {
        ("protobuf", "foxglove.Grid") => {
            let g = foxglove::messages::Grid::decode(&data[..]).expect("a Grid");
            assert_eq!((g.column_count, g.data.len()), (32, 32 * 32));
        }
        ("protobuf", "foxglove.SceneUpdate") => {
            let u = foxglove::messages::SceneUpdate::decode(&data[..]).expect("a SceneUpdate");
            assert!(!u.entities.is_empty(), "{topic}");
        }
        ("protobuf", "cell.MapFrame") => {
            let (h, cells) = cell_shared::frames::map_proto::decode(data).expect("a MapFrame");
            assert_eq!(cells.len(), h.width as usize * h.height as usize);
        }
        ("json", _) => {
            let schema: serde_json::Value = serde_json::from_str(&c.schema).expect("JSON Schema");
            let v: serde_json::Value = serde_json::from_slice(data).expect("JSON");
            let validator = jsonschema::validator_for(&schema).expect("a valid schema");
            assert!(validator.is_valid(&v), "{topic}: {v}");
        }
        other => panic!("{topic}: an encoding not expected: {other:?}"),
    }
}

fn start_view(cell: &TestCell, extra: &[&str]) -> (Guarded, String) {
    let ready = cell.dir.join("view.ready");
    let mut cmd = cell.command("cellctl");
    cmd.args(["view", &cell.name, "--port", "0", "--ready"])
        .arg(&ready)
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    let view = Guarded::spawn("cellctl view", cmd);
    let address =
        wait_for(Duration::from_secs(60), || read_ready(&ready)).expect("the view says it serves");
    (view, address)
}

fn read_ready(path: &Path) -> Option<String> {
    let s = std::fs::read_to_string(path).ok()?;
    s.ends_with('\n').then(|| s.trim().to_string())
}

#[test]
fn serves_every_channel_and_keeps_what_comes_once_an_episode() {
    let cell = TestCell::with_cell("view", |c| {
        c.clock.mode = cell_shared::config::ClockMode::Realtime;
        c.scenario.episodes = Some(40);
    });
    let mut watch = cell.watch();
    let mut up = cell.spawn_up(&[]);
    watch.first_episode();
    drop(watch);
    let (mut view, address) = start_view(&cell, &[]);
    assert!(
        address.starts_with("ws://127.0.0.1:"),
        "loopback: {address}"
    );
    let topic = |path: &str| format!("cell/{}/{path}", cell.name);
    let view_channels = [
        "view/map",
        "view/structure",
        "view/bodies",
        "view/plot/tasks",
        "view/plot/motivation",
    ];
    let cell_channels = ["vision/map", "sim/state", "sim/truth", "agent/social"];
    let wanted: Vec<String> = view_channels
        .iter()
        .chain(&cell_channels)
        .map(|p| topic(p))
        .collect();

    let mut live = Client::connect(&address);
    let all = live.read_until(Duration::from_secs(60), |c| {
        wanted.iter().all(|t| c.got.contains_key(t))
    });
    assert!(
        all,
        "a message of every channel; got {:?}",
        live.got.keys().collect::<Vec<_>>()
    );
    // Every channel that carried anything, not only those waited for.
    let carried: Vec<String> = live.got.keys().cloned().collect();
    for t in &carried {
        check_decodes(&live, t);
    }
    assert_eq!(
        live.channel(&topic("view/structure"))
            .map(|c| c.schema_name.as_str()),
        Some("foxglove.SceneUpdate")
    );
    drop(live);

    // The cell goes; a client that comes now still gets what came once.
    let (code, _, err) = cell.cellctl(&["down", &cell.name]);
    assert_eq!(code, 0, "{err}");
    up.wait(Duration::from_secs(60));
    let mut late = Client::connect(&address);
    let kept = [
        topic("view/map"),
        topic("view/structure"),
        topic("view/bodies"),
        topic("sim/truth"),
    ];
    let got = late.read_until(Duration::from_secs(30), |c| {
        kept.iter().all(|t| c.got.contains_key(t))
    });
    assert!(
        got,
        "the map, the structure, the bodies and the truth after the cell went; got {:?}",
        late.got.keys().collect::<Vec<_>>()
    );
    for t in &kept {
        check_decodes(&late, t);
    }
    drop(late);

    view.signal(libc::SIGTERM);
    let status = view.wait(Duration::from_secs(30));
    assert!(status.success(), "{status}: {}", view.stderr_text());
    cell.assert_nothing_left();
}

#[test]
fn a_port_in_use_or_a_bad_address_is_refused_clearly() {
    let cell = TestCell::new("viewbad");
    let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("a port");
    let port = taken.local_addr().expect("its address").port().to_string();
    let (code, _, err) = cell.cellctl(&["view", &cell.name, "--port", &port]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&format!("cannot serve on 127.0.0.1:{port}")),
        "{err}"
    );
    let (code, _, err) = cell.cellctl(&["view", "--port", "70000"]);
    assert_eq!(code, 2);
    assert!(err.contains("--port") && err.contains("70000"), "{err}");
    let (code, _, err) = cell.cellctl(&["view", "--host", "localhost.nowhere"]);
    assert_eq!(code, 2);
    assert!(err.contains("--host"), "{err}");
    drop(taken);
    cell.assert_nothing_left();
}
