//! The Comedi driver end to end on [`FakeDevice`]s (and, with the `comedi` feature, what can be
//! checked of libcomedi without boards). Each test prints the figures it checks.

use super::channel_map::{AnalogIn, AnalogOut, ChannelMap, DigitalIn, DigitalOut, RangeSpec};
use super::device::{self, DaqError, Insn, Range};
use super::fake::FakeDevice;
use super::*;
use crate::hardware::dmu::DMU_FRAME_LEN;
use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};

fn map() -> ChannelMap {
    match ChannelMap::default_map() {
        Ok(m) => m,
        Err(e) => panic!("assets/comedi.toml: {e}"),
    }
}

/// The shipped map's three boards as fakes, by device file.
fn fakes() -> HashMap<PathBuf, FakeDevice> {
    HashMap::from([
        (PathBuf::from("/dev/comedi0"), FakeDevice::pci_6023e()),
        (PathBuf::from("/dev/comedi1"), FakeDevice::pci_6023e()),
        (PathBuf::from("/dev/comedi2"), FakeDevice::pci_6703()),
    ])
}

/// Opens what `fakes` holds; any other file is missing, as `comedi_open` reports it.
fn opener(mut fakes: HashMap<PathBuf, FakeDevice>) -> impl FnMut(&Path) -> Result<FakeDevice, DaqError> {
    move |p: &Path| fakes.remove(p).ok_or_else(|| DaqError::new(libc::ENOENT, "comedi_open: No such file or directory"))
}

fn open(map: &ChannelMap, fakes: HashMap<PathBuf, FakeDevice>) -> Result<ComediBoards<FakeDevice>, HardwareError> {
    ComediBoards::open(map, opener(fakes))
}

fn open_ok() -> ComediBoards<FakeDevice> {
    match open(&map(), fakes()) {
        Ok(b) => b,
        Err(e) => panic!("open: {e}"),
    }
}

fn zero_inputs() -> RawInputs {
    RawInputs {
        t_s: 0.0,
        sun_v: [0.0; 2],
        sun_present: false,
        gyro_v: [0.0; 3],
        mag_v: [0.0; 3],
        gimbal_angle_v: [0.0; 4],
        gimbal_rate_v: [0.0; 4],
        tach_v: [0.0; 4],
        supply_pressure_v: 0.0,
        regulated_pressure_v: 0.0,
        dmu_frame: [0; DMU_FRAME_LEN],
    }
}

/// `name` or `name[i]` → JSON leaf, for every leaf of a serialised struct but `skip`.
fn leaves(v: &serde_json::Value, skip: &[&str]) -> Vec<(String, serde_json::Value)> {
    let mut out = Vec::new();
    let Some(obj) = v.as_object() else { panic!("not an object: {v}") };
    for (k, x) in obj {
        if skip.contains(&k.as_str()) {
            continue;
        }
        match x.as_array() {
            Some(a) => out.extend(a.iter().enumerate().map(|(i, e)| (format!("{k}[{i}]"), e.clone()))),
            None => out.push((k.clone(), x.clone())),
        }
    }
    out
}

fn json<T: serde::Serialize>(t: &T) -> serde_json::Value {
    serde_json::to_value(t).expect("serialises")
}

