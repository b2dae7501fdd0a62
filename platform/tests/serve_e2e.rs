//! End to end: a real `platform serve` process, real WebSocket clients over real sockets.
//! Mode change round trip with the ack lifecycle, roles, authority hand-over, the link-loss
//! watchdog, every kind of bad input, replay beside live telemetry with seek, the favicon.

mod common;

use common::{Client, Platform, start, start_in, start_with, tmp};
use serde_json::{Value, json};
use std::net::TcpStream;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};
use tungstenite::Message;

#[test]
fn mode_change_round_trip_with_ack_lifecycle() {
    let p = start("modes", 30.0);
    let mut c = Client::connect(&p);
    let hello = c.of_type(5.0, "hello");
    println!("hello: role {}, session {}", hello["role"], hello["session_id"]);
    assert_eq!(hello["role"], "viewer");
    c.operator(&p);
    c.send(json!({"type": "command", "id": 7, "command": {"command": "set_mode", "mode": "rw"}}));
    let t0 = Instant::now();
    c.ack(7, "received");
    c.ack(7, "accepted");
    c.ack(7, "completed");
    println!("set_mode rw: received → accepted → completed in {:.2} s", t0.elapsed().as_secs_f64());
    assert_eq!(c.mode(), "rw");
    let tel = c.of_type(5.0, "telemetry");
    assert!(tel["frame"]["commands"]["gimbal_lock"].as_array().is_some_and(|a| a.iter().all(|l| l == true)));
    c.send(json!({"type": "history"}));
    let h = c.of_type(5.0, "history");
    println!("history: {}", h["entries"]);
    assert_eq!(h["entries"][0]["status"], "completed");
    // CMG from RW with the wheels near rest: the platform sequences it (spin-up in RW, gimbal
    // slew), and the ack completes only when the sequence ends in CMG, not on the way.
    c.send(json!({"type": "command", "id": 8, "command": {"command": "set_mode", "mode": "cmg"}}));
    c.ack(8, "accepted");
    let seq = c.until(10.0, "the sequence towards cmg", |v| {
        v["type"] == "telemetry" && v["frame"]["sequence"]["target"] == "cmg"
    });
    println!(
        "cmg accepted: mode {} while {} (target {})",
        seq["frame"]["mode"], seq["frame"]["sequence"]["phase"], seq["frame"]["sequence"]["target"]
    );
    let t0 = seq["frame"]["t_s"].as_f64().unwrap_or(0.0);
    // Heartbeats meanwhile, as a ground station sends them (the link watchdog).
    let mut done = None;
    for _ in 0..50 {
        c.send(json!({"type": "heartbeat"}));
        done = c.try_until(2.0, |v| {
            v["type"] == "ack" && v["id"] == 8 && (v["status"] == "completed" || v["status"] == "failed")
        });
        if done.is_some() {
            break;
        }
    }
    let done = done.expect("ack 8 completed or failed within 100 s");
    let tel = c.of_type(5.0, "telemetry");
    let t1 = tel["frame"]["t_s"].as_f64().unwrap_or(0.0);
    println!(
        "set_mode cmg: {} after about {:.1} s of rig time; mode now {}",
        done["status"],
        t1 - t0,
        tel["frame"]["mode"]
    );
    assert_eq!(done["status"], "completed", "{done}");
    assert_eq!(tel["frame"]["mode"], "cmg");
    // A refused command: thrusters without the confirmation.
    c.send(json!({"type": "command", "id": 9, "command": {"command": "set_mode", "mode": "thrusters"}}));
    let r = c.ack(9, "rejected");
    println!("thrusters refused: {}", r["reason"]);
    assert!(r["reason"].as_str().is_some_and(|s| s.contains("confirm")));
    assert_eq!(c.mode(), "cmg");
}

#[test]
fn roles_and_authority_hand_over() {
    let p = start("roles", 30.0);
    let mut viewer = Client::connect(&p);
    viewer.of_type(5.0, "hello");
    viewer.send(json!({"type": "command", "id": 1, "command": {"command": "safe"}}));
    let r = viewer.ack(1, "rejected");
    println!("viewer: {}", r["reason"]);
    assert!(r["reason"].as_str().is_some_and(|s| s.contains("viewers cannot command")));
    viewer.send(json!({"type": "authenticate", "token": "not-the-token-at-all"}));
    println!("wrong token: {}", viewer.error());
    viewer.send(json!({"type": "request_authority"}));
    println!("viewer authority: {}", viewer.error());

    let mut a = Client::connect(&p);
    a.operator(&p);
    let mut b = Client::connect(&p);
    b.send(json!({"type": "authenticate", "token": p.token}));
    b.until(5.0, "operator hello", |v| v["type"] == "hello" && v["role"] == "operator");
    b.send(json!({"type": "request_authority"}));
    let e = b.error();
    println!("b asks: {e}");
    assert!(e.contains("take_over"));
    b.send(json!({"type": "command", "id": 2, "command": {"command": "set_mode", "mode": "rw"}}));
    assert!(b.ack(2, "rejected")["reason"].as_str().is_some_and(|s| s.contains("held by")));
    b.send(json!({"type": "request_authority", "take_over": true}));
    let holder = b.until(5.0, "authority to b", |v| v["type"] == "authority" && v["holder"].is_string());
    let name = holder["holder"].as_str().unwrap_or_default().to_string();
    let seen = a.until(5.0, "authority change seen by a", |v| v["type"] == "authority" && v["holder"] == name.as_str());
    println!("a sees the hand-over to {}", seen["holder"]);
    a.send(json!({"type": "command", "id": 3, "command": {"command": "set_mode", "mode": "rw"}}));
    assert!(a.ack(3, "rejected")["reason"].as_str().is_some_and(|s| s.contains("held by")));
    b.send(json!({"type": "command", "id": 4, "command": {"command": "set_mode", "mode": "rw"}}));
    b.ack(4, "accepted");
    viewer.send(json!({"type": "history"}));
    let h = viewer.of_type(5.0, "history");
    let n = h["entries"].as_array().map_or(0, |e| e.len());
    println!("history seen by the viewer: {n} entries");
    assert!(n >= 1);
}

#[test]
fn watchdog_goes_safe_when_the_operator_goes_quiet() {
    let p = start("watchdog", 1.0);
    let mut op = Client::connect(&p);
    op.operator(&p);
    op.send(json!({"type": "command", "id": 1, "command": {"command": "set_mode", "mode": "rw"}}));
    op.ack(1, "accepted");
    let mut viewer = Client::connect(&p);
    viewer.of_type(5.0, "hello");
    drop(op); // the operator's link is lost
    let e = viewer.until(10.0, "watchdog event", |v| {
        v["type"] == "event" && v["event"]["message"].as_str().is_some_and(|m| m.contains("watchdog"))
    });
    println!("event: {}", e["event"]["message"]);
    viewer.until(5.0, "safe mode", |v| v["type"] == "telemetry" && v["frame"]["mode"] == "safe");
}

