//! The DMU's wire format: the Crossbow DMU-AHRS angle-mode packet as it arrives on the RS-232
//! line, its decoder, and a framer that finds packets in a free-running byte stream. This is the
//! driver side of the DMU: the simulated DMU (`sim::sensors::dmu`) encodes the same bytes, the
//! serial driver ([`super::dmu_serial`]) reads them off a port, and the flight software's
//! calibration decodes them, so sim and real differ only below the driver.
//!
//! # Angle-mode packet (Crossbow AHRS400/DMU-AHRS User's Manual, doc 7430-0004-01, §3.6
//! "Data Packet Format" and Table 4, angle mode) — [`DMU_FRAME_LEN`] = 30 bytes
//!
//! | byte  | content |
//! |-------|---------|
//! | 0     | header `0xFF` |
//! | 1–6   | roll, pitch, heading: i16 MSB first, `180°/2^15` per count (wraps at ±180°) |
//! | 7–12  | body rates p, q, r: i16, `1.5·RR/2^15` per count (RR the rate range) |
//! | 13–18 | acceleration x, y, z: i16, `1.5·GR/2^15` per count (GR the accelerometer range) |
//! | 19–24 | magnetic field x, y, z: i16, `1.5·MR/2^15` per count (MR the magnetometer range) |
//! | 25–26 | temperature sensor: u16, `T = (counts·5/4096 − 1.375)·44.44` °C |
//! | 27–28 | timer: u16, a free-running counter that counts *down*, one tick per 0.79 µs |
//! | 29    | checksum: the sum of bytes 1–28 modulo 256 |
//!
//! The manual's warning (§3.6): "The header byte FF will likely not be the only FF byte in the
//! data packet": a packet is found by its header *and* its checksum ([`DmuFramer`]). The 1.5 is
//! `wire_full_scale_factor` and the ranges are the unit's (Table 1: ±150 °/s, ±2 g, ±1.25 gauss),
//! read from `[sensors.dmu]` of the rig file ([`DmuWire`]). In continuous mode (command byte
//! `C` after `a` for angle mode, Appendix D) the unit streams packets by itself at 38400 baud.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use shared::units::{DEG_TO_RAD, GAUSS_TO_T};
use std::f64::consts::PI;

/// Bytes in one angle-mode packet (Table 4).
pub const DMU_FRAME_LEN: usize = 30;
/// First byte of every packet.
pub const DMU_HEADER: u8 = 0xFF;
/// A signed 16-bit word's full scale, 2^15 counts.
const WORD_FULL_SCALE: f64 = 32768.0;
/// Number of i16 data words (3 angles + 3 rates + 3 accelerations + 3 fields).
const N_WORDS: usize = 12;
/// Table 4's temperature word: `T = (counts · TEMP_VOLTS / TEMP_COUNTS − TEMP_OFFSET_V) · TEMP_C_PER_V`.
const TEMP_VOLTS: f64 = 5.0;
const TEMP_COUNTS: f64 = 4096.0;
const TEMP_OFFSET_V: f64 = 1.375;
const TEMP_C_PER_V: f64 = 44.44;
/// Byte offsets of the temperature and timer words and of the checksum.
const TEMP_AT: usize = 25;
const TIMER_AT: usize = 27;
const CHECKSUM_AT: usize = DMU_FRAME_LEN - 1;

/// What the decoder must know of the unit: its ranges and the packet's scale factor
/// (`[sensors.dmu]` of the rig file), and the timer's tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DmuWire {
    /// A word spans this multiple of each sensor's range (Table 4: 1.5).
    pub wire_full_scale_factor: f64,
    pub rate_range_deg_s: f64,
    pub accel_range_g: f64,
    pub mag_range_gauss: f64,
    /// The `1 g` of the accelerometer range [m/s²].
    pub gravity_m_s2: f64,
    /// The timer word's tick [µs] (Table 4: 0.79).
    pub timer_tick_us: f64,
    /// How often the unit sends a packet [s]: the lost-packet count's unit.
    pub packet_period_s: f64,
}