#[test]
fn the_field_lists_are_every_field_of_raw_inputs_and_outputs() {
    // From the structs themselves (serde), so a field added to RawInputs/RawOutputs and not to
    // the map's field lists fails here.
    let ins = leaves(&json(&zero_inputs()), &["t_s", "dmu_frame"]);
    let analog: BTreeSet<String> = ins.iter().filter(|(_, v)| v.is_number()).map(|(k, _)| k.clone()).collect();
    let digital: BTreeSet<String> = ins.iter().filter(|(_, v)| v.is_boolean()).map(|(k, _)| k.clone()).collect();
    let outs = leaves(&json(&RawOutputs::default()), &[]);
    let analog_out: BTreeSet<String> = outs.iter().filter(|(_, v)| v.is_number()).map(|(k, _)| k.clone()).collect();
    let digital_out: BTreeSet<String> = outs.iter().filter(|(_, v)| v.is_boolean()).map(|(k, _)| k.clone()).collect();
    println!(
        "RawInputs: {} analog + {} digital board-level fields; RawOutputs: {} analog + {} digital",
        analog.len(),
        digital.len(),
        analog_out.len(),
        digital_out.len()
    );
    assert_eq!(analog, AnalogIn::all().into_iter().map(AnalogIn::name).collect());
    assert_eq!(digital, DigitalIn::all().into_iter().map(DigitalIn::name).collect());
    assert_eq!(analog_out, AnalogOut::all().into_iter().map(AnalogOut::name).collect());
    assert_eq!(digital_out, DigitalOut::all().into_iter().map(DigitalOut::name).collect());
    assert_eq!((analog.len(), digital.len(), analog_out.len(), digital_out.len()), (22, 1, 8, 12));

    // Each accessor reaches the field it is named after.
    for (k, f) in AnalogIn::all().into_iter().enumerate() {
        let mut raw = zero_inputs();
        f.store(&mut raw, k as f64 + 1.0);
        let hit: Vec<_> = leaves(&json(&raw), &["t_s", "dmu_frame"])
            .into_iter()
            .filter(|(_, v)| v.is_number() && *v != 0.0)
            .collect();
        assert_eq!(hit, vec![(f.name(), serde_json::json!(k as f64 + 1.0))]);
    }
    let mut raw = zero_inputs();
    DigitalIn::SunPresent.store(&mut raw, true);
    assert!(raw.sun_present);
    let mut out = RawOutputs::default();
    for (k, v) in out.wheel_torque_v.iter_mut().chain(out.gimbal_rate_v.iter_mut()).enumerate() {
        *v = k as f64 + 1.0;
    }
    let got: Vec<f64> = AnalogOut::all().into_iter().map(|f| f.get(&out)).collect();
    assert_eq!(got, (1..=8).map(f64::from).collect::<Vec<_>>());
    for f in DigitalOut::all() {
        let mut out = RawOutputs::default();
        match f {
            DigitalOut::GimbalLock(i) => out.gimbal_lock[i] = true,
            DigitalOut::Valve(i) => out.valves[i] = true,
        }
        let on: Vec<DigitalOut> = DigitalOut::all().into_iter().filter(|g| g.get(&out)).collect();
        assert_eq!(on, vec![f]);
    }
}

#[test]
fn the_shipped_map_maps_every_field_once() {
    let m = map();
    println!(
        "assets/comedi.toml: {} boards; {} analog in, {} digital in, {} analog out, {} digital out",
        m.boards.len(),
        m.analog_in.len(),
        m.digital_in.len(),
        m.analog_out.len(),
        m.digital_out.len()
    );
    for b in &m.boards {
        println!("  {} = {} ({} under {})", b.name, b.device, b.board_name, b.driver);
    }
    assert_eq!((m.analog_in.len(), m.digital_in.len(), m.analog_out.len(), m.digital_out.len()), (22, 1, 8, 12));
    // The paper's split: analog inputs on the 6023E boards, analog outputs on the 6703, the
    // valves and relays on the 6023E's digital lines.
    let board = |i: usize| m.boards[i].board_name.as_str();
    assert!(m.analog_in.iter().all(|e| board(e.at.board) == "pci-6023e"));
    assert!(m.analog_out.iter().all(|e| board(e.at.board) == "PCI-6703"));
    assert!(m.digital_out.iter().all(|e| board(e.at.board) == "pci-6023e"));
}

/// The shipped map with `from` replaced by `to` (which must occur).
fn edited(from: &str, to: &str) -> Result<ChannelMap, String> {
    assert!(ChannelMap::DEFAULT_TOML.contains(from), "the map has no `{from}`");
    ChannelMap::parse(&ChannelMap::DEFAULT_TOML.replacen(from, to, 1)).map_err(|e| e.to_string())
}

