//! Derived frames written to a set number of significant digits.
//!
//! A derived value (an estimate, a command, the simulator's truth) printed in full carries 17
//! significant digits, of which the last eight are the arithmetic's rounding, not information:
//! they are most of what a compressed session stores of those channels, and most of what the
//! compressor works on. [`SignificantDigits`] is a serde_json formatter that writes every `f64`
//! rounded to `n` significant digits (decimal, round half up), everything else as serde_json's
//! compact formatter does. 9 digits (single precision's round-trip digits) keep the relative
//! error within 5e-9: 5e-10 of a quaternion component, 1.5e-6 rad/s of a 300 rad/s wheel, far
//! below every resolution and noise level of the paper's Table 1.
//!
//! The value is scaled by a power of ten to a 9-digit integer and rounded (`fast_round`; for
//! magnitudes beyond 1e±30 or more than 12 digits, the shortest decimal text is rounded
//! instead). The scaling's own rounding (1e-16 relative) can tip a value within that of a
//! half-way point the other way: 2 in 600 000 in the tests. Writing the rounded text again gives
//! the same text (the test `round_trip_is_identity`), so a frame read back and written again
//! compares byte for byte.

use serde::Serialize;
use serde_json::ser::{CompactFormatter, Formatter};
use std::io;

/// Fewest and most significant digits a channel may be written with.
pub const MIN_DIGITS: u8 = 6;
pub const MAX_DIGITS: u8 = 17;

/// A serde_json formatter: `f64` to this many significant digits, the rest compact.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SignificantDigits(u8);

impl SignificantDigits {
    /// `None` outside [`MIN_DIGITS`]..=[`MAX_DIGITS`].
    pub fn new(digits: u8) -> Option<Self> {
        (MIN_DIGITS..=MAX_DIGITS).contains(&digits).then_some(SignificantDigits(digits))
    }

    pub fn digits(self) -> u8 {
        self.0
    }
}

impl Formatter for SignificantDigits {
    fn write_f64<W: ?Sized + io::Write>(&mut self, writer: &mut W, value: f64) -> io::Result<()> {
        // serde_json sends only finite values here (it writes NaN and ±∞ as `null` itself).
        let mut out = [0u8; 48];
        let n = match fast_round(value, self.0 as u32, &mut out) {
            Some(n) => n,
            None => {
                // The shortest text first (at most 24 bytes), on the stack, then its digits rounded.
                let mut shortest = [0u8; 32];
                let mut rest = &mut shortest[..];
                CompactFormatter.write_f64(&mut rest, value)?;
                let len = 32 - rest.len();
                round_decimal(&shortest[..len], self.0 as usize, &mut out)
            }
        };
        writer.write_all(&out[..n])
    }
}

/// Exact powers of ten an `f64` holds (10^0 … 10^22).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
    1e21, 1e22,
];

/// The common case without the shortest text: `|value|` from 1e-30 to 1e30 and at most 12
/// digits, scaled by a power of ten to a `digits`-digit integer and rounded. The one or two
/// roundings of the scaling are 1e-16 relative, so only a value within that of a half-way
/// point can round the other way; a value that is already a short decimal comes back as it
/// was. `None` where it does not apply.
fn fast_round(value: f64, digits: u32, out: &mut [u8; 48]) -> Option<usize> {
    let a = value.abs();
    if digits > 12 || !(1e-30..1e30).contains(&a) {
        return None;
    }
    // Decimal exponent: log10 2 ≈ 78913 / 2^18 from the binary one, then corrected below.
    let e2 = ((a.to_bits() >> 52) & 0x7ff) as i32 - 1023;
    let mut e10 = (e2 * 78913) >> 18;
    let lo = POW10[digits as usize - 1] as u64;
    let hi = POW10[digits as usize] as u64;
    for _ in 0..3 {
        let s = digits as i32 - 1 - e10;
        if !(-22..=44).contains(&s) {
            return None;
        }
        let y = if s < 0 {
            a / POW10[(-s) as usize]
        } else if s <= 22 {
            a * POW10[s as usize]
        } else {
            a * POW10[22] * POW10[(s - 22) as usize]
        };
        // Half up; the cast truncates (y ≥ 0), without libm's `round` on baseline x86-64.
        let m = (y + 0.5) as u64;
        if m < lo {
            e10 -= 1;
        } else if m > hi {
            e10 += 1;
        } else {
            // 10^digits: 9.99…95 rounded up, or a power of ten one above the estimate; either
            // way one digit more before the point.
            let (m, e10) = if m == hi { (lo, e10 + 1) } else { (m, e10) };
            let mut sig = [0u8; 40];
            let mut n = digits as usize;
            let mut v = m;
            for i in (0..n).rev() {
                sig[i] = (v % 10) as u8;
                v /= 10;
            }
            while n > 1 && sig[n - 1] == 0 {
                n -= 1;
            }
            // serde_json's choice of notation: plain from 1e-5 to below 1e16.
            let scientific = !(-5..16).contains(&e10);
            return Some(emit(value.is_sign_negative(), &sig[..n], e10 + 1, scientific, out));
        }
    }
    None
}