#[test]
fn bad_input_is_answered_and_changes_nothing() {
    let p = start("bad", 30.0);
    let mut other = Client::connect(&p);
    other.send(json!({"type": "subscribe", "rate_hz": 5.0}));
    let mut c = Client::connect(&p);
    c.operator(&p);
    let cases: Vec<(&str, String, &str)> = vec![
        ("invalid JSON", "{\"type\": \"heartbeat\"".into(), "invalid message"),
        ("unknown type", json!({"type": "warp"}).to_string(), "unknown variant"),
        ("unknown field", json!({"type": "subscribe", "rate_hz": 5.0, "extra": 1}).to_string(), "unknown field"),
        ("wrong type", json!({"type": "subscribe", "rate_hz": "fast"}).to_string(), "invalid type"),
        ("out of range number", "{\"type\": \"subscribe\", \"rate_hz\": 1e999}".into(), "invalid message"),
        ("rate out of range", json!({"type": "subscribe", "rate_hz": 1000.0}).to_string(), "rate_hz"),
        (
            "unknown mode",
            json!({"type": "command", "id": 5, "command": {"command": "set_mode", "mode": "warp"}}).to_string(),
            "unknown variant",
        ),
        (
            "bad speed",
            json!({"type": "replay_control", "control": {"action": "speed", "factor": 1000.0}}).to_string(),
            "speed",
        ),
        ("path in session", json!({"type": "replay_open", "session": "../../etc/passwd"}).to_string(), "file name"),
    ];
    for (what, text, expect) in &cases {
        c.send_raw(Message::text(text.clone()));
        let e = c.error();
        println!("{what}: {e}");
        assert!(e.contains(expect), "{what}: {e}");
        c.alive();
    }
    // Gains that break Eq. 11's condition: the flight software rejects them with the reason.
    c.send(json!({"type": "command", "id": 9, "command": {"command": "set_gains", "gains": {"gp": [6.3, 6.3, 12.0], "gr": [5.0, 5.0, 8.0], "gamma": 5.0}}}));
    let r = c.ack(9, "rejected");
    println!("bad gains: {}", r["reason"]);
    assert!(r["reason"].as_str().is_some_and(|s| s.contains("2 * gamma")));
    // Thruster mode without confirmation.
    c.send(json!({"type": "command", "id": 10, "command": {"command": "set_mode", "mode": "thrusters"}}));
    assert!(c.ack(10, "rejected")["reason"].as_str().is_some_and(|s| s.contains("confirm")));
    c.send_raw(Message::binary(vec![1u8, 2, 3]));
    println!("binary: {}", c.error());
    assert_eq!(c.mode(), "idle", "nothing changed");
    // A flood is answered with a rate-limit error.
    for _ in 0..100 {
        c.send(json!({"type": "heartbeat"}));
    }
    let e = c.error();
    println!("flood: {e}");
    assert!(e.contains("rate limit"));
    std::thread::sleep(Duration::from_secs(3));
    c.alive();
    // An over-long frame closes that one connection with 1009; the platform and others carry on.
    let mut big = Client::connect(&p);
    big.send_raw(Message::text(format!("{{\"type\":\"heartbeat\",\"pad\":\"{}\"}}", "x".repeat(70_000))));
    let code = big.close_frame(5.0);
    println!("over-long frame: close {code:?}");
    assert_eq!(code.map(|c| c.0), Some(1009));
    // A hostile 16 MiB frame: answered the same way, with its reason, not dropped (close 1005).
    let mut huge = Client::connect(&p);
    huge.send_raw(Message::text(format!("{{\"type\":\"heartbeat\",\"pad\":\"{}\"}}", "x".repeat(16 << 20))));
    let code = huge.close_frame(10.0);
    println!("16 MiB frame: close {code:?}");
    assert_eq!(code.as_ref().map(|c| c.0), Some(1009));
    assert!(code.is_some_and(|c| c.1.contains("byte limit")), "the reason names the limit");
    other.of_type(5.0, "telemetry");
    c.alive();
}

/// `platform run` of the experiment `toml` (named `name`, with more arguments `extra`) into
/// `dir/sessions`; the session's file name.
fn run_experiment(dir: &Path, name: &str, toml: &str, extra: &[&std::ffi::OsStr]) -> String {
    let exp = dir.join(format!("{name}.toml"));
    std::fs::write(&exp, toml).expect("experiment");
    let out = dir.join("sessions");
    let st = Command::new(env!("CARGO_BIN_EXE_platform"))
        .args(["run", "--quiet", "--experiment"])
        .arg(&exp)
        .args(extra)
        .arg("--out")
        .arg(&out)
        .status()
        .expect("run");
    assert!(st.success());
    std::fs::read_dir(&out)
        .expect("dir")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .find(|f| f.starts_with(&format!("{name}-")))
        .expect("the session file")
}

fn record_session(dir: &Path) -> String {
    run_experiment(
        dir,
        "replayme",
        "name = \"replayme\"\nduration_s = 6.0\n[initial]\neuler_deg = [5.0, 0.0, 0.0]\ngimbal_deg = [90.0, 90.0, 90.0, 90.0]\n[[at]]\nt_s = 0.0\ndo = { command = \"set_mode\", mode = \"rw\" }\n",
        &[],
    )
}