#[test]
fn map_errors_name_the_key() {
    let gyro0 = r#"{ field = "gyro_v[0]", board = "ai0", subdevice = 0, channel = 2, range_v = 5.0, aref = "ground" }"#;
    let cases: Vec<(&str, String, &str, Vec<&str>)> = vec![
        (
            "unknown key",
            gyro0.into(),
            r#"{ field = "gyro_v[0]", board = "ai0", subdevice = 0, channel = 2, range_v = 5.0, aref = "ground", gain = 2 }"#,
            vec!["gain"],
        ),
        (
            "duplicate field",
            gyro0.into(),
            r#"{ field = "gyro_v[1]", board = "ai0", subdevice = 0, channel = 2, range_v = 5.0, aref = "ground" }"#,
            vec!["inputs.analog[3].field", "gyro_v[1]", "twice", "inputs.analog[2]"],
        ),
        ("missing field", format!("  {gyro0},\n"), "", vec!["inputs.analog", "no channel for gyro_v[0]"]),
        (
            "shared channel",
            gyro0.into(),
            r#"{ field = "gyro_v[0]", board = "ai0", subdevice = 0, channel = 1, range_v = 5.0, aref = "ground" }"#,
            vec!["inputs.analog[2]", "channel 1", "inputs.sun_v[1]"],
        ),
        (
            "unknown board",
            gyro0.into(),
            r#"{ field = "gyro_v[0]", board = "ai7", subdevice = 0, channel = 2, range_v = 5.0, aref = "ground" }"#,
            vec!["inputs.analog[2].board", "ai7", "ai0, ai1, ao"],
        ),
        (
            "two ranges",
            gyro0.into(),
            r#"{ field = "gyro_v[0]", board = "ai0", subdevice = 0, channel = 2, range_v = 5.0, range_index = 1, aref = "ground" }"#,
            vec!["inputs.analog[2]", "not both"],
        ),
        (
            "bad range",
            gyro0.into(),
            r#"{ field = "gyro_v[0]", board = "ai0", subdevice = 0, channel = 2, range_v = -5.0, aref = "ground" }"#,
            vec!["inputs.analog[2].range_v", "positive"],
        ),
        (
            "bad aref",
            gyro0.into(),
            r#"{ field = "gyro_v[0]", board = "ai0", subdevice = 0, channel = 2, range_v = 5.0, aref = "earth" }"#,
            vec!["earth", "ground"],
        ),
        (
            "field in the wrong section",
            gyro0.into(),
            r#"{ field = "wheel_torque_v[0]", board = "ai0", subdevice = 0, channel = 2, range_v = 5.0, aref = "ground" }"#,
            vec!["inputs.analog[2].field", "wheel_torque_v[0]", "outputs.analog"],
        ),
        (
            "output on an input's line",
            r#"{ field = "valves[0]", board = "ai0", subdevice = 2, channel = 0 }"#.into(),
            r#"{ field = "valves[0]", board = "ai1", subdevice = 2, channel = 4 }"#,
            vec!["outputs.digital[4]", "outputs.valves[0]", "inputs.sun_present"],
        ),
        (
            "same device twice",
            r#"device = "/dev/comedi1""#.into(),
            r#"device = "/dev/comedi0""#,
            vec!["board[1].device", "/dev/comedi0"],
        ),
    ];
    for (what, from, to, want) in cases {
        let e = match edited(&from, to) {
            Ok(_) => panic!("{what}: accepted"),
            Err(e) => e,
        };
        println!("{what}: {e}");
        for w in want {
            assert!(e.contains(w), "{what}: `{w}` not in: {e}");
        }
    }
}

#[test]
fn the_maps_ranges_are_the_rig_files() {
    // The sensor models quantise at each sensor's adc_range_v (assets/iacs.toml); the boards must
    // be set to the same ranges.
    let rig: toml::Value = toml::from_str(crate::sim::config::RigConfig::DEFAULT_TOML).expect("iacs.toml");
    let get = |path: &[&str]| -> f64 {
        let mut v = &rig;
        for p in path {
            v = v.get(p).unwrap_or_else(|| panic!("iacs.toml has no {}", path.join(".")));
        }
        v.as_float().unwrap_or_else(|| panic!("{} is not a number", path.join(".")))
    };
    let m = map();
    for e in &m.analog_in {
        let sensor = match e.field {
            AnalogIn::SunV(_) => "sun_sensor",
            AnalogIn::GyroV(_) => "rate_gyro",
            AnalogIn::MagV(_) => "magnetometer",
            AnalogIn::GimbalAngleV(_) => "gimbal_potentiometer",
            AnalogIn::GimbalRateV(_) => "gimbal_rate",
            AnalogIn::TachV(_) => "tachometer",
            AnalogIn::SupplyPressureV => "supply_pressure",
            AnalogIn::RegulatedPressureV => "regulated_pressure",
        };
        let want = get(&["sensors", sensor, "adc_range_v"]);
        println!("inputs.{}: map {}, iacs.toml sensors.{sensor}.adc_range_v = ±{want} V", e.field.name(), e.range);
        assert_eq!(e.range, RangeSpec::BipolarVolts(want));
    }
    let dac = get(&["daq", "dac_range_v"]);
    println!("outputs: daq.dac_range_v = ±{dac} V");
    assert!(m.analog_out.iter().all(|e| e.range == RangeSpec::BipolarVolts(dac)));
}