/// Serialises `value` as JSON with every `f64` to `digits` significant digits, into `buf`.
pub fn to_writer<W: io::Write, T: Serialize + ?Sized>(
    buf: W,
    value: &T,
    digits: SignificantDigits,
) -> serde_json::Result<()> {
    value.serialize(&mut serde_json::Serializer::with_formatter(buf, digits))
}

/// Rounds the JSON number `text` (`-?int(.frac)?(e[+-]?exp)?`, as serde_json writes floats) to
/// `digits` significant digits into `out`; returns the length written. Text with no more digits
/// than that is copied as it is.
fn round_decimal(text: &[u8], digits: usize, out: &mut [u8; 48]) -> usize {
    // Split into sign, the significant digits, where the decimal point falls among them, and
    // whether it was written with an exponent.
    let (negative, body) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, text),
    };
    let (mantissa, exponent, scientific) = match body.iter().position(|&c| c == b'e' || c == b'E') {
        Some(i) => (&body[..i], parse_exponent(&body[i + 1..]), true),
        None => (body, 0, false),
    };
    let mut sig = [0u8; 40];
    let mut n = 0usize;
    // Digits before the point, counted from the first significant digit.
    let mut point: i32 = 0;
    let mut seen_point = false;
    for &c in mantissa {
        match c {
            b'.' => seen_point = true,
            b'0'..=b'9' => {
                if n == 0 && c == b'0' {
                    // A leading zero: after the point it moves the point left.
                    if seen_point {
                        point -= 1;
                    }
                    continue;
                }
                if n < sig.len() {
                    sig[n] = c - b'0';
                    n += 1;
                }
                if !seen_point {
                    point += 1;
                }
            }
            _ => return copy(text, out),
        }
    }
    if n <= digits {
        // Zero, or already short enough: as serde_json wrote it.
        return copy(text, out);
    }
    point += exponent;
    // Round half up on the first digit dropped; a carry out of the first digit adds one.
    let up = sig[digits] >= 5;
    n = digits;
    if up {
        let mut i = n;
        loop {
            if i == 0 {
                // 9.99…9 → 10.0: one digit more before the point.
                sig.copy_within(0..n, 1);
                sig[0] = 1;
                n += 1;
                point += 1;
                break;
            }
            i -= 1;
            if sig[i] == 9 {
                sig[i] = 0;
            } else {
                sig[i] += 1;
                break;
            }
        }
    }
    while n > 1 && sig[n - 1] == 0 {
        n -= 1;
    }
    emit(negative, &sig[..n], point, scientific, out)
}

