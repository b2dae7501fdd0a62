//! The driver over real pseudo-terminal pairs, with the emulated unit below it. Every wait is for
//! a condition, with a generous timeout; nothing asserts on how long anything took.

use super::emulator::{DmuEmulator, Fault, ROLL_AMPLITUDE_RAD, Sent, wait_until};
use super::*;
use crate::hardware::dmu::DMU_HEADER;

/// The emulated unit's packet period [s] (100 Hz) and the driver's figure for it.
const PERIOD_S: f64 = 0.01;
/// Every wait's limit.
const WAIT: Duration = Duration::from_secs(10);

fn config(port: &Path) -> SerialDmuConfig {
    SerialDmuConfig {
        port: port.to_path_buf(),
        baud: 38400,
        frame_period_s: PERIOD_S,
        reopen_interval_s: 0.05,
        stale_after_s: 0.5,
    }
}

/// The emulator's record of a packet with these bytes.
fn sent_with(emu: &DmuEmulator, bytes: &[u8; DMU_FRAME_LEN]) -> Option<Sent> {
    emu.log().sent.iter().rev().find(|s| &s.bytes == bytes).copied()
}

/// Whole packets the emulator wrote on plug `generation`.
fn sent_count(emu: &DmuEmulator, generation: u32) -> u64 {
    emu.log().sent.iter().filter(|s| s.generation == generation).count() as u64
}

/// Where `needle` starts in `hay`, if it does.
fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

#[test]
fn the_asset_parses_and_bad_values_name_the_key() {
    let c = SerialDmuConfig::parse(SerialDmuConfig::DEFAULT_TOML).expect("assets/dmu_serial.toml");
    println!("assets/dmu_serial.toml: {c:?}");
    assert_eq!(c.baud, 38400);
    let with = |from: &str, to: &str| {
        assert!(SerialDmuConfig::DEFAULT_TOML.contains(from), "{from}");
        SerialDmuConfig::parse(&SerialDmuConfig::DEFAULT_TOML.replace(from, to)).map(|_| ()).unwrap_err().to_string()
    };
    let cases = [
        with("baud = 38400", "baud = 0"),
        with("baud = 38400", "baud = 9600\nparity = \"none\""),
        with("port = \"/dev/ttyUSB0\"", "port = \"\""),
        with("frame_period_s = 0.016667", "frame_period_s = 0.005"),
        with("frame_period_s = 0.016667", "frame_period_s = 0.06"),
        with("stale_after_s = 0.5", "stale_after_s = 0.02"),
        with("reopen_interval_s = 1.0", "reopen_interval_s = -1.0"),
        with("stale_after_s = 0.5", "stale_after_s = 1e30"),
    ];
    for e in &cases {
        println!("  {e}");
    }
    assert!(cases[0].contains("dmu_serial.baud"));
    assert!(cases[1].contains("parity"), "unknown keys are refused");
    assert!(cases[2].contains("dmu_serial.port"));
    assert!(cases[3].contains("dmu_serial.frame_period_s") && cases[3].contains("dmu_serial.baud"));
    assert!(cases[4].contains("dmu_serial.frame_period_s") && cases[4].contains("span"));
    assert!(cases[5].contains("dmu_serial.stale_after_s"));
    assert!(cases[6].contains("dmu_serial.reopen_interval_s"));
    assert!(cases[7].contains("dmu_serial.stale_after_s"));
}

#[test]
fn a_missing_port_is_an_error_naming_the_path() {
    let path = std::env::temp_dir().join(format!("iacs-no-such-dmu-{}", std::process::id()));
    let e = SerialDmu::open(&config(&path)).map(|_| ()).unwrap_err();
    println!("{e}");
    assert!(matches!(e, HardwareError::Lost(_)), "{e:?}");
    assert!(e.to_string().contains(&path.display().to_string()), "{e}");
}

