//! Tests of the recorder: configuration, when chunks close, errors; and that every way in keeps
//! every message (the benchmark's checks, on a small file).

use super::*;
use crate::session::test_util::*;
use crate::session::{Completeness, Session};

#[test]
fn recorder_toml_loads_and_validates() {
    let cfg = RecorderConfig::from_toml(include_str!("../recorder.toml")).unwrap();
    println!("recorder.toml: {cfg:?}");
    assert_eq!(cfg, RecorderConfig::default());
    assert_eq!((cfg.chunk_log_period_s, cfg.chunk_wall_period_s), (1.0, 1.0));
    for (bad, key) in [
        (RecorderConfig { chunk_log_period_s: 0.0, ..cfg.clone() }, "chunk_log_period_s"),
        (RecorderConfig { chunk_wall_period_s: f64::NAN, ..cfg.clone() }, "chunk_wall_period_s"),
        (RecorderConfig { max_chunk_bytes: 10, ..cfg.clone() }, "max_chunk_bytes"),
        (RecorderConfig { write_buffer_bytes: 0, ..cfg.clone() }, "write_buffer_bytes"),
        (RecorderConfig { queue_capacity_records: 0, ..cfg.clone() }, "queue_capacity_records"),
        (RecorderConfig { compression_level: 20, ..cfg.clone() }, "compression_level"),
        (RecorderConfig { derived_float_digits: 3, ..cfg.clone() }, "derived_float_digits"),
        (
            RecorderConfig { compression: ChunkCompression::Lz4, compression_level: 13, ..cfg.clone() },
            "compression_level",
        ),
    ] {
        let e = bad.validate().unwrap_err();
        println!("{e}");
        assert!(e.contains(key), "{e}");
    }
    let bad = RecorderConfig::DEFAULT_TOML.replace("compression = \"zstd\"", "compression = \"gzip\"");
    let e = RecorderConfig::from_toml(&bad).unwrap_err();
    println!("{e}");
    assert!(e.contains("gzip") && e.contains("zstd"), "{e}");
    let e = RecorderConfig::from_toml("[recorder]\nchunk_log_period = 1.0\n").unwrap_err();
    println!("{e}");
    assert!(e.contains("chunk_log_period"));
}

/// A derived channel holds its floats to `derived_float_digits` significant digits and says so
/// in its channel metadata; a plain channel beside it, and every channel with 0, in full.
#[test]
fn derived_channels_are_written_to_their_digits() {
    let dir = TempDir::new("digits");
    let read = |digits: u8| {
        let path = dir.path().join(format!("d{digits}.mcap"));
        let cfg = RecorderConfig { derived_float_digits: digits, ..RecorderConfig::default() };
        let mut rec = Recorder::create_with(&path, sample_info(), &cfg).unwrap();
        let derived = rec.add_derived_channel_for::<Attitude>("/derived").unwrap();
        let plain = rec.add_channel_for::<Attitude>("/plain").unwrap();
        let msg = Attitude {
            tick: 7,
            q: [0.9845811585958585, -0.0010282346361839814, 0.0, 1.0],
            omega_rad_s: [13734500.667620905, 39.96000000000199, 2e-3],
        };
        rec.write(derived, 0, &msg).unwrap();
        rec.write(plain, 0, &msg).unwrap();
        rec.finish().unwrap();
        let s = Session::open(&path).unwrap();
        let text: Vec<String> =
            s.all_raw_messages().map(|m| String::from_utf8(m.unwrap().data.to_vec()).unwrap()).collect();
        let digits_of = |topic: &str| s.channel(topic).and_then(|c| c.float_digits()).map(|d| d.digits());
        (text, digits_of("/derived"), digits_of("/plain"), msg)
    };
    let (text, derived, plain, msg) = read(9);
    println!("9 digits: {}\n   full: {}", text[0], text[1]);
    assert_eq!(
        text[0],
        r#"{"tick":7,"q":[0.984581159,-0.00102823464,0.0,1.0],"omega_rad_s":[13734500.7,39.96,0.002]}"#
    );
    assert_eq!(text[1], serde_json::to_string(&msg).unwrap());
    assert_eq!((derived, plain), (Some(9), None));
    let (text, derived, _, msg) = read(0);
    assert_eq!(text[0], serde_json::to_string(&msg).unwrap());
    assert_eq!(derived, None);
}

/// 10 s of log time at 200 Hz, wall-clock rule out of the way: exactly 10 chunks, each
/// spanning 199 ticks = 0.995 s.
#[test]
fn chunks_close_every_second_of_log_time() {
    let dir = TempDir::new("log-rule");
    let path = dir.path().join("s.mcap");
    let cfg = RecorderConfig { chunk_wall_period_s: 3600.0, ..RecorderConfig::default() };
    let stats = write_sample(&path, &cfg, 2000);
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let spans: Vec<f64> =
        summary.chunk_indexes.iter().map(|c| (c.message_end_time - c.message_start_time) as f64 * 1e-9).collect();
    println!("{} chunks, log-time spans {spans:?} s", spans.len());
    assert_eq!(stats.chunks, 10);
    assert_eq!(spans.len(), 10);
    assert!(spans.iter().all(|&s| (s - 0.995).abs() < 1e-12));
}