/// Writes `0.d₁d₂…` × 10^`point` (the digits without trailing zeros) in plain or scientific
/// notation; returns the length.
fn emit(negative: bool, sig: &[u8], point: i32, scientific: bool, out: &mut [u8; 48]) -> usize {
    let n = sig.len();
    let mut w = Writer { out, len: 0 };
    if negative {
        w.push(b'-');
    }
    if scientific {
        // d.ddd e(point − 1), as serde_json writes small and large magnitudes.
        w.push(b'0' + sig[0]);
        if n > 1 {
            w.push(b'.');
            for &d in &sig[1..n] {
                w.push(b'0' + d);
            }
        }
        w.push(b'e');
        // The exponent's sign as serde_json writes it: `e-7`, `e+300`.
        if point >= 1 {
            w.push(b'+');
        }
        w.int(point - 1);
    } else if point <= 0 {
        w.push(b'0');
        w.push(b'.');
        for _ in 0..-point {
            w.push(b'0');
        }
        for &d in &sig[..n] {
            w.push(b'0' + d);
        }
    } else {
        let p = point as usize;
        for i in 0..p.max(n) {
            if i == p {
                w.push(b'.');
            }
            w.push(b'0' + if i < n { sig[i] } else { 0 });
        }
        if p >= n {
            // A whole number stays a float in the text.
            w.push(b'.');
            w.push(b'0');
        }
    }
    w.len
}

fn parse_exponent(text: &[u8]) -> i32 {
    let (sign, digits) = match text.split_first() {
        Some((b'-', rest)) => (-1, rest),
        Some((b'+', rest)) => (1, rest),
        _ => (1, text),
    };
    sign * digits.iter().fold(0i32, |acc, &c| acc.saturating_mul(10).saturating_add((c - b'0') as i32))
}

fn copy(text: &[u8], out: &mut [u8; 48]) -> usize {
    let n = text.len().min(out.len());
    out[..n].copy_from_slice(&text[..n]);
    n
}

struct Writer<'a> {
    out: &'a mut [u8; 48],
    len: usize,
}