#[test]
fn conversions_follow_the_range_table() {
    let r5 = Range::bipolar(5.0);
    let r10 = Range::bipolar(10.0);
    let lsb5 = 10.0 / 4095.0;
    for (counts, volts) in [(0, -5.0), (4095, 5.0), (2048, -5.0 + 2048.0 * lsb5), (1024, -5.0 + 1024.0 * lsb5)] {
        let got = device::counts_to_volts(counts, &r5, 0xfff);
        println!("±5 V, 12-bit: {counts} counts -> {got:.6} V (want {volts:.6})");
        assert!((got - volts).abs() < 1e-12);
    }
    let cases = [
        (0.0, 32768),
        (f64::NAN, 32768),
        (10.0, 65535),
        (12.0, 65535),
        (-10.0, 0),
        (-1e9, 0),
        (f64::INFINITY, 65535),
        (f64::NEG_INFINITY, 0),
        (1.0, 36044),
        (-2.5, 24576),
    ];
    for (volts, counts) in cases {
        let got = device::volts_to_counts(volts, &r10, 0xffff);
        println!("±10 V, 16-bit: {volts} V -> {got} counts (want {counts})");
        assert_eq!(got, counts);
    }
    // Round trip within half a count everywhere.
    let lsb10 = 20.0 / 65535.0;
    let worst = (0..=2000)
        .map(|i| -10.0 + 0.01 * f64::from(i))
        .map(|v| (device::counts_to_volts(device::volts_to_counts(v, &r10, 0xffff), &r10, 0xffff) - v).abs())
        .fold(0.0, f64::max);
    println!("±10 V, 16-bit round trip: worst error {:.3e} V = {:.3} LSB", worst, worst / lsb10);
    assert!(worst <= 0.5 * lsb10 + 1e-12);
}

#[test]
fn a_read_and_a_write_round_trip_through_the_map() {
    let m = map();
    let mut boards = open_ok();
    // Inputs: a distinct voltage on every analog channel, as counts on the fake.
    let mut want = Vec::new();
    for (k, e) in m.analog_in.iter().enumerate() {
        let RangeSpec::BipolarVolts(span) = e.range else { panic!("shipped map uses range_v") };
        let volts = span * (0.9 * (1.3 * k as f64 + 0.4).sin());
        let counts = ((volts + span) / (2.0 * span) * 4095.0).round() as u32;
        let name = &m.boards[e.at.board].name;
        let dev = boards.device_mut(name).expect("board");
        assert!(dev.set_counts(e.at.subdevice, e.at.channel, counts));
        want.push((e.field, volts, 2.0 * span / 4095.0));
    }
    // sun_present on its line (ai1 line 4).
    let sp = m.digital_in[0].at;
    boards.device_mut(&m.boards[sp.board].name).expect("board").set_pins(sp.subdevice, 1 << sp.channel);
    let mut raw = zero_inputs();
    raw.t_s = 12.5;
    raw.dmu_frame[0] = 0xFF;
    boards.read_inputs(&mut raw).expect("read");
    let got = leaves(&json(&raw), &["t_s", "dmu_frame"]);
    for (field, volts, lsb) in &want {
        let v = got.iter().find(|(k, _)| *k == field.name()).and_then(|(_, v)| v.as_f64()).expect("field");
        println!(
            "inputs.{:<22} set {:+.5} V, read {:+.5} V, error {:.2} LSB (1 LSB = {:.3} mV)",
            field.name(),
            volts,
            v,
            (v - volts).abs() / lsb,
            lsb * 1e3
        );
        assert!((v - volts).abs() <= *lsb, "{} off by more than one LSB", field.name());
    }
    println!(
        "inputs.sun_present: {}; t_s {} and dmu_frame[0] {:#x} left alone",
        raw.sun_present, raw.t_s, raw.dmu_frame[0]
    );
    assert!(raw.sun_present);
    assert_eq!((raw.t_s, raw.dmu_frame[0]), (12.5, 0xFF));

    // Outputs.
    let out = RawOutputs {
        wheel_torque_v: [1.0, -2.5, 9.99, 12.0],
        gimbal_rate_v: [f64::NAN, -12.0, 0.0, 5.0],
        gimbal_lock: [false, true, false, true],
        valves: [true, false, false, true, false, true, true, false],
    };
    boards.write_outputs(&out).expect("write");
    // Hand-computed: counts = round((v + 10) / 20 * 65535), clamped, NaN as 0 V.
    let expected = [36044, 24576, 65502, 65535, 32768, 0, 32768, 49151];
    let ao = boards.device("ao").expect("ao");
    for (k, e) in m.analog_out.iter().enumerate() {
        let c = ao.counts(e.at.subdevice, e.at.channel).expect("channel");
        let commanded = e.field.get(&out);
        let back = device::counts_to_volts(c, &Range::bipolar(10.0), 0xffff);
        println!(
            "outputs.{:<18} {commanded:+} V -> channel {} = {c} counts (want {}), {back:+.5} V",
            e.field.name(),
            e.at.channel,
            expected[k]
        );
        assert_eq!(c, expected[k]);
    }
    let ai0 = boards.device("ai0").expect("ai0").lines(2).expect("dio");
    let ai1 = boards.device("ai1").expect("ai1").lines(2).expect("dio");
    let valves = out.valves.iter().enumerate().fold(0, |m, (i, v)| m | u32::from(*v) << i);
    let locks = out.gimbal_lock.iter().enumerate().fold(0, |m, (i, v)| m | u32::from(*v) << i);
    println!(
        "ai0 DIO lines {ai0:#010b} (valves {valves:#010b}); ai1 DIO lines {ai1:#010b} (relays {locks:#06b}, sun_present on line 4)"
    );
    assert_eq!(ai0, valves);
    assert_eq!(ai1 & 0xf, locks);
    assert_eq!(boards.device("ai1").expect("ai1").output_lines(2), Some(0x0f), "lines 0-3 out, line 4 in");
    assert_eq!(boards.device("ai0").expect("ai0").output_lines(2), Some(0xff));
}