#[test]
fn replay_lists_opens_seeks_and_plays_marked_frames() {
    let dir = tmp("replay");
    std::fs::write(dir.join("link.toml"), include_str!("../../assets/link.toml")).expect("link.toml");
    let name = record_session(&dir);
    let p = start_in(dir);
    let mut c = Client::connect(&p);
    c.operator(&p);
    c.send(json!({"type": "list_sessions"}));
    let s = c.of_type(5.0, "sessions");
    println!("sessions: {}", s["sessions"]);
    let entry =
        s["sessions"].as_array().and_then(|a| a.iter().find(|e| e["name"] == name.as_str()).cloned()).expect("listed");
    assert!((entry["duration_s"].as_f64().unwrap_or(0.0) - 6.0).abs() < 0.01);
    c.send(json!({"type": "replay_open", "session": name}));
    let r = c.of_type(5.0, "replay");
    println!("opened: {r}");
    // The frame at the start follows the state at once: nothing live is shown as the replay.
    let f = c.until(5.0, "replayed frame at open", |v| v["type"] == "telemetry" && v["replay"] == true);
    let t_open = f["frame"]["t_s"].as_f64().unwrap_or(-1.0);
    println!("frame at open: t = {t_open} s (position {})", r["t_s"]);
    assert!((t_open - r["t_s"].as_f64().unwrap_or(0.0)).abs() <= 0.0051, "frame at open {t_open} s");
    // Live telemetry goes on while replaying.
    let live = c.until(5.0, "live frame during replay", |v| v["type"] == "telemetry" && v["replay"] == false);
    println!("live frame during replay: t = {} s, mode {}", live["frame"]["t_s"], live["frame"]["mode"]);
    // A seek lands within one recorded frame of where it was asked, and shows that frame (the
    // derived frames are recorded every 4th tick, `recorder.derived_every_ticks`: 20 ms).
    let frame_s = 4.0 * 0.005 + 1e-4;
    for want in [3.0, 1.234, 4.9999] {
        c.send(json!({"type": "replay_control", "control": {"action": "seek", "t_s": want}}));
        let r = c.of_type(5.0, "replay");
        let f = c.until(5.0, "frame after seek", |v| v["type"] == "telemetry" && v["replay"] == true);
        let (pos, t) = (r["t_s"].as_f64().unwrap_or(-1.0), f["frame"]["t_s"].as_f64().unwrap_or(-1.0));
        println!("seek {want} s: position {pos} s, frame shown {t} s, error {:.4} s", (t - want).abs());
        assert!((pos - want).abs() < 1e-9, "position {pos} after a seek to {want}");
        assert!((t - want).abs() <= frame_s, "frame at {t} s after a seek to {want} s: more than one frame off");
    }
    c.send(json!({"type": "replay_control", "control": {"action": "seek", "t_s": 1.0}}));
    c.of_type(5.0, "replay");
    c.send(json!({"type": "replay_control", "control": {"action": "speed", "factor": 2.0}}));
    c.of_type(5.0, "replay");
    c.send(json!({"type": "replay_control", "control": {"action": "play"}}));
    // Two seconds of play at 2x and 20 Hz: the replay pacing leaves out 9 of 10 frames, which
    // is not loss (no `dropped`); the state (position) comes at least every 0.1 s, so the
    // position shown is never further than that from the frame displayed.
    let (mut states, mut replayed, mut live, mut dropped) = (Vec::new(), Vec::new(), 0u32, 0u64);
    let end = Instant::now() + Duration::from_secs(2);
    while Instant::now() < end {
        let v = c.until(5.0, "replay traffic", |v| v["type"] != "history");
        match v["type"].as_str() {
            Some("replay") if v["playing"] == true => states.push(v["t_s"].as_f64().unwrap_or(0.0)),
            Some("telemetry") if v["replay"] == true => replayed.push(v["frame"]["t_s"].as_f64().unwrap_or(0.0)),
            Some("telemetry") => live += 1,
            Some("dropped") => dropped += v["frames"].as_u64().unwrap_or(0),
            _ => {}
        }
    }
    let gaps: Vec<f64> = states.windows(2).map(|w| w[1] - w[0]).collect();
    let within = gaps.iter().filter(|g| **g <= 2.0 * (0.1 + 0.03)).count();
    let max_gap = gaps.iter().copied().fold(0.0, f64::max);
    println!(
        "2 s of play at 2x: {} replayed frames ({:.2}..{:.2} s), {} states (largest step {max_gap:.3} s of replay time, {within}/{} within 0.26 s), {live} live frames, {dropped} reported dropped",
        replayed.len(),
        replayed.first().copied().unwrap_or(0.0),
        replayed.last().copied().unwrap_or(0.0),
        states.len(),
        gaps.len()
    );
    assert!(replayed.len() >= 10, "replay frames flow");
    assert!(replayed.windows(2).all(|w| w[1] > w[0]), "replay frames in time order");
    assert!(live >= 10, "live frames flow beside the replay");
    assert_eq!(dropped, 0, "frames left out by replay pacing are not reported as dropped");
    assert!(states.len() >= 5 && within * 10 >= gaps.len() * 9, "position updates at least every 0.1 s of wall time");
    // Only safe and abort act on the live rig while replaying; anything else is refused.
    c.send(json!({"type": "command", "id": 1, "command": {"command": "set_mode", "mode": "rw"}}));
    let r = c.ack(1, "rejected");
    println!("set_mode while replaying: {}", r["reason"]);
    assert!(r["reason"].as_str().is_some_and(|s| s.contains("replay") && s.contains("safe and abort")));
    c.send(json!({"type": "command", "id": 2, "command": {"command": "safe"}}));
    c.ack(2, "accepted");
    c.ack(2, "completed");
    println!("safe while replaying: accepted and completed on the live rig");
    c.send(json!({"type": "range_query", "session": name, "field": "health.tilt_rad", "t0_s": 0.0, "t1_s": 6.0, "buckets": 6,
        "fields": ["wheel_speed_rad_s.0", "attitude.euler_rad.0"]}));
    let q = c.of_type(10.0, "range");
    println!("tilt per second: {}", q["buckets"]);
    let b = q["buckets"].as_array().expect("buckets");
    assert_eq!(b.len(), 6);
    assert!(
        b[0]["max"].as_f64().unwrap_or(0.0) > b[5]["max"].as_f64().unwrap_or(1.0),
        "the tilt falls as the platform levels"
    );
    let more: Vec<String> =
        (0..2).map(|_| c.of_type(10.0, "range")["field"].as_str().unwrap_or_default().to_string()).collect();
    println!("then: {more:?}");
    assert_eq!(more, ["wheel_speed_rad_s.0", "attitude.euler_rad.0"], "one range message per field, in order");
    c.send(json!({"type": "replay_close"}));
    c.of_type(5.0, "hello");
    c.until(5.0, "live frame", |v| v["type"] == "telemetry" && v["replay"] == false);
}

/// One HTTP/1.1 request (`Connection: close`) with extra header lines; the status line, the
/// headers (names lower-cased) and the body.
fn http(port: u16, method: &str, path: &str, headers: &[&str]) -> (String, Vec<(String, String)>, Vec<u8>) {
    use std::io::{Read, Write};
    let mut s = TcpStream::connect(("127.0.0.1", port)).expect("connect");
    let mut req = format!("{method} {path} HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n");
    for h in headers {
        req.push_str(h);
        req.push_str("\r\n");
    }
    req.push_str("\r\n");
    s.write_all(req.as_bytes()).expect("request");
    let mut reply = Vec::new();
    s.read_to_end(&mut reply).expect("reply");
    let end = reply.windows(4).position(|w| w == b"\r\n\r\n").expect("end of headers");
    let head = String::from_utf8_lossy(&reply[..end]).to_string();
    let mut lines = head.lines();
    let status = lines.next().unwrap_or_default().to_string();
    let headers = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    (status, headers, reply[end + 4..].to_vec())
}

fn header<'a>(headers: &'a [(String, String)], name: &str) -> Option<&'a str> {
    headers.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
}