#[test]
fn a_clean_stream_decodes_to_the_emulated_motion() {
    let emu = DmuEmulator::start(PERIOD_S, vec![], true).expect("emulator");
    let mut dmu = SerialDmu::open(&config(emu.port())).expect("open the emulated DMU");
    let first = dmu.poll();
    println!("before any packet: header {:#04x}, fresh {}, connected {}", first.frame[0], first.fresh, first.connected);
    assert_eq!(first.frame, [0; DMU_FRAME_LEN]);
    assert!(!first.fresh && !first.connected);
    assert!(wait_until(WAIT, || find(&emu.log().commands_of(0), b"aC") == Some(0)), "the driver sends `a` then `C`");
    println!("the unit was sent {:?}", String::from_utf8_lossy(&emu.log().commands_of(0)));
    emu.pause(false);

    let mut fresh = Vec::new();
    let mut repeats = 0;
    let mut prev = first.frame;
    let got = wait_until(WAIT, || {
        let s = dmu.poll();
        if s.fresh {
            fresh.push(s);
        } else {
            assert_eq!(s.frame, prev, "a sample that is not fresh repeats the last packet");
            repeats += 1;
        }
        prev = s.frame;
        fresh.len() >= 60
    });
    assert!(got, "60 fresh packets within {WAIT:?}: got {}", fresh.len());

    let codec = *emu.codec();
    let half_lsb = 0.5 * codec.lsb(0).unwrap_or(0.0) + 1e-12;
    let mut worst = 0.0_f64;
    for s in &fresh {
        assert!(s.connected, "fresh packets come from a connected DMU");
        let sent = sent_with(&emu, &s.frame).expect("every packet the driver hands on is one the unit sent");
        let d = codec.decode(&s.frame).expect("a packet the driver hands on decodes");
        assert_eq!(d.timer, codec.timer_at(sent.t_s));
        let err = (d.roll_rad - ROLL_AMPLITUDE_RAD * sent.t_s.sin()).abs();
        worst = worst.max(err);
        assert!(err <= half_lsb, "roll at t = {} s off by {err} rad", sent.t_s);
    }
    let c = dmu.counts();
    let last = fresh.last().and_then(|s| sent_with(&emu, &s.frame));
    println!(
        "{} fresh samples, {repeats} repeats; roll within {worst:.2e} rad of 0.1·sin(t) (half a count is {half_lsb:.2e}); \
         last packet k = {:?}; counts {c:?}",
        fresh.len(),
        last.map(|s| s.k)
    );
    assert!(c.frames >= 60 && c.connected);
    assert_eq!((c.bad_checksums, c.lost_frames, c.reopens), (0, 0, 0));
    // The only bytes outside packets are the unit's `A` answers.
    assert!(c.bytes_dropped <= 1 + c.rearms, "{c:?}");
}

#[test]
fn garbage_torn_packets_and_ffs_in_data_lose_no_later_packet() {
    let plan = vec![
        (3, Fault::Garbage(vec![0x12, DMU_HEADER, 0x00, 0x34])),
        (6, Fault::Tear(10)),
        (9, Fault::Garbage(vec![DMU_HEADER; 7])),
        (9, Fault::Tear(29)),
        (12, Fault::SkipNext),
        (16, Fault::Tear(1)),
        (18, Fault::Garbage(vec![DMU_HEADER, DMU_HEADER, b'A', DMU_HEADER])),
        (21, Fault::Tear(20)),
    ];
    let emu = DmuEmulator::start(PERIOD_S, plan, false).expect("emulator");
    let mut dmu = SerialDmu::open(&config(emu.port())).expect("open the emulated DMU");
    assert!(wait_until(WAIT, || emu.log().sent.iter().any(|s| s.k >= 40)), "the unit got to packet 40");
    assert!(emu.stall(WAIT), "the stream stopped");
    let whole = sent_count(&emu, 0);
    let all_found = wait_until(WAIT, || dmu.counts().frames == whole);
    let c = dmu.counts();
    let s = dmu.poll();
    let log = emu.log();
    let newest = log.sent.last().map(|s| s.bytes);
    println!(
        "unit: {whole} whole packets, {} torn, {} skipped, {} garbage bytes, every packet has 0xFF 0xFF at bytes 5–6 ({:#04x} {:#04x})",
        log.torn, log.skipped, log.garbage_bytes, s.frame[5], s.frame[6]
    );
    drop(log);
    println!("driver: {c:?}");
    assert!(all_found, "every whole packet found: {} of {whole}", c.frames);
    assert_eq!(Some(s.frame), newest, "the newest packet is the unit's last");
    assert_eq!((s.frame[5], s.frame[6]), (0xFF, 0xFF));
    assert!(c.resyncs >= 6, "each fault is a resync: {c:?}");
    assert!(c.bad_checksums >= 4, "torn packets and false headers fail their checksum: {c:?}");
    assert!(c.lost_frames >= 1, "the skipped packet is counted from the timer word: {c:?}");
    let mut h = RigHealth::default();
    dmu.fill_health(&mut h);
    println!("health: resyncs {}, bad checksums {}, reopens {}", h.dmu_resyncs, h.dmu_bad_checksums, h.dmu_reopens);
    assert_eq!((h.dmu_resyncs, h.dmu_bad_checksums, h.dmu_reopens), (c.resyncs, c.bad_checksums, c.reopens));
}