/// One DMU packet in SI: what the on-board computer parses from the serial line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DmuFrame {
    pub roll_rad: f64,
    pub pitch_rad: f64,
    pub heading_rad: f64,
    /// Body rates p, q, r [rad/s].
    pub rate_rad_s: Vector3<f64>,
    /// Specific force, body axes [m/s²].
    pub accel_m_s2: Vector3<f64>,
    /// Magnetic field, body axes [T].
    pub mag_t: Vector3<f64>,
    /// The unit's temperature sensor [°C].
    pub temperature_c: f64,
    /// The free-running timer word (counts down, one tick per `timer_tick_us`).
    pub timer: u16,
}

/// Why a byte string is not a DMU packet.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DmuFrameError {
    #[error("DMU packet must be {expected} bytes, got {got}")]
    Length { expected: usize, got: usize },
    #[error("DMU packet header is {got:#04x}, expected {expected:#04x}")]
    Header { got: u8, expected: u8 },
    #[error("DMU packet checksum is {got:#04x}, computed {computed:#04x}")]
    Checksum { got: u8, computed: u8 },
}

/// The checksum over a packet's bytes 1–28: their sum modulo 256 (§3.6).
pub fn dmu_checksum(frame: &[u8]) -> u8 {
    frame.get(1..CHECKSUM_AT).unwrap_or(&[]).iter().fold(0u8, |s, b| s.wrapping_add(*b))
}

/// `x` rounded to the nearest integer (ties away from zero); NaN gives 0.
fn round_i64(x: f64) -> i64 {
    if x.is_nan() { 0 } else { x.round() as i64 }
}

/// Encoder/decoder of the packet, with the per-word scales from the unit's ranges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DmuCodec {
    /// SI units per count for each of the 12 words, in packet order, and their inverses.
    lsb: [f64; N_WORDS],
    inv_lsb: [f64; N_WORDS],
    timer_tick_s: f64,
}

impl DmuCodec {
    pub fn new(w: &DmuWire) -> DmuCodec {
        let k = w.wire_full_scale_factor / WORD_FULL_SCALE;
        let angle = PI / WORD_FULL_SCALE;
        let rate = k * w.rate_range_deg_s * DEG_TO_RAD;
        let accel = k * w.accel_range_g * w.gravity_m_s2;
        let mag = k * w.mag_range_gauss * GAUSS_TO_T;
        let lsb = [angle, angle, angle, rate, rate, rate, accel, accel, accel, mag, mag, mag];
        DmuCodec { lsb, inv_lsb: lsb.map(|l| 1.0 / l), timer_tick_s: w.timer_tick_us * 1e-6 }
    }

    /// SI units per count of word `i` (0–2 angles, 3–5 rates, 6–8 accelerations, 9–11 field).
    pub fn lsb(&self, i: usize) -> Option<f64> {
        self.lsb.get(i).copied()
    }

    /// The timer word's tick [s].
    pub fn timer_tick_s(&self) -> f64 {
        self.timer_tick_s
    }

    /// The timer word at time `t_s` since the unit started: it counts down from 0xFFFF and wraps.
    pub fn timer_at(&self, t_s: f64) -> u16 {
        let ticks = round_i64(t_s.max(0.0) / self.timer_tick_s);
        (0xFFFF_i64 - ticks.rem_euclid(0x1_0000)) as u16
    }