/// Session files are streamed by tower-http: a Range request gets exactly its bytes (206), the
/// ETag makes a repeat a 304, CORS lets a web viewer on another origin (Foxglove) read it, names
/// outside the folder are refused, and with `max_concurrent_downloads = 2` a third download while
/// two are streaming is told to come back (503, Retry-After); once they end, it is served.
#[test]
fn session_files_stream_with_ranges_etags_and_a_download_limit() {
    use std::io::{Read, Write};
    let dir = tmp("files");
    let link =
        include_str!("../../assets/link.toml").replace("max_concurrent_downloads = 8", "max_concurrent_downloads = 2");
    std::fs::write(dir.join("link.toml"), link).expect("link.toml");
    // 32 MiB: more than loopback's socket buffers hold, so a client that stops reading keeps
    // its download streaming (and its permit held).
    let bytes: Vec<u8> = (0..32u64 << 20).map(|i| ((i * 2_654_435_761) >> 13) as u8).collect();
    std::fs::write(dir.join("sessions/big.mcap"), &bytes).expect("file");
    let web = dir.join("web");
    std::fs::create_dir_all(&web).expect("web");
    std::fs::write(web.join("index.html"), "<!doctype html><title>ground</title>").expect("index");
    std::fs::write(web.join("index.html.gz"), b"\x1f\x8bnot-really-gzip").expect("gz");
    std::fs::write(web.join("index.html.br"), b"not-really-brotli").expect("br");
    let web_arg = web.to_string_lossy().to_string();
    let p = start_with(dir, &["--web", &web_arg]);

    let (status, h, body) = http(p.port, "GET", "/sessions/big.mcap", &["Range: bytes=1000-1999"]);
    println!("Range 1000-1999: {status}, content-range {:?}, {} bytes", header(&h, "content-range"), body.len());
    assert!(status.contains("206"), "{status}");
    assert_eq!(header(&h, "content-range"), Some(format!("bytes 1000-1999/{}", bytes.len()).as_str()));
    assert_eq!(body, bytes[1000..2000]);
    assert_eq!(header(&h, "access-control-allow-origin"), Some("*"));

    let (status, h, body) = http(p.port, "GET", "/sessions/big.mcap", &[]);
    let etag = header(&h, "etag").expect("an ETag").to_string();
    println!(
        "whole file: {status}, {} bytes, etag {etag}, last-modified {:?}",
        body.len(),
        header(&h, "last-modified")
    );
    assert!(status.contains("200") && body == bytes, "{status}");
    assert_eq!(header(&h, "accept-ranges"), Some("bytes"));
    assert!(header(&h, "last-modified").is_some());
    let (status, _, body) = http(p.port, "GET", "/sessions/big.mcap", &[&format!("If-None-Match: {etag}")]);
    println!("If-None-Match: {status}, {} bytes", body.len());
    assert!(status.contains("304") && body.is_empty(), "{status}");

    let (status, h, _) = http(p.port, "OPTIONS", "/sessions/big.mcap", &["Origin: https://app.foxglove.dev"]);
    println!("preflight: {status}, allow-headers {:?}", header(&h, "access-control-allow-headers"));
    assert!(status.contains("204") && header(&h, "access-control-allow-headers").is_some_and(|v| v.contains("range")));

    for bad in ["/sessions/..%2Ftoken", "/sessions/token", "/sessions/.big.mcap", "/reports/x/..%2F..%2Ftoken"] {
        let (status, _, body) = http(p.port, "GET", bad, &[]);
        println!("{bad}: {status}: {}", String::from_utf8_lossy(&body));
        assert!(status.contains("404"), "{bad}: {status}");
    }
    let (status, h, body) = http(p.port, "GET", "/", &["Accept-Encoding: gzip"]);
    println!("/ with gzip: {status}, content-encoding {:?}", header(&h, "content-encoding"));
    assert!(status.contains("200") && header(&h, "content-encoding") == Some("gzip"), "{status}");
    assert!(body.starts_with(b"\x1f\x8b"));
    // A browser's usual header: brotli first.
    let (status, h, body) = http(p.port, "GET", "/", &["Accept-Encoding: gzip, deflate, br, zstd"]);
    println!("/ with br: {status}, content-encoding {:?}", header(&h, "content-encoding"));
    assert!(status.contains("200") && header(&h, "content-encoding") == Some("br"), "{status}");
    assert!(body.starts_with(b"not-really-brotli"));
    let (status, _, body) = http(p.port, "GET", "/", &[]);
    assert!(status.contains("200") && body.starts_with(b"<!doctype html>"), "{status}");

    // Two downloads that stop reading after their first bytes hold both permits.
    let stalled: Vec<TcpStream> = (0..2)
        .map(|_| {
            let mut s = TcpStream::connect(("127.0.0.1", p.port)).expect("connect");
            s.write_all(b"GET /sessions/big.mcap HTTP/1.1\r\nHost: localhost\r\n\r\n").expect("request");
            let mut first = [0u8; 64];
            s.read_exact(&mut first).expect("the download started");
            s
        })
        .collect();
    let (status, h, body) = http(p.port, "GET", "/sessions/big.mcap", &["Range: bytes=0-9"]);
    println!(
        "third download: {status}, retry-after {:?}: {}",
        header(&h, "retry-after"),
        String::from_utf8_lossy(&body)
    );
    assert!(status.contains("503") && header(&h, "retry-after").is_some(), "{status}");
    drop(stalled);
    let served = (0..100).find(|_| {
        std::thread::sleep(Duration::from_millis(50));
        let (status, _, body) = http(p.port, "GET", "/sessions/big.mcap", &["Range: bytes=0-9"]);
        status.contains("206") && body == bytes[..10]
    });
    println!("after the two ended: served at try {served:?}");
    assert!(served.is_some(), "the permits were not given back");
}

/// The favicon is served whether or not the server has the web bundle.
/// At the end of its `--duration` the platform closes each connection with 1001 (going away)
/// and says why, rather than resetting the socket under the ground station.
#[test]
fn a_stopping_platform_says_so_to_each_connection() {
    let dir = tmp("stopping");
    std::fs::write(dir.join("link.toml"), include_str!("../../assets/link.toml")).expect("link.toml");
    let p = start_with(dir, &["--duration", "8"]);
    let mut a = Client::connect(&p);
    let mut b = Client::connect(&p);
    b.operator(&p);
    for (who, c) in [("viewer", &mut a), ("operator", &mut b)] {
        let close = c.close_frame(30.0);
        println!("{who}: {close:?}");
        let (code, reason) = close.expect("a close frame");
        assert_eq!(code, 1001);
        assert!(reason.contains("--duration"), "{reason}");
    }
}

#[test]
fn favicon_is_served() {
    use std::io::{Read, Write};
    let p = start("favicon", 30.0);
    let mut s = TcpStream::connect(("127.0.0.1", p.port)).expect("connect");
    s.write_all(b"GET /favicon.ico HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n").expect("request");
    let mut reply = Vec::new();
    s.read_to_end(&mut reply).expect("reply");
    let head = String::from_utf8_lossy(&reply[..reply.len().min(400)]).to_string();
    let status = head.lines().next().unwrap_or_default().to_string();
    println!("/favicon.ico: {status}, {} bytes in all", reply.len());
    assert!(status.contains("200"), "{head}");
    assert!(head.to_ascii_lowercase().contains("content-type: image/x-icon"), "{head}");
    let body = reply.windows(4).position(|w| w == b"\r\n\r\n").map(|i| &reply[i + 4..]).unwrap_or(&[]);
    assert_eq!(&body[..4.min(body.len())], &[0, 0, 1, 0], "an ICO file");
}