#[test]
fn a_stall_repeats_the_last_packet_while_its_age_grows() {
    let emu = DmuEmulator::start(PERIOD_S, vec![], false).expect("emulator");
    let mut dmu = SerialDmu::open(&config(emu.port())).expect("open the emulated DMU");
    assert!(wait_until(WAIT, || dmu.counts().frames >= 10 && dmu.poll().connected), "packets flow");
    assert!(emu.stall(WAIT), "the stream stopped");
    let whole = sent_count(&emu, 0);
    assert!(wait_until(WAIT, || dmu.counts().frames == whole), "every packet before the stall arrived");
    let last = emu.log().sent.last().map(|s| s.bytes).expect("packets were sent");
    let first = dmu.poll();
    assert_eq!(first.frame, last);
    let a_before = emu.log().commands_of(0).iter().filter(|b| **b == b'a').count();

    let mut ages = vec![first.age_s];
    let mut connected_polls = 0;
    let went_stale = wait_until(WAIT, || {
        std::thread::sleep(Duration::from_millis(5));
        let s = dmu.poll();
        assert!(!s.fresh, "nothing new during the stall");
        assert_eq!(s.frame, last, "the same packet again");
        ages.push(s.age_s);
        connected_polls += usize::from(s.connected);
        !s.connected
    });
    assert!(went_stale, "no packet for stale_after_s makes the DMU not connected");
    assert!(ages.windows(2).all(|w| w[1] >= w[0]), "age never decreases");
    let rearmed = wait_until(WAIT, || {
        let cmds = emu.log().commands_of(0);
        cmds.iter().filter(|b| **b == b'a').count() > a_before && find(&cmds[1..], b"aC").is_some()
    });
    let c = dmu.counts();
    println!(
        "stall: {} polls of the same packet (timer {:#06x}), age {:.3} s -> {:.3} s, connected for {connected_polls} of them; \
         the unit was sent {:?}; counts {c:?}",
        ages.len(),
        dmu_timer(&last),
        ages.first().copied().unwrap_or(0.0),
        ages.last().copied().unwrap_or(0.0),
        String::from_utf8_lossy(&emu.log().commands_of(0))
    );
    assert!(ages.last() > ages.first(), "the age grew");
    assert!(rearmed && c.rearms >= 1, "a silent line gets `a`, `C` again: {c:?}");

    emu.pause(false);
    let mut back = None;
    assert!(
        wait_until(WAIT, || {
            let s = dmu.poll();
            if s.fresh && s.connected {
                back = Some(s);
            }
            back.is_some()
        }),
        "packets flow again after the stall"
    );
    let back = back.map(|s| s.frame).unwrap_or_default();
    println!("after the stall: timer {:#06x}, age {:.3} s", dmu_timer(&back), dmu.poll().age_s);
    assert_ne!(back, last);
}

#[test]
fn an_unplugged_port_is_reopened_when_it_comes_back() {
    let emu = DmuEmulator::start(PERIOD_S, vec![], false).expect("emulator");
    let tty0 = std::fs::read_link(emu.port()).ok();
    let mut dmu = SerialDmu::open(&config(emu.port())).expect("open the emulated DMU");
    assert!(wait_until(WAIT, || dmu.counts().frames >= 10 && dmu.poll().connected), "packets flow");

    assert!(emu.unplug(WAIT), "unplugged");
    let gone = wait_until(WAIT, || !dmu.counts().connected && !dmu.poll().connected);
    let c = dmu.counts();
    println!("unplugged {tty0:?}: connected {}, last error {:?}", c.connected, dmu.last_error());
    assert!(gone, "an unplugged DMU is not connected");
    assert!(
        dmu.last_error().is_some_and(|e| e.contains(&emu.port().display().to_string())),
        "the error names the port"
    );
    // The path is missing while unplugged: the driver keeps trying, and nothing opens.
    assert!(wait_until(WAIT, || dmu.last_error().is_some_and(|e| e.contains("cannot open"))), "reopen tried");
    assert_eq!(dmu.counts().reopens, 0);
    let stale = dmu.poll();
    assert!(!stale.fresh && !stale.connected);

    assert!(emu.replug(WAIT), "re-plugged");
    let tty1 = std::fs::read_link(emu.port()).ok();
    let mut fresh1 = None;
    let back = wait_until(WAIT, || {
        let s = dmu.poll();
        if s.fresh && sent_with(&emu, &s.frame).is_some_and(|p| p.generation == 1) {
            fresh1 = Some(s);
        }
        fresh1.is_some() && dmu.counts().reopens >= 1
    });
    let c = dmu.counts();
    let cmds1 = emu.log().commands_of(1);
    println!(
        "re-plugged at {tty1:?}: counts {c:?}; the new unit was sent {:?}; fresh sample {:?}; last error {:?}",
        String::from_utf8_lossy(&cmds1),
        fresh1.map(|s| (dmu_timer(&s.frame), s.age_s, s.connected)),
        dmu.last_error()
    );
    assert!(back, "reconnects by itself and packets flow again");
    assert!(c.reopens >= 1 && c.connected, "{c:?}");
    assert_eq!(find(&cmds1, b"aC"), Some(0), "`a` then `C` again after the reopen");
    let frames = c.frames;
    assert!(wait_until(WAIT, || dmu.counts().frames >= frames + 10), "the stream goes on");
}