#[test]
fn safe_zeroes_the_outputs() {
    let m = map();
    let mut boards = open_ok();
    let busy =
        RawOutputs { wheel_torque_v: [5.0; 4], gimbal_rate_v: [-3.0; 4], gimbal_lock: [false; 4], valves: [true; 8] };
    boards.write_outputs(&busy).expect("write");
    boards.safe().expect("safe");
    let ao = boards.device("ao").expect("ao");
    let counts: Vec<u32> = m.analog_out.iter().map(|e| ao.counts(e.at.subdevice, e.at.channel).unwrap_or(0)).collect();
    let volts: Vec<f64> = counts.iter().map(|c| device::counts_to_volts(*c, &Range::bipolar(10.0), 0xffff)).collect();
    let ai0 = boards.device("ai0").expect("ai0").lines(2);
    let ai1 = boards.device("ai1").expect("ai1").lines(2).map(|l| l & 0xf);
    println!(
        "after safe(): AO counts {counts:?} ({:.5} V max), valves {ai0:?}, relays {ai1:?}",
        volts.iter().fold(0.0f64, |a, v| a.max(v.abs()))
    );
    assert!(counts.iter().all(|c| *c == 32768), "mid code, 0 V on the offset-binary DAC");
    assert!(volts.iter().all(|v| v.abs() < 20.0 / 65535.0));
    assert_eq!(ai0, Some(0), "every valve closed");
    assert_eq!(ai1, Some(0xf), "every gimbal locked (RawOutputs::safe)");
}

#[test]
fn open_latches_safe_levels_before_it_drives_the_lines() {
    let mut f = fakes();
    // Leftovers of a previous program: every latch high, all analog outputs at full scale.
    for p in ["/dev/comedi0", "/dev/comedi1"] {
        let d = f.get_mut(Path::new(p)).expect("fake");
        let mut bits = [Insn::Bits { subdevice: 2, mask: 0xff, bits: 0xff }];
        d.do_insnlist(&mut bits).expect("preset");
    }
    let ao = f.get_mut(Path::new("/dev/comedi2")).expect("fake");
    for c in 0..16 {
        assert!(ao.set_counts(0, c, 0xffff));
    }
    let boards = open(&map(), f).expect("open");
    let ai0 = boards.device("ai0").expect("ai0");
    let ai1 = boards.device("ai1").expect("ai1");
    println!("lines as they turned to outputs: ai0 {:?}; ai1 {:?}", ai0.driven(), ai1.driven());
    assert_eq!(ai0.driven().len(), 8);
    assert!(ai0.driven().iter().all(|(_, _, level)| !level), "no valve drove open");
    assert_eq!(ai1.driven().len(), 4);
    assert!(ai1.driven().iter().all(|(_, _, level)| *level), "the relays drove locked");
    let ao = boards.device("ao").expect("ao");
    assert!((0..8).all(|c| ao.counts(0, c) == Some(32768)), "0 V on every used analog output after open");
}

#[test]
fn one_instruction_list_per_board_per_tick() {
    let mut boards = open_ok();
    let calls = |b: &ComediBoards<FakeDevice>| -> Vec<usize> {
        ["ai0", "ai1", "ao"].iter().map(|n| b.device(n).map_or(0, |d| d.insnlist_calls())).collect()
    };
    let at_open = calls(&boards);
    let mut raw = zero_inputs();
    let ticks = 200;
    for _ in 0..ticks {
        boards.read_inputs(&mut raw).expect("read");
        boards.write_outputs(&RawOutputs::safe()).expect("write");
    }
    let after = calls(&boards);
    let per_tick: Vec<f64> = after.iter().zip(&at_open).map(|(a, b)| (a - b) as f64 / f64::from(ticks)).collect();
    println!("instruction lists (reads, writes) per board: {:?}", boards.list_sizes());
    println!("comedi_do_insnlist calls at open {at_open:?}, per tick after {per_tick:?} (ai0, ai1, ao)");
    // ai0 and ai1: one read list + one write list a tick; ao has no inputs: one write list.
    assert_eq!(per_tick, vec![2.0, 2.0, 1.0]);
    assert_eq!(
        boards.list_sizes(),
        vec![("ai0".to_string(), 10, 1), ("ai1".to_string(), 13, 1), ("ao".to_string(), 0, 8)]
    );
}