/// A served session whose process is killed loses at most about its last second: the reader
/// recovers the rest.
#[test]
fn a_killed_server_leaves_a_recoverable_session() {
    let mut p = start("killed", 30.0);
    let mut c = Client::connect(&p);
    let mut last_t = 0.0;
    let end = Instant::now() + Duration::from_secs(4);
    while Instant::now() < end {
        let t = c.of_type(5.0, "telemetry");
        last_t = t["frame"]["t_s"].as_f64().unwrap_or(last_t);
    }
    p.child.kill().expect("kill");
    let _ = p.child.wait();
    let f = std::fs::read_dir(p.dir.join("sessions")).expect("dir").flatten().next().expect("session file").path();
    let s = platform::session::Session::open(&f).expect("recovered");
    // Every tick's raw inputs are recorded (the derived frames only every 4th).
    let n = s.message_count("/raw/inputs").unwrap_or(0);
    let recovered_t = n as f64 * 0.005;
    println!(
        "killed at rig time ≥ {last_t:.2} s; recovered {n} ticks of raw inputs ({recovered_t:.2} s), complete: {}",
        s.is_complete()
    );
    assert!(!s.is_complete());
    assert!(recovered_t >= last_t - 2.0, "lost more than the last seconds");
}

/// A client that stops reading loses frames and is told how many (`dropped` and a `seq` gap);
/// another client at 200 Hz meanwhile gets every frame, and the loop keeps its rate.
#[test]
fn a_slow_client_loses_frames_and_is_told() {
    let p = start("slow", 30.0);
    let mut slow = Client::connect(&p);
    slow.send(json!({"type": "subscribe", "rate_hz": 200.0}));
    slow.of_type(5.0, "telemetry");
    let mut fast = Client::connect(&p);
    fast.send(json!({"type": "subscribe", "rate_hz": 200.0}));
    let mut last_seq: Option<u64> = None;
    let (mut gaps, mut frames) = (0u64, 0u64);
    let mut first_t = None;
    let mut last_t = 0.0;
    let end = Instant::now() + Duration::from_secs(15);
    while Instant::now() < end {
        let v = fast.of_type(5.0, "telemetry");
        let seq = v["frame"]["seq"].as_u64().expect("seq");
        if let Some(l) = last_seq
            && seq != l + 1
        {
            gaps += seq - l - 1;
        }
        last_seq = Some(seq);
        frames += 1;
        last_t = v["frame"]["t_s"].as_f64().unwrap_or(0.0);
        first_t.get_or_insert(last_t);
    }
    let span = last_t - first_t.unwrap_or(0.0);
    println!("fast client: {frames} frames over {span:.2} s of rig time, {gaps} missing");
    // On a loaded 2-core machine (other tests run their own platforms beside this one) the test's
    // own reading may lag for a moment; the platform must not lose this client's frames wholesale.
    assert!(gaps * 100 <= frames, "the fast client lost {gaps} of {frames} frames");
    assert!(span > 10.0, "the loop kept real time: {span:.2} s of rig time in 15 s");
    // Now the slow one reads what is left: a `dropped` notice and a seq gap.
    let d = slow.of_type(30.0, "dropped");
    let n = d["frames"].as_u64().unwrap_or(0);
    println!("slow client: told {n} frames were dropped");
    assert!(n > 0);
}

/// `platform serve` whose simulated rig is `rig_toml`, with the shadow's shares over 20 s.
/// The shipped demo rig of "Model vs rig": `extends = "nominal"` and its centre of mass.
const DEMO_RIG: &str = include_str!("../../assets/demo-rig.toml");

fn start_shadow(name: &str, rig_toml: &str) -> Platform {
    start_shadow_for(name, rig_toml, "120")
}

/// `start_shadow` for `duration_s` of wall time.
fn start_shadow_for(name: &str, rig_toml: &str, duration_s: &str) -> Platform {
    let dir = tmp(name);
    std::fs::write(dir.join("link.toml"), include_str!("../../assets/link.toml")).expect("link.toml");
    std::fs::write(dir.join("rig.toml"), rig_toml).expect("rig.toml");
    let shadow = include_str!("../../assets/shadow.toml").replace("horizon_s = 60.0", "horizon_s = 20.0");
    std::fs::write(dir.join("shadow.toml"), shadow).expect("shadow.toml");
    let (rig, cfg) = (dir.join("rig.toml"), dir.join("shadow.toml"));
    let (rig, cfg) = (rig.to_string_lossy().into_owned(), cfg.to_string_lossy().into_owned());
    start_with(dir, &["--rig", &rig, "--shadow-config", &cfg, "--duration", duration_s])
}

/// The first shadow frame whose shares cover at least `span_s`, printed channel by channel.
fn shadow_frame(c: &mut Client, span_s: f64) -> Value {
    let m = c.until(60.0, "a shadow frame over the horizon", |v| {
        v["type"] == "shadow" && v["frame"]["horizon_s"].as_f64().is_some_and(|h| h >= span_s)
    });
    let f = m["frame"].clone();
    assert_eq!(m["replay"], false);
    let names: Vec<&str> = shared::channels::CHANNELS.iter().map(|c| c.name).collect();
    println!("shadow at t = {} s, model {}, horizon {} s:", f["t_s"], f["model"], f["horizon_s"]);
    for (k, n) in names.iter().enumerate() {
        println!(
            "  {n:<16} mean r² {:>7.2}  share {:>6.3}",
            f["mean_r2"][k].as_f64().unwrap_or(f64::NAN),
            f["share"][k].as_f64().unwrap_or(f64::NAN)
        );
    }
    println!("  regimes {}", f["regimes"]);
    println!(
        "  cpu fraction {}, dropped {}, series {} samples",
        f["cpu_fraction"],
        f["dropped_frames"],
        f["series"].as_array().map_or(0, Vec::len)
    );
    f
}

fn mean_r2(f: &Value, channel: usize) -> f64 {
    f["mean_r2"][channel].as_f64().expect("mean_r2")
}

/// A model equal to the rig: every channel inside the noise band, from a fresh `platform serve`.
#[test]
fn shadow_of_a_null_rig_stays_in_the_noise_band() {
    let p = start_shadow("shadow-null", include_str!("../../assets/iacs.toml"));
    let mut c = Client::connect(&p);
    let f = shadow_frame(&mut c, 15.0);
    let band = f["noise_band_mean_r2"].as_f64().expect("band");
    for k in 0..shared::channels::N_CH {
        assert!(
            mean_r2(&f, k) <= band,
            "{} mean r² {} over the band {band}",
            shared::channels::CHANNELS[k].name,
            mean_r2(&f, k)
        );
    }
    assert_eq!(f["model"], "nominal (assets/iacs.toml)");
    // Frames the shadow missed are printed, not asserted: on a loaded test machine the shadow may
    // fall behind and start a window afresh, which is what it is built to do.
    let cpu = f["cpu_fraction"].as_f64().expect("cpu");
    assert!(cpu > 0.0 && cpu < 0.5, "shadow CPU {cpu}");
}

