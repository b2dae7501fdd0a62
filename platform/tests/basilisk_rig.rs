//! Hardware-in-the-loop with physics we did not write: a fresh `platform serve --rig-connect`
//! flies `scripts/rig/basilisk_rig.py`, a rig written from docs/rig-protocol.md alone on
//! Basilisk's spacecraft hub with `vscmgStateEffector`. The auto sequencer takes it to CMG mode,
//! the attitude is held, the live shadow model reports its residual, and the session records
//! and replays. Needs Basilisk (`scripts/provision-bsk.sh`, which CI runs): the python is
//! `IACS_BSK_PYTHON` or `.tools/bsk-venv/bin/python`.

mod common;

use common::{Client, start_with, tmp};
use serde_json::json;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Rig(Child);

impl Drop for Rig {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn python() -> PathBuf {
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let p = std::env::var_os("IACS_BSK_PYTHON").map_or_else(|| repo.join(".tools/bsk-venv/bin/python"), PathBuf::from);
    assert!(
        p.exists(),
        "{}: no Python with Basilisk; run scripts/provision-bsk.sh (or set IACS_BSK_PYTHON)",
        p.display()
    );
    p
}

#[test]
#[ignore = "slow"]
fn a_fresh_platform_flies_cmg_mode_on_basilisk_physics() {
    let dir = tmp("basilisk-rig");
    let port_file = dir.join("rig.port");
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let rig = Rig(Command::new(python())
        .arg(repo.join("scripts/rig/basilisk_rig.py"))
        .args(["--listen", "127.0.0.1:0", "--gamma0-deg", "90", "--once", "--port-file"])
        .arg(&port_file)
        .stdout(Stdio::inherit())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start the Basilisk rig"));
    let t0 = Instant::now();
    let port: u16 = loop {
        if let Some(p) = std::fs::read_to_string(&port_file).ok().and_then(|s| s.trim().parse().ok()) {
            break p;
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "the Basilisk rig wrote no port within 120 s");
        std::thread::sleep(Duration::from_millis(100));
    };
    println!("Basilisk rig on port {port} after {:.1} s", t0.elapsed().as_secs_f64());
    std::fs::write(
        dir.join("link.toml"),
        include_str!("../../assets/link.toml").replace("watchdog_s = 5.0", "watchdog_s = 60.0"),
    )
    .expect("link.toml");
    let addr = format!("127.0.0.1:{port}");
    let p = start_with(dir.clone(), &["--rig-connect", &addr, "--duration", "400"]);
    let mut c = Client::connect(&p);
    let hello = c.of_type(5.0, "hello");
    println!("platform: {}", hello["platform"]["hardware"]);
    c.operator(&p);
    let f = c.until(20.0, "a frame from the Basilisk rig", |v| {
        v["type"] == "telemetry" && v["frame"]["rig"]["state"] == "connected"
    });
    println!("first frame t {} s, truth {}", f["frame"]["t_s"], f["frame"]["truth"]["attitude"]["euler_rad"]);

    // CMG from a fresh start: the sequencer spins the wheels up in RW and slews the gimbals.
    c.send(json!({"type": "command", "id": 1, "command": {"command": "set_mode", "mode": "cmg"}}));
    c.ack(1, "accepted");
    let mut done = None;
    for _ in 0..150 {
        c.send(json!({"type": "heartbeat"}));
        done = c.try_until(2.0, |v| {
            v["type"] == "ack" && v["id"] == 1 && (v["status"] == "completed" || v["status"] == "failed")
        });
        if done.is_some() {
            break;
        }
    }
    let done = done.expect("the CMG sequence ended within 300 s");
    println!("set_mode cmg: {} ({})", done["status"], done["reason"]);
    assert_eq!(done["status"], "completed", "{done}");

    // Attitude held in CMG mode on Basilisk's physics: 20 s of rig time, judged on the last 10
    // (the first seconds settle the sequence's hand-over), against Basilisk's own truth.
    let f = c.until(10.0, "cmg", |v| v["type"] == "telemetry" && v["frame"]["mode"] == "cmg");
    let t_cmg = f["frame"]["t_s"].as_f64().unwrap_or(0.0);
    let (mut worst_rate, mut worst_err, mut worst_est): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut last = f;
    let mut next_print = t_cmg;
    let num = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    while num(&last["frame"]["t_s"]) < t_cmg + 20.0 {
        c.send(json!({"type": "heartbeat"}));
        last = c.until(5.0, "cmg frames", |v| v["type"] == "telemetry");
        let fr = &last["frame"];
        assert_eq!(fr["mode"], "cmg", "left CMG mode: {}", fr["mode"]);
        let t = num(&fr["t_s"]);
        let w = &fr["truth"]["attitude"]["omega_rad_s"];
        let rate = (0..3).map(|i| num(&w[i]).powi(2)).sum::<f64>().sqrt();
        // The attitude error against the target: the angle of q_target* q_true.
        let (q, qt) = (&fr["truth"]["attitude"]["q"], &fr["target_q"]);
        let dot = (0..4).map(|i| num(&q[i]) * num(&qt[i])).sum::<f64>().abs().min(1.0);
        let err = 2.0 * dot.acos();
        let (e, tr) = (&fr["attitude"]["euler_rad"], &fr["truth"]["attitude"]["euler_rad"]);
        let est = (0..2).map(|i| (num(&e[i]) - num(&tr[i])).abs()).fold(0.0, f64::max);
        if t >= next_print {
            println!(
                "  t {:6.1} s: |omega| {:.3} deg/s, attitude error {:.2} deg, truth euler {} ",
                t,
                rate.to_degrees(),
                err.to_degrees(),
                tr
            );
            next_print += 2.0;
        }
        if t > t_cmg + 10.0 {
            worst_rate = worst_rate.max(rate);
            worst_err = worst_err.max(err);
            worst_est = worst_est.max(est);
        }
    }
    println!(
        "CMG hold, last 10 of 20 s: worst |omega| {:.3} deg/s, worst attitude error {:.2} deg, worst roll/pitch estimate error {:.3} deg, singularity {}",
        worst_rate.to_degrees(),
        worst_err.to_degrees(),
        worst_est.to_degrees(),
        last["frame"]["health"]["singularity_measure"]
    );
    assert!(worst_rate.to_degrees() < 0.5, "the attitude is held");
    assert!(worst_err.to_degrees() < 2.0, "at its target");
    assert!(worst_est.to_degrees() < 1.0, "the estimate follows Basilisk's truth");

    // The live shadow model reports its residual on this rig.
    let s = c.until(60.0, "a shadow frame", |v| {
        v["type"] == "shadow" && v["frame"]["horizon_s"].as_f64().is_some_and(|h| h > 2.0)
    });
    let r2: Vec<f64> = s["frame"]["mean_r2"]
        .as_array()
        .map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
        .unwrap_or_default();
    println!("shadow on Basilisk physics: horizon {} s, mean r² per channel {r2:.2?}", s["frame"]["horizon_s"]);
    assert!(!r2.is_empty() && r2.iter().all(|v| v.is_finite()), "a residual per channel");

    // Stop the platform: the session is finished and replays.
    let session = hello["session_id"].as_str().unwrap_or_default().to_string();
    drop(c);
    let mut p = p;
    // SAFETY: kill(2) on our own child's pid; SIGTERM asks it to finish the session.
    unsafe {
        libc::kill(p.child.id() as i32, libc::SIGTERM);
    }
    let end = Instant::now() + Duration::from_secs(30);
    while Instant::now() < end && p.child.try_wait().ok().flatten().is_none() {
        std::thread::sleep(Duration::from_millis(100));
    }
    drop(rig);
    let sessions = dir.join("sessions");
    let replay = start_with(
        {
            let d2 = tmp("basilisk-replay");
            std::fs::remove_dir_all(d2.join("sessions")).ok();
            copy_dir(&sessions, &d2.join("sessions"));
            std::fs::write(d2.join("link.toml"), include_str!("../../assets/link.toml")).expect("link.toml");
            d2
        },
        &[],
    );
    let mut c = Client::connect(&replay);
    c.of_type(5.0, "hello");
    c.send(json!({"type": "replay_open", "session": format!("{session}.mcap")}));
    let r = c.of_type(10.0, "replay");
    println!("replay of {session}: {}", r);
    c.send(json!({"type": "replay_control", "control": {"action": "seek", "t_s": t_cmg + 5.0}}));
    let f = c.until(10.0, "a replayed CMG frame", |v| {
        v["type"] == "telemetry" && v["replay"] == true && v["frame"]["mode"] == "cmg"
    });
    println!("replayed frame at t {} s: mode {}", f["frame"]["t_s"], f["frame"]["mode"]);
}

fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for e in std::fs::read_dir(from).expect("read_dir").flatten() {
        if e.path().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).expect("copy");
        }
    }
}