impl Writer<'_> {
    fn push(&mut self, c: u8) {
        if self.len < self.out.len() {
            self.out[self.len] = c;
            self.len += 1;
        }
    }
    fn int(&mut self, v: i32) {
        for &c in itoa::Buffer::new().format(v).as_bytes() {
            self.push(c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// `value` rounded as [`SignificantDigits`] writes it, read back.
    fn round(value: f64, digits: SignificantDigits) -> f64 {
        if !value.is_finite() {
            return value;
        }
        let mut text = Vec::with_capacity(32);
        let mut f = digits;
        // Writing into a Vec cannot fail; the text is a JSON number, which parses.
        match f.write_f64(&mut text, value) {
            Ok(()) => std::str::from_utf8(&text).ok().and_then(|s| s.parse().ok()).unwrap_or(value),
            Err(_) => value,
        }
    }

    fn write(v: f64, digits: u8) -> String {
        let mut buf = Vec::new();
        to_writer(&mut buf, &v, SignificantDigits::new(digits).unwrap()).unwrap();
        String::from_utf8(buf).unwrap()
    }

    #[test]
    fn examples_are_written_as_expected() {
        let cases = [
            (0.9845811585958585, "0.984581159"),
            (-0.0010282346361839814, "-0.00102823464"),
            (13734500.667620905, "13734500.7"),
            (39.96000000000199, "39.96"),
            (0.005, "0.005"),
            (2.0, "2.0"),
            (0.0, "0.0"),
            (-0.0, "-0.0"),
            (9.9999999999, "10.0"),
            (999999999.6, "1000000000.0"),
            (123456789012.5, "123456789000.0"),
            (1.2345678901234e-7, "1.23456789e-7"),
            (9.99999999987e-7, "1e-6"),
            (1.5e300, "1.5e+300"),
            (f64::MAX, "1.79769313e+308"),
            (5e-324, "5e-324"),
        ];
        for (v, want) in cases {
            let got = write(v, 9);
            println!("{v:e} -> {got}");
            assert_eq!(got, want, "{v:e}");
        }
        // Non-finite values are JSON null, as serde_json writes them.
        assert_eq!(write(f64::NAN, 9), "null");
    }

    #[test]
    fn values_read_back_within_half_a_unit_of_the_last_digit() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            // Magnitudes from 1e-300 to 1e300, both signs; and every 1000th a raw bit pattern.
            let v = if i % 1000 == 0 {
                f64::from_bits(rng.random())
            } else {
                let e: f64 = rng.random_range(-300.0..300.0);
                let s = if rng.random::<bool>() { 1.0 } else { -1.0 };
                s * rng.random_range(1.0..10.0) * 10f64.powf(e.floor())
            };
            if !v.is_finite() || v == 0.0 {
                continue;
            }
            let text = write(v, 9);
            let back: f64 = text.parse().unwrap();
            let sig = text.trim_start_matches('-').split(['e', 'E']).next().unwrap();
            let digits = sig.trim_start_matches(['0', '.']).replace('.', "").trim_end_matches('0').len();
            assert!(digits <= 9, "{v:e} -> {text}: {digits} digits");
            // Subnormals have fewer than 9 digits of their own.
            if v.abs() > 1e-300 {
                let rel = ((back - v) / v).abs();
                worst = worst.max(rel);
                assert!(rel <= 5.000001e-9, "{v:e} -> {text}: relative error {rel:e}");
            }
        }
        println!("worst relative error at 9 digits: {worst:.3e} (bound 5e-9)");
    }

    #[test]
    fn round_trip_is_identity() {
        // A rounded value written again is the same text: a frame read back compares byte for
        // byte with the same frame rounded from full precision.
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for _ in 0..50_000 {
            let v: f64 = rng.random_range(-1e4..1e4) * 10f64.powi(rng.random_range(-12..12));
            for d in [6, 9, 12] {
                let once = write(v, d);
                let twice = write(once.parse().unwrap(), d);
                assert_eq!(once, twice, "{v:e} at {d} digits");
            }
        }
        let d = SignificantDigits::new(9).unwrap();
        assert_eq!(round(0.9845811585958585, d), 0.984581159);
        assert!(round(f64::NAN, d).is_nan());
    }

    #[test]
    fn the_fast_path_agrees_with_rounding_the_shortest_text() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let (mut compared, mut differ) = (0u32, 0u32);
        for _ in 0..200_000 {
            let v = rng.random_range(1.0..10.0)
                * 10f64.powi(rng.random_range(-29..20))
                * if rng.random::<bool>() { 1.0 } else { -1.0 };
            for d in [6u32, 9, 12] {
                let mut fast = [0u8; 48];
                let Some(n) = fast_round(v, d, &mut fast) else { panic!("{v:e}: no fast path") };
                let shortest = serde_json::to_string(&v).unwrap();
                let mut slow = [0u8; 48];
                let m = round_decimal(shortest.as_bytes(), d as usize, &mut slow);
                let (f, s): (f64, f64) = (
                    std::str::from_utf8(&fast[..n]).unwrap().parse().unwrap(),
                    std::str::from_utf8(&slow[..m]).unwrap().parse().unwrap(),
                );
                compared += 1;
                if f != s {
                    // Only a near-tie may round the other way: one unit of the last digit.
                    differ += 1;
                    let unit = 10f64.powi(v.abs().log10().floor() as i32 + 1 - d as i32);
                    assert!((f - s).abs() <= 1.5 * unit, "{v:e} at {d}: {f:e} against {s:e}");
                }
            }
        }
        println!("fast and shortest-text rounding: {differ} of {compared} differ (by one unit of the last digit)");
        assert!(differ * 10_000 < compared, "{differ} of {compared}");
        // And where it does not apply, the shortest text's rounding does.
        assert!(fast_round(1e-31, 9, &mut [0; 48]).is_none() && fast_round(1.0, 13, &mut [0; 48]).is_none());
    }

    #[test]
    fn seventeen_digits_change_nothing() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for _ in 0..20_000 {
            let v = f64::from_bits(rng.random());
            if v.is_finite() {
                assert_eq!(write(v, 17), serde_json::to_string(&v).unwrap(), "{v:e}");
            }
        }
    }

    #[test]
    fn digits_outside_the_range_are_refused() {
        assert!(SignificantDigits::new(5).is_none());
        assert!(SignificantDigits::new(18).is_none());
        assert_eq!(SignificantDigits::new(9).map(|d| d.digits()), Some(9));
    }
}