#[test]
fn a_failing_board_is_lost_or_retried_and_named() {
    let mut boards = open_ok();
    let mut raw = zero_inputs();
    boards.device_mut("ai1").expect("ai1").fail_with(Some(libc::EIO));
    let e = boards.read_inputs(&mut raw).unwrap_err();
    println!("EIO on ai1: {e}");
    assert!(matches!(e, HardwareError::Retry(_)) && e.to_string().contains("/dev/comedi1"));
    boards.device_mut("ai1").expect("ai1").fail_with(Some(libc::ENODEV));
    let e = boards.read_inputs(&mut raw).unwrap_err();
    println!("ENODEV on ai1: {e}");
    assert!(matches!(e, HardwareError::Lost(_)) && e.to_string().contains("/dev/comedi1"));
    // A write still reaches the other boards; the lost one is reported.
    let ao_before = boards.device("ao").expect("ao").insnlist_calls();
    let e = boards.write_outputs(&RawOutputs::safe()).unwrap_err();
    println!(
        "write with ai1 gone: {e}; ao lists {} -> {}",
        ao_before,
        boards.device("ao").expect("ao").insnlist_calls()
    );
    assert!(matches!(e, HardwareError::Lost(_)));
    assert_eq!(boards.device("ao").expect("ao").insnlist_calls(), ao_before + 1);
    boards.device_mut("ai1").expect("ai1").fail_with(None);
    boards.read_inputs(&mut raw).expect("back");
}

fn refused(r: Result<ComediBoards<FakeDevice>, HardwareError>) -> String {
    match r {
        Err(e @ HardwareError::Refused(_)) => e.to_string(),
        Err(e) => panic!("not Refused: {e}"),
        Ok(_) => panic!("opened"),
    }
}

#[test]
fn open_refuses_a_missing_device() {
    let mut f = fakes();
    f.remove(Path::new("/dev/comedi1"));
    let e = refused(open(&map(), f));
    println!("{e}");
    assert!(e.contains("/dev/comedi1") && e.contains("ai1") && e.contains("No such file"), "{e}");
}

#[test]
fn open_refuses_a_wrong_board() {
    let mut f = fakes();
    f.insert(PathBuf::from("/dev/comedi0"), FakeDevice::pci_6023e().renamed("pci-6024e"));
    let e = refused(open(&map(), f));
    println!("{e}");
    assert!(e.contains("/dev/comedi0") && e.contains("pci-6024e") && e.contains("pci-6023e"), "{e}");
    // The 6703 where a 6023E should be.
    let mut f = fakes();
    f.insert(PathBuf::from("/dev/comedi1"), FakeDevice::pci_6703());
    let e = refused(open(&map(), f));
    println!("{e}");
    assert!(e.contains("/dev/comedi1") && e.contains("PCI-6703") && e.contains("ni_670x"), "{e}");
}