    pub fn encode(&self, f: &DmuFrame) -> [u8; DMU_FRAME_LEN] {
        let values = [
            f.roll_rad,
            f.pitch_rad,
            f.heading_rad,
            f.rate_rad_s.x,
            f.rate_rad_s.y,
            f.rate_rad_s.z,
            f.accel_m_s2.x,
            f.accel_m_s2.y,
            f.accel_m_s2.z,
            f.mag_t.x,
            f.mag_t.y,
            f.mag_t.z,
        ];
        let mut out = [0u8; DMU_FRAME_LEN];
        out[0] = DMU_HEADER;
        for (i, (v, inv)) in values.iter().zip(&self.inv_lsb).enumerate() {
            let c = round_i64(v * inv);
            // Angles wrap (±180° is one turn); the other words saturate. NaN encodes as 0.
            let word = if i < 3 { c as i16 } else { c.clamp(i64::from(i16::MIN), i64::from(i16::MAX)) as i16 };
            out[1 + 2 * i..3 + 2 * i].copy_from_slice(&word.to_be_bytes());
        }
        let temp = round_i64((f.temperature_c / TEMP_C_PER_V + TEMP_OFFSET_V) * TEMP_COUNTS / TEMP_VOLTS);
        out[TEMP_AT..TEMP_AT + 2].copy_from_slice(&(temp.clamp(0, 0xFFFF) as u16).to_be_bytes());
        out[TIMER_AT..TIMER_AT + 2].copy_from_slice(&f.timer.to_be_bytes());
        out[CHECKSUM_AT] = dmu_checksum(&out);
        out
    }

    /// Parses one packet; wrong length, header or checksum is an error.
    pub fn decode(&self, bytes: &[u8]) -> Result<DmuFrame, DmuFrameError> {
        let frame: &[u8; DMU_FRAME_LEN] =
            bytes.try_into().map_err(|_| DmuFrameError::Length { expected: DMU_FRAME_LEN, got: bytes.len() })?;
        if frame[0] != DMU_HEADER {
            return Err(DmuFrameError::Header { got: frame[0], expected: DMU_HEADER });
        }
        let computed = dmu_checksum(frame);
        if frame[CHECKSUM_AT] != computed {
            return Err(DmuFrameError::Checksum { got: frame[CHECKSUM_AT], computed });
        }
        Ok(self.words(frame))
    }

    /// The packet's words in SI (no checks).
    pub fn words(&self, b: &[u8; DMU_FRAME_LEN]) -> DmuFrame {
        let w: [f64; N_WORDS] =
            std::array::from_fn(|i| f64::from(i16::from_be_bytes([b[1 + 2 * i], b[2 + 2 * i]])) * self.lsb[i]);
        let temp = f64::from(u16::from_be_bytes([b[TEMP_AT], b[TEMP_AT + 1]]));
        DmuFrame {
            roll_rad: w[0],
            pitch_rad: w[1],
            heading_rad: w[2],
            rate_rad_s: Vector3::new(w[3], w[4], w[5]),
            accel_m_s2: Vector3::new(w[6], w[7], w[8]),
            mag_t: Vector3::new(w[9], w[10], w[11]),
            temperature_c: (temp * TEMP_VOLTS / TEMP_COUNTS - TEMP_OFFSET_V) * TEMP_C_PER_V,
            timer: u16::from_be_bytes([b[TIMER_AT], b[TIMER_AT + 1]]),
        }
    }
}

/// The timer word of a packet (bytes 27–28, MSB first; no checks).
pub fn dmu_timer(frame: &[u8; DMU_FRAME_LEN]) -> u16 {
    u16::from_be_bytes([frame[TIMER_AT], frame[TIMER_AT + 1]])
}

/// The timer's ticks from packet `prev` to packet `next` (it counts down and wraps).
pub fn timer_elapsed(prev: u16, next: u16) -> u16 {
    prev.wrapping_sub(next)
}

/// What the timer says of a packet against the one before it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameGap {
    /// The same packet again: nothing new arrived.
    Stale,
    /// The next packet, or one after `lost` packets that never arrived.
    Next { lost: u32 },
}

