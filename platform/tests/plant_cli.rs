//! `platform plant` as a user runs it: a real process, real files.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_platform"))
}

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/reference")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("iacs-plant-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("tmp dir");
    d.join(name)
}

#[test]
fn writes_the_reference_columns_and_follows_the_inputs() {
    let out = tmp("driven.csv");
    let status = bin()
        .args(["plant", "--scenario"])
        .arg(assets().join("driven.json"))
        .arg("--inputs")
        .arg(assets().join("driven.csv.gz"))
        .args(["--duration", "1.0", "--every", "20", "--out"])
        .arg(&out)
        .status()
        .expect("run");
    assert!(status.success());
    let text = std::fs::read_to_string(&out).expect("output");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert!(header.starts_with("t,qw,qx,qy,qz,wx,wy,wz,Omega1"));
    assert!(header.ends_with("Hx_n,Hy_n,Hz_n,E_rot"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().expect("number")).collect()).collect();
    println!("{} rows, last t = {}", rows.len(), rows[rows.len() - 1][0]);
    assert_eq!(rows.len(), 11, "1 s at 5 ms, every 20th step, plus t = 0");
    assert!((rows[10][0] - 1.0).abs() < 1e-12);
    // The wheel torques of the driven case change wheel 2's speed.
    assert!((rows[10][9] - rows[0][9]).abs() > 1e-3);
}

#[test]
fn stdout_and_zero_torques_without_inputs() {
    let out = bin()
        .args(["plant", "--scenario"])
        .arg(assets().join("torque_free.json"))
        .args(["--duration", "0.05", "--out", "-"])
        .output()
        .expect("run");
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).expect("utf8");
    println!("{} lines on stdout", text.lines().count());
    assert_eq!(text.lines().count(), 12);
}

fn fails_with(args: &[&str], files: &[(&str, &str)], expect: &[&str]) {
    for (name, body) in files {
        std::fs::write(tmp(name), body).expect("write");
    }
    let args: Vec<String> = args
        .iter()
        .map(|a| if let Some(n) = a.strip_prefix('@') { tmp(n).display().to_string() } else { a.to_string() })
        .collect();
    let out = bin().args(&args).output().expect("run");
    let err = String::from_utf8_lossy(&out.stderr);
    println!("stderr: {}", err.trim());
    assert_eq!(out.status.code(), Some(2), "bad input must exit 2");
    assert_eq!(err.trim().lines().count(), 1, "one-line error");
    for e in expect {
        assert!(err.contains(e), "error {err:?} should mention {e:?}");
    }
}

#[test]
fn bad_files_get_one_line_errors_naming_file_line_and_problem() {
    let good = std::fs::read_to_string(assets().join("driven.json")).expect("json");
    fails_with(
        &["plant", "--scenario", "@broken.json"],
        &[("broken.json", "{\n \"dt_s\": 0.005,\n oops\n}")],
        &["broken.json", "line 3"],
    );
    let unknown = good.replacen("\"dt_s\"", "\"dt_seconds\": 1, \"dt_s\"", 1);
    fails_with(
        &["plant", "--scenario", "@unknown.json"],
        &[("unknown.json", &unknown)],
        &["unknown.json", "dt_seconds"],
    );
    let negative = good.replacen("\"dt_s\": 0.005", "\"dt_s\": -1", 1);
    fails_with(&["plant", "--scenario", "@neg.json"], &[("neg.json", &negative)], &["neg.json", "dt_s"]);
    fails_with(&["plant", "--scenario", "@missing.json"], &[], &["missing.json"]);
    let sc = assets().join("driven.json").display().to_string();
    fails_with(
        &["plant", "--scenario", &sc, "--inputs", "@nocol.csv"],
        &[("nocol.csv", "t,us1,us2,us3,us4,ug1,ug2,ug3\n0,0,0,0,0,0,0,0\n")],
        &["nocol.csv", "line 1", "ug4"],
    );
    fails_with(
        &["plant", "--scenario", &sc, "--inputs", "@nan.csv"],
        &[("nan.csv", "us1,us2,us3,us4,ug1,ug2,ug3,ug4\n0,0,0,0,0,0,0,0\n0,0,x,0,0,0,0,0\n")],
        &["nan.csv", "line 3", "us3"],
    );
    fails_with(&["plant", "--scenario", &sc, "--duration", "-3"], &[], &["--duration"]);
    fails_with(&["plant", "--scenario", &sc, "--every", "0"], &[], &["--every"]);
}

/// `platform bench --closed-loop` (the 5000× benchmark) runs every mode and splits the tick by
/// stage; the stages add up to the tick they split, and the closing line sets the slowest
/// flight-software stage against a 5000× tick's 1 µs. Speeds are printed, not asserted.
#[test]
fn the_closed_loop_benchmark_reports_every_mode_and_its_stages() {
    let out = bin()
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .args(["bench", "--closed-loop", "--seconds", "2"])
        .output()
        .expect("platform bench runs");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    println!("{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success());
    let mut worst_fsw = 0.0f64;
    for mode in ["rw", "cmg", "moi_id"] {
        let speed = text.lines().find(|l| l.trim_start().starts_with(mode) && l.contains("real time"));
        assert!(speed.is_some(), "no speed line for {mode}");
        let stages = text.lines().rfind(|l| l.trim_start().starts_with(mode)).expect("a stage line");
        // `mode  s1 p1% s2 p2% s3 p3% s4 p4%  total us`: the four stages sum to the total.
        let nums: Vec<f64> = stages.split_whitespace().filter_map(|w| w.trim_end_matches('%').parse().ok()).collect();
        assert_eq!(nums.len(), 9, "stage line {stages:?}");
        let sum = nums[0] + nums[2] + nums[4] + nums[6];
        println!("{mode}: stages sum to {sum:.2} us, total {:.2} us", nums[8]);
        assert!(nums[8] > 0.0 && (sum - nums[8]).abs() <= 0.02 + 0.01 * nums[8]);
        worst_fsw = worst_fsw.max(nums[4]);
    }
    // The budget line: 5 ms / 5000 = 1.00 µs a tick, against the slowest flight-software stage.
    let budget = text.lines().find(|l| l.starts_with("a tick at 5000x")).expect("the budget line");
    // `a tick at 5000x has B us; the flight software alone takes up to F us (Rx the budget)`
    let nums: Vec<f64> = budget
        .split_whitespace()
        .filter_map(|w| w.trim_start_matches('(').trim_end_matches('x').parse().ok())
        .collect();
    println!("budget line {budget:?}: {nums:?}, slowest flight software in the table {worst_fsw:.2} us");
    assert_eq!(nums.len(), 4, "budget line {budget:?}");
    assert!((nums[1] - 1.0).abs() < 1e-9, "a 5000x tick of the 5 ms period has 1.00 us");
    assert!((nums[2] - worst_fsw).abs() <= 0.005, "the line names the table's slowest flight software");
    assert!((nums[3] - nums[2] / nums[1]).abs() <= 0.05 + 0.01 * nums[3]);
    let usage = bin().args(["bench", "--closed-loop", "--seconds", "0"]).output().expect("runs");
    let err = String::from_utf8_lossy(&usage.stderr);
    println!("--seconds 0: {err}");
    assert!(!usage.status.success() && err.contains("--seconds must be positive"));
}