#[test]
fn open_refuses_a_channel_subdevice_or_range_the_board_lacks() {
    let gyro0 = r#"{ field = "gyro_v[0]", board = "ai0", subdevice = 0, channel = 2, range_v = 5.0, aref = "ground" }"#;
    let cases = [
        (
            "channel",
            r#"{ field = "gyro_v[0]", board = "ai0", subdevice = 0, channel = 16, range_v = 5.0, aref = "ground" }"#,
            vec!["/dev/comedi0", "inputs.gyro_v[0]", "channel 16", "16 channels"],
        ),
        (
            "subdevice",
            r#"{ field = "gyro_v[0]", board = "ai0", subdevice = 14, channel = 2, range_v = 5.0, aref = "ground" }"#,
            vec!["/dev/comedi0", "inputs.gyro_v[0]", "subdevice 14 does not exist"],
        ),
        (
            "subdevice kind",
            r#"{ field = "gyro_v[0]", board = "ai0", subdevice = 1, channel = 2, range_v = 5.0, aref = "ground" }"#,
            vec!["/dev/comedi0", "subdevice 1 is unused, not analog input"],
        ),
        (
            "range",
            r#"{ field = "gyro_v[0]", board = "ai0", subdevice = 0, channel = 2, range_v = 2.5, aref = "ground" }"#,
            vec!["/dev/comedi0", "no ±2.5 V range", "±10 V, ±5 V, ±0.5 V, ±0.05 V"],
        ),
        (
            "range index",
            r#"{ field = "gyro_v[0]", board = "ai0", subdevice = 0, channel = 2, range_index = 4, aref = "ground" }"#,
            vec!["/dev/comedi0", "range index 4 does not exist"],
        ),
    ];
    for (what, to, want) in cases {
        let m = edited(gyro0, to).expect("the map itself is valid");
        let e = refused(open(&m, fakes()));
        println!("{what}: {e}");
        for w in want {
            assert!(e.contains(w), "{what}: `{w}` not in: {e}");
        }
    }
    // A valve on a 6023E line that does not exist.
    let m = edited(
        r#"{ field = "valves[7]", board = "ai0", subdevice = 2, channel = 7 }"#,
        r#"{ field = "valves[7]", board = "ai0", subdevice = 2, channel = 8 }"#,
    )
    .expect("valid map");
    let e = refused(open(&m, fakes()));
    println!("digital line: {e}");
    assert!(e.contains("outputs.valves[7]") && e.contains("channel 8"), "{e}");
    // The 6023E takes a differential reference too.
    let m = edited(gyro0, &gyro0.replace("ground", "diff")).expect("valid map");
    assert!(open(&m, fakes()).is_ok());
}

/// The table under `## Wiring (channel map)` in docs/hardware.md.
fn doc_table(doc: &str) -> Option<String> {
    let (_, after) = doc.split_once("## Wiring (channel map)\n")?;
    let lines: Vec<&str> =
        after.lines().skip_while(|l| !l.starts_with('|')).take_while(|l| l.starts_with('|')).collect();
    Some(lines.iter().map(|l| format!("{l}\n")).collect())
}

#[test]
fn the_wiring_table_in_the_docs_is_the_maps() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/hardware.md");
    let doc = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let want = map().wiring_table();
    let have = doc_table(&doc).unwrap_or_else(|| panic!("docs/hardware.md has no `## Wiring (channel map)` heading"));
    if std::env::var("IACS_WRITE_DOCS").is_ok_and(|v| v == "1") && have != want {
        let fixed = if have.is_empty() {
            // No table yet: at the end of the section.
            let start = doc.find("## Wiring (channel map)\n").unwrap_or(0);
            let end = doc[start + 1..].find("\n## ").map_or(doc.len(), |i| start + 1 + i + 1);
            let gap = if end < doc.len() { "\n" } else { "" };
            format!("{}\n\n{want}{gap}{}", doc[..end].trim_end(), &doc[end..])
        } else {
            doc.replacen(&have, &want, 1)
        };
        std::fs::write(&path, fixed).expect("write docs/hardware.md");
        println!("rewrote the table in {}", path.display());
        return;
    }
    println!(
        "wiring table: {} rows generated from assets/comedi.toml, {} in docs/hardware.md",
        want.lines().count() - 2,
        have.lines().count().saturating_sub(2)
    );
    if have != want {
        let (h, w): (Vec<&str>, Vec<&str>) = (have.lines().collect(), want.lines().collect());
        for l in &h {
            if !w.contains(l) {
                println!("- {l}");
            }
        }
        for l in &w {
            if !h.contains(l) {
                println!("+ {l}");
            }
        }
        panic!(
            "docs/hardware.md's wiring table differs from assets/comedi.toml (- doc, + map); regenerate with\n    \
             IACS_WRITE_DOCS=1 cargo test -p platform --lib the_wiring_table_in_the_docs_is_the_maps"
        );
    }
}

#[cfg(feature = "comedi")]
mod with_libcomedi {
    use super::*;
    use crate::hardware::comedi::ffi::{self, ComediDevice, ComediInsn, ComediInsnlist, ComediRange};
    use std::mem::{offset_of, size_of};