/// Classifies the gap between two timer words for packets expected every `period_ticks` ticks:
/// no elapsed time is a repeat; otherwise the number of whole periods beyond the first is lost.
/// The 16-bit timer wraps after 65536 ticks (51.8 ms at 0.79 µs), so more than that many lost
/// packets in a row cannot be counted from it; the caller counts time without packets instead.
pub fn frame_gap(prev: u16, next: u16, period_ticks: f64) -> FrameGap {
    let d = f64::from(timer_elapsed(prev, next));
    if d == 0.0 {
        return FrameGap::Stale;
    }
    let periods = (d / period_ticks).round().max(1.0);
    FrameGap::Next { lost: (periods - 1.0) as u32 }
}

/// Finds packets in a free-running byte stream: a header followed, 29 bytes later, by a
/// matching checksum. Bytes that start no valid packet are dropped one at a time (a resync);
/// a header whose checksum fails is counted. The buffer is bounded: a stream of garbage cannot
/// grow it.
#[derive(Debug, Clone, Default)]
pub struct DmuFramer {
    buf: Vec<u8>,
    /// Bytes dropped while looking for a packet.
    pub bytes_dropped: u64,
    /// Times the framer lost sync: a run of dropped bytes counts once.
    pub resyncs: u64,
    /// Headers whose checksum did not match (often a `0xFF` inside data).
    pub bad_checksums: u64,
    /// Packets found.
    pub frames: u64,
    in_sync: bool,
}

/// Most bytes kept between pushes (a few packets).
const FRAMER_CAPACITY: usize = 8 * DMU_FRAME_LEN;

impl DmuFramer {
    pub fn new() -> DmuFramer {
        DmuFramer { in_sync: true, ..DmuFramer::default() }
    }