/// The shipped demo rig (`assets/demo-rig.toml`: the centre of mass three times as far off the pivot
/// as the model's): the idle platform swings differently, the live residual leaves the noise
/// band on the body rates and the where-share names them.
#[test]
fn shadow_shows_a_centre_of_mass_offset_the_model_lacks() {
    let p = start_shadow("shadow-cm", DEMO_RIG);
    let mut c = Client::connect(&p);
    let f = shadow_frame(&mut c, 15.0);
    let band = f["noise_band_mean_r2"].as_f64().expect("band");
    use shared::channels::GYRO;
    assert!(mean_r2(&f, GYRO) > band && mean_r2(&f, GYRO + 1) > band, "gyro p and q above the band");
    let share = f["share"][GYRO].as_f64().unwrap_or(0.0) + f["share"][GYRO + 1].as_f64().unwrap_or(0.0);
    assert!(share > 0.8, "gyro p and q carry {share:.2} of the unexplained error");
    let top = f["regimes"][0]["channel"].as_str().unwrap_or_default();
    assert!(top == "gyro_p" || top == "gyro_q", "the largest regime cell is on {top}");
    // The session records the shadow as its own channel (read back after a kill -9).
    drop(c);
    let mut p = p;
    p.child.kill().expect("kill");
    let _ = p.child.wait();
    let path = std::fs::read_dir(p.dir.join("sessions")).expect("dir").flatten().next().expect("session").path();
    let s = platform::session::Session::open(&path).expect("session");
    let recorded: Vec<shared::shadow::ShadowFrame> = s
        .messages_as::<shared::shadow::ShadowFrame>("/shadow")
        .expect("/shadow channel")
        .map(|m| m.expect("a shadow frame").1)
        .collect();
    let last = recorded.last().expect("shadow frames recorded");
    println!("{} shadow frames recorded, the last at t = {:.2} s", recorded.len(), last.t_s);
    assert!(recorded.len() >= 50 && last.mean_r2[GYRO] > band);

    // Replayed by another platform, the recorded shadow comes with the recorded telemetry.
    let dir = tmp("shadow-cm-replay");
    std::fs::write(dir.join("link.toml"), include_str!("../../assets/link.toml")).expect("link.toml");
    let name = path.file_name().expect("name").to_string_lossy().into_owned();
    std::fs::copy(&path, dir.join("sessions").join(&name)).expect("copy the session");
    let q = start_in(dir);
    let mut c = Client::connect(&q);
    c.send(json!({"type": "replay_open", "session": name}));
    c.until(10.0, "the replay state", |v| v["type"] == "replay");
    // The plots show the 5 s before the seek: the frame at the seek carries the model's
    // predictions over them, so the model lines are drawn back as far as the measured ones.
    c.send(json!({"type": "replay_control", "control": {"action": "seek", "t_s": 12.0, "window_s": 5.0}}));
    c.send(json!({"type": "replay_control", "control": {"action": "play"}}));
    let at_seek = c.until(10.0, "the shadow frame at the seek", |v| v["type"] == "shadow" && v["replay"] == true);
    let series: Vec<f64> = at_seek["frame"]["series"]
        .as_array()
        .map(|a| a.iter().filter_map(|s| s["t_s"].as_f64()).collect())
        .unwrap_or_default();
    let (first, last) = (series.first().copied().unwrap_or(f64::NAN), series.last().copied().unwrap_or(f64::NAN));
    println!("the frame at the seek carries {} predictions over {first:.2}..{last:.2} s", series.len());
    assert!(series.len() >= 45 && first <= 7.2 && last >= 11.5, "the model's predictions over the 5 s before the seek");
    assert!(series.windows(2).all(|w| w[1] > w[0]), "in time order");
    let later = c.until(10.0, "a later shadow frame", |v| {
        v["type"] == "shadow" && v["replay"] == true && v["frame"]["t_s"].as_f64().is_some_and(|t| t > 12.5)
    });
    println!(
        "replayed shadow frames: at the seek to 12 s t = {}, while playing t = {} (gyro_p mean r² {})",
        at_seek["frame"]["t_s"], later["frame"]["t_s"], later["frame"]["mean_r2"][GYRO]
    );
    let t_seek = at_seek["frame"]["t_s"].as_f64().unwrap_or(0.0);
    assert!((11.7..=12.0).contains(&t_seek), "the frame at or before the seek: {t_seek}");
    assert!(later["frame"]["mean_r2"][GYRO].as_f64().unwrap_or(0.0) > band);
}

/// Diagnose and Apply through the protocol: the rig's centre of mass is off as in the test
/// above; a viewer may not diagnose; the operator diagnoses the live rig's last 50 s; the
/// diagnosis names the centre-of-mass offset; applying its corrected model takes the live
/// residual back towards the noise on data the fit never saw. The demo rig swings the same way
/// for as long as it runs (it never reaches its stop), so the figure after Apply does not depend
/// on how long the diagnosis took on a busy machine.
#[test]
fn diagnose_and_apply_over_the_link_close_the_gap() {
    use shared::channels::GYRO;
    // Long enough for a diagnosis on a machine busy with other tests: it runs below the loop.
    let p = start_shadow_for("shadow-diagnose", DEMO_RIG, "900");
    let mut viewer = Client::connect(&p);
    viewer.send(json!({"type": "diagnose", "span": {"source": "live", "last_s": 50.0}}));
    let e = viewer.error();
    println!("viewer: {e}");
    assert!(e.contains("viewers cannot start a diagnosis"));
    let mut c = Client::connect(&p);
    c.operator(&p);
    c.send(json!({"type": "apply_model"}));
    let e = c.error();
    println!("apply before any diagnosis: {e}");
    assert!(e.contains("no finished diagnosis"));
    c.send(json!({"type": "diagnose", "span": {"source": "live", "last_s": 10.0}}));
    let e = c.error();
    println!("too short: {e}");
    assert!(e.contains("span.last_s must be within 50"));
    c.send(
        json!({"type": "diagnose", "span": {"source": "session", "session": "nope.mcap", "t0_s": 0.0, "t1_s": 60.0}}),
    );
    let e = c.error();
    println!("no such session: {e}");
    assert!(e.contains("no session named `nope.mcap`"));
    // 50 s after the estimator's first 5 s.
    c.until(90.0, "rig time 57 s", |v| {
        v["type"] == "telemetry" && v["frame"]["t_s"].as_f64().is_some_and(|t| t > 57.0)
    });
    let before = c.until(10.0, "a shadow frame", |v| v["type"] == "shadow")["frame"].clone();
    c.send(json!({"type": "diagnose", "span": {"source": "live", "last_s": 50.0}, "split": "interleaved"}));
    c.until(10.0, "diagnosis running", |v| v["type"] == "diagnosis" && v["status"]["state"] == "running");
    c.send(json!({"type": "diagnose", "span": {"source": "live", "last_s": 50.0}}));
    let e = c.until(10.0, "the second diagnose refused", |v| v["type"] == "error")["reason"].clone();
    println!("second diagnose: {e}");
    assert!(e.as_str().unwrap_or_default().contains("is running"));
    let done = c.until(600.0, "diagnosis finished", |v| v["type"] == "diagnosis" && v["status"]["state"] != "running")
        ["status"]
        .clone();
    println!("diagnosis: {}", serde_json::to_string_pretty(&done).unwrap_or_default());
    assert_eq!(done["state"], "done", "{}", done["stage"]);
    let labels: Vec<&str> =
        done["result"]["accepted"].as_array().expect("accepted").iter().filter_map(|a| a["label"].as_str()).collect();
    assert!(labels.iter().any(|l| l.starts_with("cm_offset")), "the diagnosis names the centre of mass: {labels:?}");
    let report = done["result"]["report_url"].as_str().expect("report");
    let (status, _, body) = http(p.port, "GET", report, &[]);
    assert!(status.contains("200") && body.len() > 1000, "report served: {status}");
    // Apply: the shadow runs the corrected model from now on; its shares start afresh.
    c.send(json!({"type": "apply_model"}));
    let applied = c.until(10.0, "the apply event", |v| {
        v["type"] == "event" && v["event"]["message"].as_str().is_some_and(|m| m.contains("shadow model applied"))
    });
    println!("{}", applied["event"]["message"]);
    let after = c.until(60.0, "a shadow frame of the corrected model over 15 s", |v| {
        v["type"] == "shadow"
            && v["frame"]["revision"] == 1
            && v["frame"]["horizon_s"].as_f64().is_some_and(|h| h >= 15.0)
    })["frame"]
        .clone();
    let excess = |f: &Value| (0..2).map(|k| mean_r2(f, GYRO + k) - 1.0).sum::<f64>();
    let (b, a) = (excess(&before), excess(&after));
    println!(
        "gyro p + q mean r² excess over the noise: {b:.2} before (model {}), {a:.2} after (model {}, t = {} s, shadow frames dropped {}): {:.1} % of it gone",
        before["model"],
        after["model"],
        after["t_s"],
        after["dropped_frames"],
        100.0 * (b - a) / b
    );
    assert!(b > 5.0 && (b - a) >= 0.8 * b, "Apply takes at least 80 % of the excess away");
    let (status, headers, body) = http(p.port, "GET", "/api/model.toml", &[]);
    let text = String::from_utf8_lossy(&body);
    println!("GET /api/model.toml: {status}, {:?}, {} bytes", header(&headers, "content-disposition"), body.len());
    assert!(status.contains("200") && text.contains("diagnose: cm_offset") && text.contains("cm_offset_m"));
}