    #[test]
    fn struct_layouts_match_comedi_h() {
        // A C program built against the installed headers prints what the Rust side must match.
        let dir = std::env::temp_dir().join(format!("iacs-comedi-layout-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let src = dir.join("layout.c");
        std::fs::write(
            &src,
            r#"#include <stdio.h>
#include <stddef.h>
#include <comedilib.h>
int main(void) {
    printf("%zu %zu %zu %zu %zu %zu\n", sizeof(comedi_insn), offsetof(comedi_insn, n), offsetof(comedi_insn, data),
           offsetof(comedi_insn, subdev), offsetof(comedi_insn, chanspec), offsetof(comedi_insn, unused));
    printf("%zu %zu\n", sizeof(comedi_insnlist), offsetof(comedi_insnlist, insns));
    printf("%zu %zu %zu\n", sizeof(comedi_range), offsetof(comedi_range, max), offsetof(comedi_range, unit));
    printf("%zu %u %u %u %u\n", sizeof(lsampl_t), INSN_READ, INSN_WRITE, INSN_BITS, CR_PACK(5, 2, AREF_DIFF));
    return 0;
}
"#,
        )
        .expect("write layout.c");
        let exe = dir.join("layout");
        let cc = std::process::Command::new("cc").arg(&src).arg("-o").arg(&exe).output().expect("run cc");
        assert!(cc.status.success(), "cc: {}", String::from_utf8_lossy(&cc.stderr));
        let out = std::process::Command::new(&exe).output().expect("run layout");
        let c = String::from_utf8_lossy(&out.stdout).into_owned();
        let chan = device::ChanSpec { channel: 5, range: 2, aref: device::Aref::Diff };
        let rust = format!(
            "{} {} {} {} {} {}\n{} {}\n{} {} {}\n{} {} {} {} {}\n",
            size_of::<ComediInsn>(),
            offset_of!(ComediInsn, n),
            offset_of!(ComediInsn, data),
            offset_of!(ComediInsn, subdev),
            offset_of!(ComediInsn, chanspec),
            offset_of!(ComediInsn, unused),
            size_of::<ComediInsnlist>(),
            offset_of!(ComediInsnlist, insns),
            size_of::<ComediRange>(),
            offset_of!(ComediRange, max),
            offset_of!(ComediRange, unit),
            size_of::<ffi::LsamplT>(),
            ffi::INSN_READ,
            ffi::INSN_WRITE,
            ffi::INSN_BITS,
            chan.pack(),
        );
        println!("comedi.h (C):\n{c}Rust:\n{rust}");
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(c, rust);
    }

    #[test]
    fn opening_a_missing_device_says_so() {
        let e = match ComediDevice::open(Path::new("/dev/comedi7")) {
            Ok(_) => panic!("/dev/comedi7 opened: this test expects a machine without it"),
            Err(e) => e,
        };
        println!("ComediDevice::open(/dev/comedi7): {e}");
        assert_eq!(e.errno, libc::ENOENT);
        assert!(e.message.contains("No such file"), "{e}");
        let text = ChannelMap::DEFAULT_TOML.replacen("/dev/comedi0", "/dev/comedi7", 1);
        let m = ChannelMap::parse(&text).expect("map");
        let e = match ComediBoards::open_real(&m) {
            Ok(_) => panic!("opened"),
            Err(e) => e,
        };
        println!("ComediBoards::open_real: {e}");
        assert!(matches!(e, HardwareError::Refused(_)));
        let s = e.to_string();
        assert!(s.contains("/dev/comedi7") && s.contains("ai0") && s.contains("No such file"), "{s}");
    }

    #[test]
    fn our_conversion_is_comedilibs() {
        // Away from the rails (where comedi_to_phys may answer NaN) the two agree to rounding.
        // SAFETY: sets libcomedi's global out-of-range policy; no other thread uses libcomedi here.
        unsafe {
            ffi::comedi_set_global_oor_behavior(ffi::COMEDI_OOR_NUMBER);
        }
        let mut worst = 0.0f64;
        let mut mismatched = 0;
        for (span, maxdata) in [(10.0, 0xffffu32), (5.0, 0xfff), (0.05, 0xfff)] {
            let r = Range::bipolar(span);
            let mut cr = ComediRange { min: -span, max: span, unit: 0 };
            for counts in (1..maxdata).step_by(7) {
                // SAFETY: `cr` is a valid comedi_range for the call.
                let theirs = unsafe { ffi::comedi_to_phys(counts, &mut cr, maxdata) };
                worst = worst.max((theirs - device::counts_to_volts(counts, &r, maxdata)).abs());
            }
            for i in 0..=1000 {
                let v = -span + 2.0 * span * f64::from(i) / 1000.0;
                // SAFETY: as above.
                let theirs = unsafe { ffi::comedi_from_phys(v, &mut cr, maxdata) };
                if theirs != device::volts_to_counts(v, &r, maxdata) {
                    mismatched += 1;
                }
            }
        }
        println!(
            "counts -> volts: worst difference from comedi_to_phys {worst:.3e} V; volts -> counts: {mismatched} of 3003 differ from comedi_from_phys"
        );
        assert!(worst < 1e-12);
        assert_eq!(mismatched, 0);
    }
}