/// A recorder that goes quiet still closes its chunk after the wall period, so a copy of the
/// file taken while it is open (what a kill leaves) holds the messages.
#[test]
fn wall_clock_rule_closes_an_idle_chunk() {
    let dir = TempDir::new("wall-rule");
    let path = dir.path().join("s.mcap");
    let cfg = RecorderConfig { chunk_log_period_s: 3600.0, chunk_wall_period_s: 0.05, ..RecorderConfig::default() };
    let mut rec = Recorder::create_with(&path, sample_info(), &cfg).unwrap();
    let ch = rec.add_channel_for::<Attitude>(TOPICS[0]).unwrap();
    for tick in 0..3 {
        rec.write(ch, tick * TICK_NS, &attitude(tick)).unwrap();
    }
    let killed = dir.path().join("killed.mcap");
    std::fs::copy(&path, &killed).unwrap();
    let before = Session::open(&killed).unwrap();
    std::thread::sleep(Duration::from_millis(80));
    assert!(rec.poll().unwrap(), "poll after the wall period must close the chunk");
    std::fs::copy(&path, &killed).unwrap();
    let after = Session::open(&killed).unwrap();
    println!(
        "copy before the wall period: {} messages; after poll: {}",
        before.total_messages(),
        after.total_messages()
    );
    assert!(matches!(after.completeness(), Completeness::Recovered(_)));
    assert_eq!(after.message_count(TOPICS[0]), Some(3));
    let stats = rec.finish().unwrap();
    assert_eq!(stats.messages, 3);
}

/// A burst cannot make a huge chunk: the size rule closes each one just past the limit.
#[test]
fn chunks_close_at_max_bytes() {
    let dir = TempDir::new("size-rule");
    let path = dir.path().join("s.mcap");
    let cfg = RecorderConfig {
        chunk_log_period_s: 3600.0,
        chunk_wall_period_s: 3600.0,
        max_chunk_bytes: 4096,
        ..RecorderConfig::default()
    };
    let stats = write_sample(&path, &cfg, 500);
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let sizes: Vec<u64> = summary.chunk_indexes.iter().map(|c| c.uncompressed_size).collect();
    let largest = (0..500)
        .flat_map(|t| [serde_json::to_vec(&attitude(t)), serde_json::to_vec(&wheels(t)), serde_json::to_vec(&event(t))])
        .map(|j| j.unwrap().len() as u64 + MESSAGE_RECORD_OVERHEAD)
        .max()
        .unwrap();
    println!(
        "{} chunks for {} messages; sizes {sizes:?} B (limit 4096, largest message record {largest} B)",
        sizes.len(),
        stats.messages
    );
    // A chunk closes at the first message that finds it at or over the limit. (The first
    // chunk also holds the schemas and channels, whose size is estimated; the last is partial.)
    let middle = &sizes[1..sizes.len() - 1];
    assert!(middle.iter().all(|&s| (4096..4096 + largest).contains(&s)), "{sizes:?}");
    assert!(sizes.len() as u64 >= stats.messages * 100 / (4096 + largest));
}

#[test]
fn errors_say_what_and_where() {
    let dir = TempDir::new("errors");
    let missing = dir.path().join("no-such-folder").join("s.mcap");
    let e = Recorder::create(&missing, sample_info()).err().unwrap().to_string();
    println!("{e}");
    assert!(e.contains("no-such-folder") && e.contains("create the session file"));

    let path = dir.path().join("s.mcap");
    let mut rec = Recorder::create(&path, sample_info()).unwrap();
    rec.add_channel_for::<Attitude>(TOPICS[0]).unwrap();
    let e = rec.add_channel_for::<Wheels>(TOPICS[0]).unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains("/fsw/attitude") && e.contains("twice"));
    let e = rec.write(ChannelId(7), 0, &attitude(0)).unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains("s.mcap") && e.contains("channel with id 7"));
    let bad_cfg = RecorderConfig { chunk_log_period_s: -1.0, ..RecorderConfig::default() };
    let e = Recorder::create_with(&path, sample_info(), &bad_cfg).err().unwrap().to_string();
    assert!(e.contains("chunk_log_period_s"));
}

/// Every way the recorder benchmark writes (`Recorder::write`, `write_json` without chunk CRCs,
/// `RecorderThread` with a blocking sender) keeps every message: the checks the benchmark makes,
/// on 200 ticks. The speeds it prints are `platform bench --recorder`'s business.
#[test]
fn every_way_in_keeps_every_message() {
    let dir = TempDir::new("throughput");
    crate::bench::recorder::throughput(dir.path(), 200).unwrap();
}