/// A `platform run` session of the idle rig for `secs`, with the true CM offset `cm` [m]; its name.
fn run_idle_session(dir: &Path, name: &str, cm: &str, secs: f64) -> String {
    let f = run_experiment(
        dir,
        name,
        &format!(
            "name = \"{name}\"\nduration_s = {secs}\ncm_offset_m = {cm}\n[initial]\neuler_deg = [3.0, -2.0, 0.0]\ngimbal_deg = [90.0, 90.0, 90.0, 90.0]\n"
        ),
        &[],
    );
    let s = platform::session::Session::open(&dir.join("sessions").join(&f)).expect("session");
    let recorded = s.messages_as::<shared::shadow::ShadowFrame>("/shadow").map_or(0, |m| m.count());
    assert_eq!(recorded, 0, "a batch session records no shadow");
    f
}

/// Sessions recorded without a shadow (`platform run` batch sessions) get one recomputed for
/// their replay with the replaying platform's model: the null rig inside the noise band, a rig
/// whose centre of mass is 3× further off sideways above it on the body rates, every frame
/// marked `recomputed`.
#[test]
fn a_session_recorded_without_a_shadow_gets_one_recomputed_on_replay() {
    use shared::channels::GYRO;
    let dir = tmp("shadow-recompute");
    std::fs::write(dir.join("link.toml"), include_str!("../../assets/link.toml")).expect("link.toml");
    let null = run_idle_session(&dir, "idle-null", "[0.00001, -0.00001, 0.0001]", 40.0);
    let cm = run_idle_session(&dir, "idle-cm", "[0.00003, -0.00003, 0.0001]", 40.0);
    let p = start_in(dir);
    let mut c = Client::connect(&p);
    let mut seen = Vec::new();
    for name in [&null, &cm] {
        c.send(json!({"type": "replay_open", "session": name}));
        c.until(10.0, "the replay state", |v| v["type"] == "replay");
        c.send(json!({"type": "replay_control", "control": {"action": "seek", "t_s": 30.0}}));
        c.send(json!({"type": "replay_control", "control": {"action": "play"}}));
        let m = c.until(30.0, "a recomputed shadow frame past 30 s", |v| {
            v["type"] == "shadow" && v["replay"] == true && v["frame"]["t_s"].as_f64().is_some_and(|t| t >= 29.0)
        });
        let f = &m["frame"];
        let band = f["noise_band_mean_r2"].as_f64().expect("band");
        let r2: Vec<f64> = (0..shared::channels::N_CH).map(|k| mean_r2(f, k)).collect();
        let worst = r2.iter().copied().fold(0.0, f64::max);
        println!(
            "{name}: recomputed {} at t = {} s over {} s, model {}: gyro p, q mean r² {:.2}, {:.2}; largest {worst:.2} (band {band}); cpu {}",
            f["recomputed"],
            f["t_s"],
            f["horizon_s"],
            f["model"],
            r2[GYRO],
            r2[GYRO + 1],
            f["cpu_fraction"]
        );
        assert_eq!(f["recomputed"], true, "marked recomputed");
        assert!(f["horizon_s"].as_f64().unwrap_or(0.0) >= 15.0, "shares over at least 15 s");
        seen.push((worst, r2[GYRO].max(r2[GYRO + 1]), band));
        c.send(json!({"type": "replay_close"}));
        c.of_type(10.0, "hello");
    }
    let (null_worst, _, band) = seen[0];
    assert!(null_worst <= band, "the null rig stays in the band: {null_worst}");
    let (_, cm_gyro, band) = seen[1];
    assert!(cm_gyro > band, "the CM offset shows on the body rates: {cm_gyro}");
}

/// Diagnose a span of a recorded session, as the panel asks while replaying: a 60-s `platform
/// run` session of the idle rig whose centre of mass is 3× further off sideways, diagnosed from
/// 5 s to its end against the serve's nominal model; the report is served.
#[test]
fn diagnose_a_span_of_a_recorded_session_names_the_effect() {
    let dir = tmp("diagnose-session");
    std::fs::write(dir.join("link.toml"), include_str!("../../assets/link.toml")).expect("link.toml");
    let cm = run_idle_session(&dir, "idle-cm60", "[0.00003, -0.00003, 0.0001]", 60.0);
    let p = start_in(dir);
    let mut c = Client::connect(&p);
    c.operator(&p);
    c.send(json!({"type": "diagnose", "span": {"source": "session", "session": cm, "t0_s": 5.0, "t1_s": 60.0}, "split": "interleaved"}));
    let m = c.until(180.0, "the diagnosis finished", |v| {
        v["type"] == "diagnosis" && v["status"]["state"] != "running" && v["status"]["span"]["source"] == "session"
    });
    let st = &m["status"];
    let accepted: Vec<&str> = st["result"]["accepted"]
        .as_array()
        .map(|a| a.iter().filter_map(|x| x["label"].as_str()).collect())
        .unwrap_or_default();
    println!(
        "diagnosis of {cm} 5-60 s: {} after {} s, accepted {accepted:?}; {}",
        st["state"], st["elapsed_s"], st["result"]["how_far"]
    );
    assert_eq!(st["state"], "done", "{st}");
    assert!(accepted.contains(&"cm_offset:mis_set"), "names the centre-of-mass offset: {accepted:?}");
    let url = st["result"]["report_url"].as_str().expect("report url").to_string();
    let (status, _, body) = http(p.port, "GET", &url, &[]);
    println!("report {url}: {status}, {} bytes", body.len());
    assert!(status.contains("200"), "{status}");
}