    /// Appends bytes read off the line.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
        if self.buf.len() > FRAMER_CAPACITY {
            // Keep the newest bytes; what is cut is counted as dropped.
            let cut = self.buf.len() - FRAMER_CAPACITY;
            self.drop_front(cut);
        }
    }

    /// Drops everything buffered (a reopened port starts a new stream).
    pub fn clear(&mut self) {
        self.buf.clear();
        self.in_sync = true;
    }

    fn drop_front(&mut self, n: usize) {
        if n == 0 {
            return;
        }
        if self.in_sync {
            self.resyncs += 1;
            self.in_sync = false;
        }
        self.bytes_dropped += n as u64;
        self.buf.drain(..n);
    }

    /// The next whole packet in the stream, if one is buffered.
    pub fn next_frame(&mut self) -> Option<[u8; DMU_FRAME_LEN]> {
        loop {
            let Some(start) = self.buf.iter().position(|b| *b == DMU_HEADER) else {
                let n = self.buf.len();
                self.drop_front(n);
                return None;
            };
            self.drop_front(start);
            if self.buf.len() < DMU_FRAME_LEN {
                return None;
            }
            let candidate: [u8; DMU_FRAME_LEN] = self.buf[..DMU_FRAME_LEN].try_into().ok()?;
            if candidate[CHECKSUM_AT] == dmu_checksum(&candidate) {
                self.buf.drain(..DMU_FRAME_LEN);
                self.frames += 1;
                self.in_sync = true;
                return Some(candidate);
            }
            self.bad_checksums += 1;
            self.drop_front(1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wire() -> DmuWire {
        DmuWire {
            wire_full_scale_factor: 1.5,
            rate_range_deg_s: 150.0,
            accel_range_g: 2.0,
            mag_range_gauss: 1.25,
            gravity_m_s2: 9.81,
            timer_tick_us: 0.79,
            packet_period_s: 0.005,
        }
    }

    fn frame(timer: u16) -> DmuFrame {
        DmuFrame {
            roll_rad: 0.1,
            pitch_rad: -0.2,
            heading_rad: 3.0,
            rate_rad_s: Vector3::new(0.01, -0.02, 0.5),
            accel_m_s2: Vector3::new(0.3, -0.1, -9.8),
            mag_t: Vector3::new(2e-5, -1e-5, 4e-5),
            temperature_c: 25.0,
            timer,
        }
    }

    #[test]
    fn checksum_is_the_byte_sum_of_bytes_1_to_28() {
        let mut f = [0u8; DMU_FRAME_LEN];
        f[0] = DMU_HEADER;
        f[1] = 200;
        f[28] = 100;
        f[29] = 7; // not counted
        assert_eq!(dmu_checksum(&f), 44);
    }

    #[test]
    fn a_packet_round_trips_within_one_count() {
        let c = DmuCodec::new(&wire());
        let f = frame(0x1234);
        let b = c.encode(&f);
        let d = c.decode(&b).expect("decodes");
        println!("decoded {d:?}");
        assert_eq!(d.timer, 0x1234);
        assert!((d.roll_rad - f.roll_rad).abs() <= c.lsb(0).unwrap());
        assert!((d.rate_rad_s - f.rate_rad_s).amax() <= c.lsb(3).unwrap());
        assert!((d.temperature_c - 25.0).abs() < 0.06, "{}", d.temperature_c);
    }

    #[test]
    fn the_timer_counts_down_and_gaps_are_classified() {
        let c = DmuCodec::new(&wire());
        let period = 0.005 / c.timer_tick_s();
        let t0 = c.timer_at(0.0);
        assert_eq!(t0, 0xFFFF);
        let t1 = c.timer_at(0.005);
        let t3 = c.timer_at(0.015);
        println!("timer 0 / 5 ms / 15 ms: {t0} {t1} {t3}; {period:.1} ticks a period");
        assert_eq!(frame_gap(t0, t1, period), FrameGap::Next { lost: 0 });
        assert_eq!(frame_gap(t1, t3, period), FrameGap::Next { lost: 1 });
        assert_eq!(frame_gap(t1, t1, period), FrameGap::Stale);
        // Across the wrap.
        let a = c.timer_at(0.050);
        let b = c.timer_at(0.055);
        assert!(b > a, "wrapped: {a} -> {b}");
        assert_eq!(frame_gap(a, b, period), FrameGap::Next { lost: 0 });
    }

    #[test]
    fn the_framer_finds_packets_through_garbage_torn_packets_and_ffs_in_data() {
        let c = DmuCodec::new(&wire());
        // A heading of -180° puts 0x80 0x00; roll of -1 count puts 0xFF 0xFF inside the data.
        let mut f = frame(0xFFFF);
        f.roll_rad = -c.lsb(0).unwrap();
        let p1 = c.encode(&f);
        assert_eq!(p1[1], 0xFF, "a 0xFF inside the packet");
        let p2 = c.encode(&frame(0xF000));
        let mut s = DmuFramer::new();
        s.push(&[0x12, 0xFF, 0x00, 0x34]); // garbage with a false header
        s.push(&p1[..10]);
        assert_eq!(s.next_frame(), None);
        s.push(&p1[10..]);
        s.push(&p2[..5]); // torn: the rest never comes
        let mut p3 = c.encode(&frame(0xE000));
        s.push(&p3);
        p3[4] ^= 0x55; // a corrupted packet
        s.push(&p3);
        s.push(&p2);
        let mut got = vec![];
        while let Some(p) = s.next_frame() {
            got.push(c.decode(&p).expect("framed packets decode").timer);
        }
        println!(
            "packets {got:x?}; resyncs {}, bad checksums {}, dropped {}",
            s.resyncs, s.bad_checksums, s.bytes_dropped
        );
        assert_eq!(got, vec![0xFFFF, 0xE000, 0xF000]);
        assert!(s.resyncs >= 2 && s.bad_checksums >= 2);
    }

    #[test]
    fn garbage_alone_keeps_the_buffer_bounded() {
        let mut s = DmuFramer::new();
        for _ in 0..1000 {
            s.push(&[0xFF; 64]);
            assert_eq!(s.next_frame(), None);
        }
        assert!(s.buf.len() <= FRAMER_CAPACITY);
        println!("dropped {} bytes, {} bad checksums", s.bytes_dropped, s.bad_checksums);
    }
}
