//! The report: `--json FILE` (the [`Diagnosis`](super::Diagnosis) document) and `--report DIR`, an
//! HTML page with plots drawn as inline SVG (no scripts, no network): measured vs reference vs
//! augmented model on the worst held-out windows, and residual maps against the variables that
//! reveal each effect.

use super::Outcome;
use super::config::DiagnosisConfig;
use super::evaluate::{Dataset, Prepared};
use super::log::{ATT, CHANNELS, GAMMA_DOT, GYRO, Log, N_CH, WHEEL};
use anyhow::{Context, Result, anyhow};
use std::fmt::Write as _;
use std::path::Path;

/// Writes the JSON document.
pub fn write_json(outcome: &Outcome, path: &Path) -> Result<()> {
    let text = serde_json::to_string_pretty(&outcome.diagnosis)?;
    std::fs::write(path, text).with_context(|| format!("{}: cannot write", path.display()))
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// One plotted line: label, colour, points.
type Series<'a> = (&'a str, &'a str, Vec<(f64, f64)>);

/// One line plot: series of (x, y) with a colour and a label.
fn svg_plot(title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> String {
    let (w, h, l, b) = (560.0, 240.0, 60.0, 36.0);
    let pts = series.iter().flat_map(|s| s.2.iter()).filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for p in pts {
        x0 = x0.min(p.0);
        x1 = x1.max(p.0);
        y0 = y0.min(p.1);
        y1 = y1.max(p.1);
    }
    if !(x0.is_finite() && y0.is_finite()) {
        return format!("<p>{}: no data</p>", esc(title));
    }
    if x1 - x0 < 1e-12 {
        x1 = x0 + 1.0;
    }
    if y1 - y0 < 1e-12 {
        y0 -= 1.0;
        y1 += 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    let (y0, y1) = (y0 - pad, y1 + pad);
    let sx = |x: f64| l + (x - x0) / (x1 - x0) * (w - l - 10.0);
    let sy = |y: f64| h - b - (y - y0) / (y1 - y0) * (h - b - 20.0);
    let mut s = format!(
        "<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' class='plot'><text x='{l}' y='14' font-weight='bold'>{}</text>",
        esc(title)
    );
    let _ = write!(
        s,
        "<rect x='{l}' y='20' width='{}' height='{}' fill='none' stroke='#999'/>",
        w - l - 10.0,
        h - b - 20.0
    );
    for (v, y) in [(y0, sy(y0)), (y1, sy(y1)), (0.5 * (y0 + y1), sy(0.5 * (y0 + y1)))] {
        let _ = write!(s, "<text x='{}' y='{}' font-size='10' text-anchor='end'>{v:.3e}</text>", l - 4.0, y + 3.0);
    }
    for v in [x0, x1] {
        let _ = write!(s, "<text x='{}' y='{}' font-size='10' text-anchor='middle'>{v:.3}</text>", sx(v), h - b + 12.0);
    }
    if y0 < 0.0 && y1 > 0.0 {
        let _ = write!(s, "<line x1='{l}' x2='{}' y1='{}' y2='{}' stroke='#ccc'/>", w - 10.0, sy(0.0), sy(0.0));
    }
    let _ = write!(
        s,
        "<text x='{}' y='{}' font-size='11' text-anchor='middle'>{}</text>",
        l + (w - l) / 2.0,
        h - 6.0,
        esc(xlabel)
    );
    let _ = write!(
        s,
        "<text x='12' y='{}' font-size='11' transform='rotate(-90 12 {})' text-anchor='middle'>{}</text>",
        h / 2.0,
        h / 2.0,
        esc(ylabel)
    );
    for (i, (label, colour, data)) in series.iter().enumerate() {
        let mut d = String::new();
        for p in data.iter().filter(|p| p.0.is_finite() && p.1.is_finite()) {
            let _ = write!(d, "{:.1},{:.1} ", sx(p.0), sy(p.1));
        }
        let _ = write!(s, "<polyline fill='none' stroke='{colour}' stroke-width='1.2' points='{d}'/>");
        let _ = write!(
            s,
            "<text x='{}' y='14' font-size='11' fill='{colour}'>{}</text>",
            w - 300.0 + 100.0 * i as f64,
            esc(label)
        );
    }
    s.push_str("</svg>");
    s
}

/// A variable that reveals effects, and the channels whose residual to map against it.
struct MapSpec {
    title: &'static str,
    xlabel: &'static str,
    x: fn(&Log, usize, usize) -> f64,
    channels: &'static [usize],
    reveals: &'static str,
}

const MAPS: [MapSpec; 6] = [
    MapSpec {
        title: "wheel-speed residual vs wheel speed",
        xlabel: "wheel speed [rpm]",
        x: |l, k, c| l.y[k][c] * 30.0 / std::f64::consts::PI,
        channels: &[WHEEL, WHEEL + 1, WHEEL + 2, WHEEL + 3],
        reveals: "coulomb_friction, viscous_friction, stribeck_friction, friction_hump, braking_torque",
    },
    MapSpec {
        title: "wheel-speed residual vs torque command",
        xlabel: "torque command [N m]",
        x: |l, k, c| l.cmd[k.saturating_sub(1)].wheel_torque_n_m[c - WHEEL],
        channels: &[WHEEL, WHEEL + 1, WHEEL + 2, WHEEL + 3],
        reveals: "dead_zone, time_delay",
    },
    MapSpec {
        title: "gimbal-rate residual vs gimbal rate command",
        xlabel: "gimbal rate command [deg/s]",
        x: |l, k, c| l.cmd[k.saturating_sub(1)].gimbal_rate_rad_s[c - GAMMA_DOT].to_degrees(),
        channels: &[GAMMA_DOT, GAMMA_DOT + 1, GAMMA_DOT + 2, GAMMA_DOT + 3],
        reveals: "gimbal_lag",
    },
    MapSpec {
        title: "roll/pitch-rate residual vs roll/pitch angle",
        xlabel: "angle [deg]",
        x: |l, k, c| l.y[k][ATT + (c - GYRO)].to_degrees(),
        channels: &[GYRO, GYRO + 1],
        reveals: "cm_offset, inertia_error",
    },
    MapSpec {
        title: "body-rate residual vs body rate",
        xlabel: "rate [deg/s]",
        x: |l, k, c| l.y[k][c].to_degrees(),
        channels: &[GYRO, GYRO + 1, GYRO + 2],
        reveals: "gyro_scale, misalignment, aero_drag, inertia_error",
    },
    MapSpec {
        title: "attitude residual vs time in window",
        xlabel: "time since window start [s]",
        x: |_, _, _| f64::NAN,
        channels: &[ATT, ATT + 1, ATT + 2],
        reveals: "gyro_bias, thrust_error (thruster windows)",
    },
];

/// Binned mean of (x, y) pairs.
fn binned(mut v: Vec<(f64, f64)>, bins: usize) -> Vec<(f64, f64)> {
    v.retain(|p| p.0.is_finite() && p.1.is_finite());
    if v.is_empty() {
        return v;
    }
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let per = v.len().div_ceil(bins).max(1);
    v.chunks(per)
        .map(|c| {
            let n = c.len() as f64;
            (c.iter().map(|p| p.0).sum::<f64>() / n, c.iter().map(|p| p.1).sum::<f64>() / n)
        })
        .collect()
}

/// Writes `DIR/index.html` (and `DIR/diagnosis.json`).
pub fn write_html(outcome: &Outcome, holdout: &[Log], cfg: &DiagnosisConfig, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create the report folder", dir.display()))?;
    write_json(outcome, &dir.join("diagnosis.json"))?;
    let d = &outcome.diagnosis;
    let ds = Dataset::new(holdout, &cfg.windows, outcome.sigma, cfg.windows.holdout_max_windows * holdout.len());
    let rp = Prepared::new(&outcome.reference).map_err(|e| anyhow!("reference model: {e}"))?;
    let ap = Prepared::new(&outcome.augmented).map_err(|e| anyhow!("augmented model: {e}"))?;
    let mut h = String::from(
        "<!doctype html><html><head><meta charset='utf-8'><title>IACS sim-to-real diagnosis</title><style>\
         body{font-family:sans-serif;margin:20px;max-width:1200px}table{border-collapse:collapse;margin:8px 0}\
         td,th{border:1px solid #ccc;padding:3px 8px;font-size:13px;text-align:right}th{background:#eee}\
         td:first-child,th:first-child{text-align:left}.plot{margin:4px;border:1px solid #eee}.ok{color:#070}.no{color:#a00}\
         </style></head><body>",
    );
    let _ = write!(
        h,
        "<h1>Sim-to-real gap diagnosis</h1><p>Reference model: <b>{}</b>. Training: {}. Held out: {}. {} simulations in {:.1} s on {} threads.</p>",
        esc(&d.reference_model),
        esc(&d.training.join(", ")),
        esc(&d.holdout.join(", ")),
        d.run.simulations,
        d.run.wall_s,
        d.run.threads
    );
    if !d.warnings.is_empty() {
        h.push_str("<h2>Warnings</h2><ul>");
        for w in &d.warnings {
            let _ = write!(h, "<li class='no'>{}</li>", esc(w));
        }
        h.push_str("</ul>");
    }
    h.push_str("<h2>Which: accepted changes of the model</h2>");
    if d.accepted.is_empty() {
        h.push_str("<p>No change passed the acceptance test: the reference model explains the held-out recordings as well as any candidate.</p>");
    } else {
        h.push_str("<table><tr><th>round</th><th>change</th><th>what to change in the model</th><th>held-out improvement</th><th>gap closed</th></tr>");
        for a in &d.accepted {
            let alts: Vec<String> = a
                .alternatives
                .iter()
                .map(|x| format!("nearly as good: {} ({:.2} %)", x.change, 100.0 * x.holdout_improvement))
                .collect();
            let _ = write!(
                h,
                "<tr><td>{}</td><td><b>{}</b><br><small>{}</small></td><td>{}<br><small>{}</small></td><td>{:.2} %</td><td>{}</td></tr>",
                a.round,
                esc(&a.label),
                esc(&a.description),
                esc(&a.advice),
                esc(&alts.join("; ")),
                100.0 * a.holdout_improvement,
                a.holdout_gap_closed.map(|g| format!("{:.1} %", 100.0 * g)).unwrap_or_else(|| "—".into())
            );
        }
        h.push_str("</table>");
    }
    let _ = write!(h, "<p><b>How far:</b> {}</p>", esc(&d.how_far.note));
    h.push_str("<h2>Candidates</h2><table><tr><th>round</th><th>change</th><th>screened</th><th>training</th><th>held out</th><th>verdict</th></tr>");
    for c in &d.candidates {
        let f = |v: Option<f64>| v.map(|x| format!("{:.3} %", 100.0 * x)).unwrap_or_default();
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{:.3} %</td><td>{}</td><td>{}</td><td class='{}'>{}</td></tr>",
            c.round,
            esc(&c.label),
            100.0 * c.screened_training_improvement,
            f(c.training_improvement),
            f(c.holdout_improvement),
            if c.accepted { "ok" } else { "no" },
            esc(&c.verdict)
        );
    }
    h.push_str("</table><h2>How far: held-out simulation RMS per channel</h2><table><tr><th>channel</th><th>noise σ</th><th>reference</th><th>after each accepted change</th><th>achievable floor (mean r²)</th><th>gap closed</th></tr>");
    for c in &d.channels {
        let after: Vec<String> = c.holdout_rms_after.iter().map(|v| format!("{v:.4}")).collect();
        let _ = write!(
            h,
            "<tr><td>{} [{}]</td><td>{:.4}</td><td>{:.4}</td><td>{}</td><td>{:.3}</td><td>{}</td></tr>",
            c.channel,
            c.unit,
            c.noise_sigma,
            c.holdout_rms_reference,
            after.join(" → "),
            c.achievable_floor,
            c.gap_closed.map(|g| format!("{:.0} %", 100.0 * g)).unwrap_or_else(|| "—".into())
        );
    }
    h.push_str("</table><h2>Friction seen as a curve</h2><p>Per wheel, the torque each model leaves unexplained (τ_real − τ_model, mN m; negative: more drag than modelled) against wheel speed, with 95 % intervals, from the training recordings. A law the library lacks shows as its own shape.</p>");
    for c in d.friction_curves.iter().filter(|c| c.model == "reference") {
        let corrected = d.friction_curves.iter().find(|x| x.model == "corrected" && x.wheel == c.wheel);
        let pts = |fc: &super::friction_curve::FrictionCurve| -> Vec<(f64, f64)> {
            fc.bins
                .iter()
                .filter(|b| b.segments > 0)
                .map(|b| (0.5 * (b.lo_rpm + b.hi_rpm), 1e3 * b.residual_torque_nm))
                .collect()
        };
        let mut series = vec![("reference", "#c33", pts(c))];
        if let Some(k) = corrected {
            series.push(("corrected", "#27c", pts(k)));
        }
        h.push_str(&svg_plot(&format!("wheel {}: residual torque", c.wheel), "wheel speed [rpm]", "mN m", &series));
    }
    h.push_str("<table><tr><th>wheel</th><th>speed bin [rpm]</th><th>segments</th><th>reference [mN m] (95 %)</th><th>corrected [mN m] (95 %)</th></tr>");
    for c in d.friction_curves.iter().filter(|c| c.model == "reference") {
        let corrected = d.friction_curves.iter().find(|x| x.model == "corrected" && x.wheel == c.wheel);
        for (i, b) in c.bins.iter().enumerate().filter(|(_, b)| b.segments > 0) {
            let cell = |b: &super::friction_curve::FrictionBin| {
                format!(
                    "{:.3} [{:.3}, {:.3}]",
                    1e3 * b.residual_torque_nm,
                    1e3 * b.interval_nm[0],
                    1e3 * b.interval_nm[1]
                )
            };
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{:.0} .. {:.0}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                c.wheel,
                b.lo_rpm,
                b.hi_rpm,
                b.segments,
                cell(b),
                corrected.and_then(|k| k.bins.get(i)).map(cell).unwrap_or_default()
            );
        }
    }
    h.push_str("</table><h2>Where: share of the unexplained error</h2>");
    for w in &d.where_ {
        let _ = write!(
            h,
            "<h3>{} model (mean r² {:.3})</h3><table><tr><th>regime</th><th>channel</th><th>share</th><th>mean r²</th><th>occupancy</th></tr>",
            w.model, w.mean_r2
        );
        for r in w.by_regime.iter().take(12) {
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{:.1} %</td><td>{:.2}</td><td>{:.1} %</td></tr>",
                r.regime,
                r.channel,
                100.0 * r.share,
                r.mean_r2,
                100.0 * r.occupancy
            );
        }
        h.push_str("</table><table><tr><th>worst windows</th><th>t0 [s]</th><th>share</th><th>mean r²</th><th>worst channel</th></tr>");
        for r in w.by_window.iter().take(5) {
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{:.1}</td><td>{:.1} %</td><td>{:.2}</td><td>{}</td></tr>",
                esc(&r.recording),
                r.t0_s,
                100.0 * r.share,
                r.mean_r2,
                r.worst_channel
            );
        }
        h.push_str("</table>");
    }
    h.push_str("<h2>Sensor consistency</h2><table><tr><th>check</th><th>flagged</th><th>note</th></tr>");
    for c in &d.consistency {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
            c.check,
            if c.flagged { "yes" } else { "no" },
            esc(&c.note)
        );
    }
    h.push_str("</table>");
    // Measured vs reference vs augmented on the held-out windows the reference fits worst.
    h.push_str("<h2>Measured, reference and augmented model on the worst held-out windows</h2>");
    let mut costs: Vec<(usize, f64, usize)> = (0..ds.windows.len())
        .map(|wi| {
            let mut per = [0.0; N_CH];
            ds.simulate(&rp, wi, |_, r, _| {
                for c in 0..N_CH {
                    per[c] += r[c] * r[c];
                }
            });
            let worst = (0..N_CH).max_by(|a, b| per[*a].total_cmp(&per[*b])).unwrap_or(0);
            (wi, per.iter().sum(), worst)
        })
        .collect();
    costs.sort_by(|a, b| b.1.total_cmp(&a.1));
    for &(wi, _, ch) in costs.iter().take(3) {
        let w = ds.windows[wi];
        let log = &holdout[w.log];
        let info = CHANNELS[ch];
        let meas: Vec<(f64, f64)> =
            (w.start + 1..=w.start + w.len).map(|k| (log.t_s[k], log.y[k][ch] * info.to_display)).collect();
        let mut series = vec![("measured", "#888", meas)];
        for (label, colour, p) in [("reference", "#c33", &rp), ("augmented", "#27c", &ap)] {
            let mut v = Vec::new();
            ds.simulate(p, wi, |k, _, pred| v.push((log.t_s[k], pred[ch] * info.to_display)));
            series.push((label, colour, v));
        }
        h.push_str(&svg_plot(&format!("{} — {}", log.name, info.name), "t [s]", info.unit, &series));
    }
    // Residual maps.
    h.push_str("<h2>Residual maps</h2><p>Binned mean residual (measured − model) against the variable that reveals each effect; a flat line at zero is a model that explains the data.</p>");
    for m in &MAPS {
        let mut series = Vec::new();
        for (label, colour, p) in [("reference", "#c33", &rp), ("augmented", "#27c", &ap)] {
            let mut v = Vec::new();
            for wi in 0..ds.windows.len() {
                let w = ds.windows[wi];
                let log = &holdout[w.log];
                let mut i = 0usize;
                ds.simulate(p, wi, |k, r, _| {
                    i += 1;
                    for &c in m.channels {
                        let x = (m.x)(log, k, c);
                        let x = if x.is_nan() { i as f64 * log.dt_s } else { x };
                        v.push((x, r[c] * outcome.sigma[c] * CHANNELS[c].to_display));
                    }
                });
            }
            series.push((label, colour, binned(v, 40)));
        }
        let unit = CHANNELS[m.channels[0]].unit;
        h.push_str(&format!("<div><small>reveals: {}</small><br>", m.reveals));
        h.push_str(&svg_plot(m.title, m.xlabel, unit, &series));
        h.push_str("</div>");
    }
    h.push_str("</body></html>");
    let path = dir.join("index.html");
    std::fs::write(&path, h).with_context(|| format!("{}: cannot write", path.display()))
}