/// A session whose shadow cannot be recomputed (flown with a flight configuration that is gone,
/// so the flight software cannot be re-run) replays all the same, and the client is told why.
#[test]
fn a_shadow_that_cannot_be_recomputed_is_explained() {
    let dir = tmp("shadow-recompute-fails");
    std::fs::write(dir.join("link.toml"), include_str!("../../assets/link.toml")).expect("link.toml");
    let flight = dir.join("lab-flight.toml");
    // The shipped one, its neighbours named by absolute path.
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets");
    let mut text = include_str!("../../assets/flight.toml").to_string();
    for f in ["iacs.toml", "fsw_control.toml", "fsw_estimation.toml"] {
        text = text.replace(&format!("\"{f}\""), &format!("{:?}", assets.join(f).display().to_string()));
    }
    std::fs::write(&flight, text).expect("flight.toml");
    let name = run_experiment(
        &dir,
        "gone",
        "name = \"gone\"\nduration_s = 10.0\n",
        &["--flight".as_ref(), flight.as_os_str()],
    );
    std::fs::remove_file(&flight).expect("remove the flight configuration");
    let p = start_in(dir);
    let mut c = Client::connect(&p);
    c.send(json!({"type": "replay_open", "session": name}));
    c.until(10.0, "the replay state", |v| v["type"] == "replay");
    c.send(json!({"type": "replay_control", "control": {"action": "play"}}));
    let e = c.until(20.0, "the reason there is no shadow", |v| v["type"] == "error");
    println!("{}", e["reason"]);
    let reason = e["reason"].as_str().unwrap_or_default();
    assert!(reason.contains("could not be recomputed") && reason.contains("flight configuration"), "{reason}");
    c.until(10.0, "replayed telemetry all the same", |v| v["type"] == "telemetry" && v["replay"] == true);
}

/// A trip and the way back over the link, from a fresh `platform serve`: a rig whose centre of
/// mass is 3× further off sideways than the nominal one's, started at 28° near its stop, so
/// that RW is refused (the tilt interlock holds); the hello names the trip level and the
/// re-arm level; one `recover` rights it, the event says when the interlock is armed again,
/// and the platform flies level in RW.
#[test]
fn recover_over_the_link_rights_a_tripped_platform() {
    let dir = tmp("recover");
    std::fs::write(dir.join("link.toml"), include_str!("../../assets/link.toml")).expect("link.toml");
    std::fs::write(
        dir.join("rig.toml"),
        "extends = \"nominal\"\n[platform]\ncm_offset_m = [0.00003, -0.00003, 0.0001]\n",
    )
    .expect("rig.toml");
    let rig = dir.join("rig.toml").to_string_lossy().into_owned();
    let p = start_with(dir, &["--rig", &rig, "--tilt-deg", "27.5", "-9"]);
    let mut c = Client::connect(&p);
    let hello = c.of_type(5.0, "hello");
    c.operator(&p);
    let (trip, rearm) = (hello["platform"]["tilt_trip_deg"].clone(), hello["platform"]["recover_rearm_deg"].clone());
    println!("hello: tilt trip {trip}°, re-arm {rearm}°, stops {}°", hello["platform"]["tilt_limit_deg"]);
    assert_eq!((trip.as_f64(), rearm.as_f64()), (Some(25.0), Some(20.0)));
    c.send(json!({"type": "command", "id": 1, "command": {"command": "set_mode", "mode": "rw"}}));
    let refused = c.ack(1, "rejected");
    println!("rw: {}", refused["reason"]);
    assert!(refused["reason"].as_str().unwrap_or_default().contains("Tilt"));
    c.send(json!({"type": "command", "id": 2, "command": {"command": "recover"}}));
    c.ack(2, "accepted");
    // The operator's heartbeat keeps the link watchdog quiet while the platform levels.
    let mut done = None;
    for _ in 0..60 {
        c.send(json!({"type": "heartbeat"}));
        done = c.try_until(1.0, |v| {
            v["type"] == "event" && v["event"]["message"].as_str().is_some_and(|m| m.starts_with("recover done"))
        });
        if done.is_some() {
            break;
        }
    }
    let done = done.expect("recover done within 60 s");
    println!("{}", done["event"]["message"]);
    let mut level = None;
    for _ in 0..30 {
        c.send(json!({"type": "heartbeat"}));
        level = c.try_until(1.0, |v| {
            v["type"] == "telemetry"
                && v["frame"]["mode"] == "rw"
                && v["frame"]["health"]["tilt_rad"].as_f64().is_some_and(|a| a.to_degrees() < 5.0)
        });
        if level.is_some() {
            break;
        }
    }
    let t = level
        .unwrap_or_else(|| panic!("not level in rw within 30 s: {:?}", c.of_type(5.0, "telemetry")["frame"]["mode"]));
    println!(
        "at t = {} s: mode {}, tilt {:.2}°, recovering {}",
        t["frame"]["t_s"],
        t["frame"]["mode"],
        t["frame"]["health"]["tilt_rad"].as_f64().unwrap_or(f64::NAN).to_degrees(),
        t["frame"]["health"]["recovering"]
    );
    assert_eq!(t["frame"]["health"]["recovering"], false);
}

/// A fresh `platform serve` in an empty sessions folder offers something to replay: the demo
/// session it records first (the shipped stabilize experiment), listed beside the live one and
/// opened like any other.
#[test]
fn a_fresh_serve_offers_a_demo_session_to_replay() {
    let dir = tmp("demo-session");
    std::fs::write(dir.join("link.toml"), include_str!("../../assets/link.toml")).expect("link.toml");
    let p = start_with(dir, &["--demo-session"]);
    let mut c = Client::connect(&p);
    c.send(json!({"type": "list_sessions"}));
    let list = c.of_type(10.0, "sessions");
    let names: Vec<String> = list["sessions"]
        .as_array()
        .map(|a| a.iter().filter_map(|s| s["name"].as_str().map(str::to_string)).collect())
        .unwrap_or_default();
    println!("sessions of a fresh serve: {names:?}");
    let demo = names.iter().find(|n| n.starts_with("demo-stabilize-")).expect("the demo session is listed").clone();
    c.send(json!({"type": "replay_open", "session": demo}));
    let r = c.until(10.0, "the replay state", |v| v["type"] == "replay");
    println!("replay of {demo}: {r}");
    assert!(r["duration_s"].as_f64().is_some_and(|d| d > 59.0), "the 60-s demo");
}
