//! Cutting a recording into the parts a diagnosis fits and scores (`diagnose` over the link):
//! a span of it, then training and held-out parts, interleaved blocks or by time
//! (`shared::protocol::Split`, docs/shadow.md "Diagnose and Apply").

use super::log::Log;
use anyhow::{Result, bail};
use shared::protocol::Split;

/// Samples `a..b` of `log`, named `name`.
fn slice(log: &Log, a: usize, b: usize, name: &str) -> Log {
    fn part<T: Clone>(v: &Option<Vec<T>>, a: usize, b: usize) -> Option<Vec<T>> {
        v.as_ref().map(|v| v[a..b].to_vec())
    }
    Log {
        name: name.to_string(),
        source: format!("{} [{:.1}–{:.1} s]", log.source, log.t_s[a], log.t_s[b - 1]),
        dt_s: log.dt_s,
        t_s: log.t_s[a..b].to_vec(),
        cmd: log.cmd[a..b].to_vec(),
        y: log.y[a..b].to_vec(),
        est_q: part(&log.est_q, a, b),
        mag_t: part(&log.mag_t, a, b),
        sun_rad: part(&log.sun_rad, a, b),
        truth: part(&log.truth, a, b),
    }
}

/// The part of `log` with `t0_s <= t < t1_s`.
pub fn span(log: &Log, t0_s: f64, t1_s: f64) -> Result<Log> {
    let a = log.t_s.partition_point(|t| *t < t0_s);
    let b = log.t_s.partition_point(|t| *t < t1_s);
    if b <= a + 2 {
        let (first, last) = (log.t_s.first().copied().unwrap_or(0.0), log.t_s.last().copied().unwrap_or(0.0));
        bail!("{}: nothing recorded in {t0_s:.1}–{t1_s:.1} s (it holds {first:.1}–{last:.1} s)", log.source);
    }
    Ok(slice(log, a, b, &log.name))
}

/// Training and held-out parts of `log`: alternate blocks of `block_s` (interleaved, the first
/// trains), or the first two thirds and the last third (time). A block shorter than half a block
/// at the end joins the part before it.
pub fn split(log: &Log, how: Split, block_s: f64) -> (Vec<Log>, Vec<Log>) {
    let n = log.len();
    let per = ((block_s / log.dt_s).round() as usize).max(1);
    let mut cuts: Vec<(usize, usize, bool)> = match how {
        Split::Time => {
            let c = 2 * n / 3;
            vec![(0, c, true), (c, n, false)]
        }
        Split::Interleaved => (0..n.div_ceil(per)).map(|k| (k * per, ((k + 1) * per).min(n), k % 2 == 0)).collect(),
    };
    let k = cuts.len();
    if k > 2 && cuts[k - 1].1 - cuts[k - 1].0 < per / 2 {
        let end = cuts[k - 1].1;
        cuts.pop();
        cuts[k - 2].1 = end;
    }
    let (mut train, mut hold) = (Vec::new(), Vec::new());
    for (k, (a, b, training)) in cuts.into_iter().enumerate() {
        let name = format!("{}-{}{}", log.name, if training { "train" } else { "holdout" }, k + 1);
        let part = slice(log, a, b, &name);
        if training { train.push(part) } else { hold.push(part) }
    }
    (train, hold)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log(seconds: f64) -> Log {
        let n = (seconds / 0.005) as usize;
        Log {
            name: "r".into(),
            source: "r.mcap".into(),
            dt_s: 0.005,
            t_s: (0..n).map(|i| i as f64 * 0.005).collect(),
            cmd: vec![Default::default(); n],
            y: vec![[0.0; shared::channels::N_CH]; n],
            ..Log::default()
        }
    }

    #[test]
    fn interleaved_blocks_alternate_and_time_keeps_the_last_third() {
        let l = span(&log(130.0), 10.0, 120.0).expect("span");
        println!("span 10–120 s: {} samples from {} s", l.len(), l.t_s[0]);
        assert_eq!(l.len(), 22_000);
        let (t, h) = split(&l, Split::Interleaved, 25.0);
        let secs = |v: &[Log]| v.iter().map(Log::duration_s).collect::<Vec<_>>();
        println!("interleaved: training {:?} s, held out {:?} s", secs(&t), secs(&h));
        assert_eq!((t.len(), h.len()), (2, 2));
        assert!((secs(&h).iter().sum::<f64>() - 60.0).abs() < 1e-6, "the 10 s tail joins the last block");
        assert!(h[0].t_s[0] > t[0].t_s[t[0].len() - 1] && h[0].name == "r-holdout2");
        let (t, h) = split(&l, Split::Time, 25.0);
        println!("time: training {:?} s, held out {:?} s", secs(&t), secs(&h));
        assert_eq!((t.len(), h.len()), (1, 1));
        assert!((h[0].t_s[0] - (10.0 + 2.0 * 110.0 / 3.0)).abs() < 0.01);
        let err = span(&l, 200.0, 300.0).expect_err("outside").to_string();
        println!("{err}");
        assert!(err.contains("nothing recorded in 200.0–300.0 s (it holds 10.0–120.0 s)"));
    }
}
