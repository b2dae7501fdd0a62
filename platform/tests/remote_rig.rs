//! A rig in its own process: a real `platform serve --rig-connect` flying a real `platform rig`
//! process over TCP (docs/rig-protocol.md). The rig killed and restarted, a rig that refuses or
//! talks garbage (a peer written here from the document, below the driver), real time.

mod common;

use common::{Client, Platform, start_with, tmp};
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// `platform rig --listen ADDR` as a child process; its port from its first line.
struct Rig {
    child: Child,
    port: u16,
}

impl Drop for Rig {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start_rig(listen: &str) -> Rig {
    let mut child = Command::new(env!("CARGO_BIN_EXE_platform"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["rig", "--listen", listen, "--rig", "../assets/iacs.toml"])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start platform rig");
    let mut lines = BufReader::new(child.stdout.take().expect("stdout")).lines();
    let mut port = None;
    for line in lines.by_ref() {
        let line = line.expect("rig stdout");
        println!("rig: {line}");
        if let Some(rest) = line.strip_prefix("rig: listening on 127.0.0.1:") {
            port = rest.split(' ').next().and_then(|p| p.parse().ok());
            break;
        }
    }
    std::thread::spawn(move || {
        for l in lines.map_while(Result::ok) {
            println!("rig: {l}");
        }
    });
    Rig { child, port: port.expect("the rig printed its port") }
}

fn serve_remote(name: &str, port: u16, extra: &[&str]) -> Platform {
    let dir = tmp(name);
    std::fs::write(dir.join("link.toml"), include_str!("../../assets/link.toml")).expect("link.toml");
    let addr = format!("127.0.0.1:{port}");
    let mut args = vec!["--rig-connect", addr.as_str()];
    args.extend_from_slice(extra);
    start_with(dir, &args)
}

fn telemetry(c: &mut Client, secs: f64, what: &str, f: impl Fn(&Value) -> bool) -> Value {
    c.until(secs, what, |v| v["type"] == "telemetry" && f(&v["frame"]))["frame"].clone()
}

fn event(c: &mut Client, secs: f64, says: &str) -> String {
    let v = c.until(secs, &format!("an event saying `{says}`"), |v| {
        v["type"] == "event" && v["event"]["message"].as_str().is_some_and(|m| m.contains(says))
    });
    v["event"]["message"].as_str().unwrap_or_default().to_string()
}

#[test]
fn a_served_platform_flies_a_rig_in_another_process_and_survives_losing_it() {
    let rig = start_rig("127.0.0.1:0");
    let port = rig.port;
    let p = serve_remote("remote-fly", port, &[]);
    let mut c = Client::connect(&p);
    let hello = c.of_type(5.0, "hello");
    println!("platform summary: {}", hello["platform"]);
    assert!(hello.to_string().contains("remote: "), "{hello}");
    c.operator(&p);
    let f = telemetry(&mut c, 10.0, "a frame from the rig", |f| f["rig"]["state"] == "connected");
    let t0 = f["t_s"].as_f64().unwrap_or(0.0);
    assert!(f["truth"].is_object(), "the simulated rig's truth crosses the link: {}", f["truth"]);
    c.send(json!({"type": "command", "id": 1, "command": {"command": "set_mode", "mode": "rw"}}));
    c.ack(1, "completed");
    let f = telemetry(&mut c, 10.0, "rw", |f| f["mode"] == "rw");
    println!("rw on the remote rig at t {} s (first frame {t0} s); gyro {}", f["t_s"], f["attitude"]["omega_rad_s"]);

    // The rig's process killed: Safe, an alert, telemetry marked lost, commands refused.
    drop(rig);
    let lost = event(&mut c, 10.0, "rig lost");
    println!("event: {lost}");
    let f = telemetry(&mut c, 5.0, "a frame marked lost", |f| f["rig"]["state"] == "lost");
    assert_eq!(f["mode"], "safe");
    assert_eq!(f["rig"]["times_lost"], 1);
    c.send(json!({"type": "command", "id": 2, "command": {"command": "set_mode", "mode": "rw"}}));
    let a = c.until(10.0, "ack 2 rejected", |v| v["type"] == "ack" && v["id"] == 2 && v["status"] == "rejected");
    println!("while lost: {}", a["reason"]);
    assert!(a["reason"].as_str().is_some_and(|r| r.contains("rig is lost")), "{a}");
    let t_lost = f["t_s"].as_f64().unwrap_or(0.0);
    let f = telemetry(&mut c, 5.0, "frames go on", |f| f["t_s"].as_f64().unwrap_or(0.0) > t_lost + 0.5);
    assert_eq!(f["rig"]["state"], "lost");

    // The rig back on its port: reconnected by itself, still Safe until commanded.
    let rig = start_rig(&format!("127.0.0.1:{port}"));
    let back = event(&mut c, 15.0, "rig back");
    println!("event: {back}");
    let f = telemetry(&mut c, 5.0, "connected again", |f| f["rig"]["state"] == "connected");
    assert_eq!(f["mode"], "safe", "a rig that comes back is flown in Safe");
    let later = f["t_s"].as_f64().unwrap_or(0.0) + 1.0;
    let f = telemetry(&mut c, 10.0, "a second later", |f| f["t_s"].as_f64().unwrap_or(0.0) > later);
    assert_eq!(f["mode"], "safe");
    c.send(json!({"type": "command", "id": 3, "command": {"command": "set_mode", "mode": "rw"}}));
    c.ack(3, "completed");
    println!(
        "rw commanded again after the rig came back: {}",
        telemetry(&mut c, 5.0, "rw", |f| f["mode"] == "rw")["t_s"]
    );
    drop(rig);

    // The session kept everything: the loss, the refused command, the return, read back from
    // the file after a clean stop.
    let session = hello["session_id"].as_str().unwrap_or_default().to_string();
    drop(c);
    let mut p = p;
    // SAFETY: kill(2) on our own child; SIGTERM asks it to finish the session.
    unsafe {
        libc::kill(p.child.id() as i32, libc::SIGTERM);
    }
    let _ = p.child.wait();
    let csv = p.dir.join("csv");
    let out = Command::new(env!("CARGO_BIN_EXE_platform"))
        .arg("export")
        .arg(p.dir.join("sessions").join(format!("{session}.mcap")))
        .arg("--csv")
        .arg(&csv)
        .output()
        .expect("platform export");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let events = std::fs::read_to_string(csv.join("events.csv")).expect("events.csv");
    let commands = std::fs::read_to_string(csv.join("commands.csv")).expect("commands.csv");
    let lines: Vec<&str> = events.lines().filter(|l| l.contains("rig ")).collect();
    println!("session events about the rig: {lines:#?}");
    assert!(events.contains("rig connected") && events.contains("rig lost") && events.contains("rig back"), "{events}");
    assert!(commands.contains("rig is lost"), "the refused command is in the session");
}

#[test]
fn real_time_timing_flies_and_counts() {
    let rig = start_rig("127.0.0.1:0");
    let p = serve_remote("remote-rt", rig.port, &["--rig-timing", "real_time"]);
    let mut c = Client::connect(&p);
    let hello = c.of_type(5.0, "hello");
    assert!(hello.to_string().contains("RealTime"), "{hello}");
    let f = telemetry(&mut c, 10.0, "a frame from the rig", |f| f["rig"]["state"] == "connected");
    let t0 = f["t_s"].as_f64().unwrap_or(0.0);
    let f = telemetry(&mut c, 10.0, "two seconds on", |f| f["t_s"].as_f64().unwrap_or(0.0) > t0 + 2.0);
    println!(
        "real time: t {} s, repeated {}, late {}, overruns {}",
        f["t_s"], f["rig"]["repeated_samples"], f["rig"]["late_samples"], f["timing"]["overruns"]
    );
    assert_eq!(f["rig"]["state"], "connected");
    drop(rig);
}

/// A rig written here from docs/rig-protocol.md that answers every platform's hello with
/// `hello_line` and then, after `start`, sends `then` (raw bytes); it serves connections until
/// `stop` and returns every line it heard.
fn fake_rig(
    hello_line: String,
    then: Vec<u8>,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> (u16, std::thread::JoinHandle<Vec<String>>) {
    let l = TcpListener::bind("127.0.0.1:0").expect("listen");
    l.set_nonblocking(true).expect("nonblocking");
    let port = l.local_addr().expect("addr").port();
    let h = std::thread::spawn(move || {
        let mut heard = vec![];
        while !stop.load(std::sync::atomic::Ordering::Relaxed) {
            let s = match l.accept() {
                Ok((s, _)) => s,
                Err(_) => {
                    std::thread::sleep(Duration::from_millis(20));
                    continue;
                }
            };
            let _ = s.set_nonblocking(false);
            s.set_read_timeout(Some(Duration::from_secs(5))).expect("timeout");
            let mut w = s.try_clone().expect("clone");
            let mut r = BufReader::new(s);
            let mut line = String::new();
            loop {
                line.clear();
                if r.read_line(&mut line).unwrap_or(0) == 0 {
                    break;
                }
                heard.push(line.trim().to_string());
                if line.contains("\"hello\"") {
                    let _ = w.write_all(hello_line.as_bytes());
                }
                if line.contains("\"start\"") {
                    let _ = w.write_all(&then);
                }
                if line.contains("\"goodbye\"") {
                    break;
                }
            }
        }
        heard
    });
    (port, h)
}

fn rig_hello(period_s: f64, timing: &str) -> String {
    format!(
        "{{\"type\":\"hello\",\"protocol\":1,\"role\":\"rig\",\"name\":\"fake\",\"kind\":\"sim\",\"period_s\":{period_s},\
         \"timing\":[\"{timing}\"],\"inputs\":[\"t_s\",\"sun_v\",\"sun_present\",\"gyro_v\",\"mag_v\",\"gimbal_angle_v\",\
         \"gimbal_rate_v\",\"tach_v\",\"supply_pressure_v\",\"regulated_pressure_v\",\"dmu_frame\"],\"outputs\":\
         [\"wheel_torque_v\",\"gimbal_rate_v\",\"gimbal_lock\",\"valves\"],\"dmu_frame_bytes\":30,\"truth\":false}}\n"
    )
}

#[test]
fn a_rig_that_mismatches_or_talks_garbage_is_refused_or_lost_with_the_reason() {
    let oversized = {
        let mut v = b"{\"type\":\"sample\",\"pad\":\"".to_vec();
        v.extend(std::iter::repeat_n(b'x', 70_000));
        v.extend_from_slice(b"\"}\n");
        v
    };
    // A sample as the document shows it, numbered `tick`.
    let sample = |tick: u64| -> Vec<u8> {
        let doc = include_str!("../../docs/rig-protocol.md");
        let line = doc.lines().find(|l| l.starts_with("{\"type\":\"sample\"")).expect("the document's sample");
        format!("{}\n", line.replacen("\"tick\":0", &format!("\"tick\":{tick}"), 1)).into_bytes()
    };
    let three: Vec<u8> = (0..3).flat_map(sample).collect();
    // (name, the rig's hello, what it sends after start, what the reason says, serve's flags)
    type Case<'a> = (&'a str, String, Vec<u8>, &'a str, &'a [&'a str]);
    let cases: Vec<Case> = vec![
        ("period", rig_hello(0.01, "lockstep"), vec![], "period mismatch", &[]),
        ("garbage", rig_hello(0.005, "lockstep"), b"this is not json\n".to_vec(), "malformed message", &[]),
        ("unknown", rig_hello(0.005, "lockstep"), b"{\"type\":\"warp\"}\n".to_vec(), "unknown variant", &[]),
        ("oversized", rig_hello(0.005, "lockstep"), oversized, "limit", &[]),
        // A rig that stops sending: in lockstep its next sample is overdue...
        ("stall-lockstep", rig_hello(0.005, "lockstep"), sample(0), "no sample 1 within", &[]),
        // ... in real time the last sample repeats for a few ticks, then the rig is lost.
        ("stall-real-time", rig_hello(0.005, "real_time"), three, "no sample for", &["--rig-timing", "real_time"]),
    ];
    for (name, hello, then, says, extra) in cases {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (port, heard) = fake_rig(hello, then, stop.clone());
        let p = serve_remote(&format!("remote-bad-{name}"), port, extra);
        let mut c = Client::connect(&p);
        // The reason is in the hello of a ground station that connects after it happened, or
        // in the event a connected one is sent when it happens.
        let hello = c.of_type(5.0, "hello");
        let hw = hello["platform"]["hardware"].as_str().unwrap_or_default().to_string();
        let why = if hw.contains(says) { hw } else { event(&mut c, 15.0, says) };
        let f = telemetry(&mut c, 5.0, "a frame marked lost", |f| f["rig"]["state"] == "lost");
        println!("{name}: `{why}` (mode {})", f["mode"]);
        assert_eq!(f["mode"], "safe");
        drop(c);
        drop(p);
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let heard = heard.join().expect("fake rig");
        println!(
            "{name}: the rig heard {:?}",
            heard.iter().map(|l| l.chars().take(60).collect::<String>()).collect::<Vec<_>>()
        );
        assert!(heard.iter().any(|l| l.contains("goodbye")), "the platform said goodbye with the reason");
    }
}

#[test]
fn a_batch_experiment_flies_a_remote_rig_in_lockstep() {
    let rig = start_rig("127.0.0.1:0");
    let dir = tmp("remote-run");
    std::fs::write(
        dir.join("exp.toml"),
        "name = \"remote\"\nduration_s = 5.0\n[[at]]\nt_s = 0.0\ndo = { command = \"set_mode\", mode = \"rw\" }\n",
    )
    .expect("experiment");
    let out = Command::new(env!("CARGO_BIN_EXE_platform"))
        .args(["run", "--quiet", "--rig-connect", &format!("127.0.0.1:{}", rig.port), "--experiment"])
        .arg(dir.join("exp.toml"))
        .arg("--out")
        .arg(dir.join("sessions"))
        .output()
        .expect("platform run");
    let text = String::from_utf8_lossy(&out.stdout);
    println!("{text}");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("1000 ticks (5.0 s of rig time)") && text.contains("mode rw"), "{text}");
    let sessions: Vec<_> = std::fs::read_dir(dir.join("sessions")).expect("sessions").flatten().collect();
    assert_eq!(sessions.len(), 1, "one session recorded");
    let _ = std::fs::remove_dir_all(&dir);
}
