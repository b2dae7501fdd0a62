//! One recording as the diagnosis reads it: per control tick the actuator commands, the calibrated
//! sensor readings and (when the rig's estimator ran) its attitude estimate, in SI units.
//!
//! Sources: the project's sessions (`.mcap`, the `/telemetry` channel, and `/raw/inputs` for the
//! magnetometer and sun sensor through the nominal flight calibration) and the CSV log format of
//! `docs/diagnosis.md`, so logs from other rigs or MATLAB can be analysed.

use crate::fsw::calibration::Calibration;
use crate::fsw::config::FlightConfig;
use crate::hardware::RawInputs;
use crate::session::Session;
use crate::session::schema::topics;
use crate::sim::model::commands::Commands;
use anyhow::{Context, Result, anyhow, bail};
use shared::rig::N_THRUSTERS;
use shared::rig::N_UNITS;
use shared::telemetry::{Telemetry, TruthFrame};
use std::collections::HashMap;
use std::path::Path;

pub use shared::channels::{ATT, CHANNELS, ChannelInfo, GAMMA, GAMMA_DOT, GYRO, N_CH, WHEEL};

/// One recording.
#[derive(Debug, Clone, Default)]
pub struct Log {
    pub name: String,
    /// Where it was read from: the file's full path (the name for a recording made in memory).
    pub source: String,
    /// Sample period [s] (uniform).
    pub dt_s: f64,
    pub t_s: Vec<f64>,
    /// Commands written at each tick (applied until the next).
    pub cmd: Vec<Commands>,
    /// Readings at each tick: gyro [rad/s], 3-2-1 attitude [rad] (an absolute attitude sensor:
    /// the DMU), wheel speeds [rad/s], gimbal angles [rad], gimbal rates [rad/s].
    pub y: Vec<[f64; N_CH]>,
    /// The rig estimator's attitude quaternion (scalar first), where recorded.
    pub est_q: Option<Vec<[f64; 4]>>,
    /// Magnetometer [T], where recorded.
    pub mag_t: Option<Vec<[f64; 3]>>,
    /// Sun-sensor angles [rad] (`None` in a sample: no sun in the field), where recorded.
    pub sun_rad: Option<Vec<Option<[f64; 2]>>>,
    /// The simulated rig's truth (gap-bench only; the diagnosis never reads it).
    pub truth: Option<Vec<TruthFrame>>,
}

impl Log {
    pub fn len(&self) -> usize {
        self.t_s.len()
    }
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }
    pub fn duration_s(&self) -> f64 {
        self.len() as f64 * self.dt_s
    }

    /// Loads a session (`.mcap`) or a CSV log (`.csv`), by extension.
    pub fn load(path: &Path) -> Result<Log> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("mcap") => Self::from_session(path),
            Some("csv") => Self::from_csv(path),
            _ => bail!(
                "{}: a recording must be a session (.mcap) or a CSV log (.csv, docs/diagnosis.md)",
                path.display()
            ),
        }
    }

    /// Builds the log from telemetry frames (one per tick), as recorded or as a run produced them.
    pub fn from_telemetry(name: &str, frames: &[Telemetry]) -> Result<Log> {
        let mut log = Log { name: name.to_string(), source: name.to_string(), ..Log::default() };
        let mut est = Vec::with_capacity(frames.len());
        let mut truth = Vec::with_capacity(frames.len());
        for f in frames {
            log.t_s.push(f.t_s);
            log.cmd.push(commands_of(f));
            log.y.push(readings_of(f));
            est.push(f.attitude_mekf.q);
            if let Some(t) = f.truth {
                truth.push(t);
            }
        }
        log.est_q = Some(est);
        if truth.len() == frames.len() {
            log.truth = Some(truth);
        }
        log.finish(name)?;
        Ok(log)
    }

    /// Reads a recorded session: `/telemetry` (every tick's, re-run where the session recorded
    /// only some) for commands, readings and the estimate;
    /// `/raw/inputs` (calibrated with the nominal `assets/flight.toml`) for magnetometer and sun.
    pub fn from_session(path: &Path) -> Result<Log> {
        let session = Session::open(path)?;
        // Sessions record the derived frames every few ticks (`recorder.derived_every_ticks`):
        // the flight software re-run on the recorded inputs gives every tick's back, bit for bit.
        let mut frames = Vec::new();
        crate::executive::rerun::for_each_tick(&session, |t| frames.push(*t))?;
        if frames.is_empty() {
            bail!("{}: the session has no /telemetry messages to diagnose", path.display());
        }
        let name = path.file_stem().and_then(|s| s.to_str()).unwrap_or("session").to_string();
        let mut log = Self::from_telemetry(&name, &frames).with_context(|| path.display().to_string())?;
        log.source = path.display().to_string();
        if session.channel(topics::RAW_INPUTS).is_some() {
            let flight = FlightConfig::default_flight();
            let mut cal = Calibration::new(&flight.calibration, &flight.nominal_rig.dmu, flight.executive.period_s);
            let by_t: HashMap<u64, usize> =
                log.t_s.iter().enumerate().map(|(i, t)| ((t * 1e6).round() as u64, i)).collect();
            let mut mag = vec![[f64::NAN; 3]; log.len()];
            let mut sun = vec![None; log.len()];
            for m in session.messages_as::<RawInputs>(topics::RAW_INPUTS)? {
                let raw = m?.1;
                if let Some(&i) = by_t.get(&((raw.t_s * 1e6).round() as u64)) {
                    let meas = cal.measurements(&raw);
                    mag[i] = meas.mag_t.into();
                    sun[i] = meas.sun_angles_rad;
                }
            }
            if mag.iter().all(|m| m[0].is_finite()) {
                log.mag_t = Some(mag);
                log.sun_rad = Some(sun);
            }
        }
        Ok(log)
    }

    /// Checks lengths, time order and a uniform step; sets `dt_s`.
    fn finish(&mut self, what: &str) -> Result<()> {
        if self.len() < 3 {
            bail!("{what}: {} samples; a recording needs at least 3", self.len());
        }
        let mut d: Vec<f64> = self.t_s.windows(2).map(|w| w[1] - w[0]).collect();
        if let Some(i) = d.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
            bail!(
                "{what}: time does not increase at sample {} (t_s = {} then {})",
                i + 1,
                self.t_s[i],
                self.t_s[i + 1]
            );
        }
        let raw = d.clone();
        d.sort_by(f64::total_cmp);
        let dt = d[d.len() / 2];
        if let Some(i) = raw.iter().position(|x| (x - dt).abs() > 0.01 * dt) {
            bail!(
                "{what}: the sample period must be uniform ({dt} s); at sample {} it is {} s (a gap or a resampled log?)",
                i + 1,
                raw[i]
            );
        }
        self.dt_s = dt;
        if let Some((i, c)) =
            self.y.iter().enumerate().find_map(|(i, y)| y.iter().position(|v| !v.is_finite()).map(|c| (i, c)))
        {
            bail!(
                "{what}: at t_s = {} s (sample {}), column `{}` is not finite",
                self.t_s[i],
                i + 1,
                reading_column(c)
            );
        }
        Ok(())
    }

    /// Reads the CSV log format (docs/diagnosis.md).
    pub fn from_csv(path: &Path) -> Result<Log> {
        let file = std::fs::File::open(path).with_context(|| format!("{}: cannot open", path.display()))?;
        let mut rd = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(file);
        let header: Vec<String> = rd
            .headers()
            .with_context(|| format!("{}: cannot read the header row", path.display()))?
            .iter()
            .map(str::to_string)
            .collect();
        let col = |name: &str| header.iter().position(|h| h == name);
        let need = |name: &str| {
            col(name).ok_or_else(|| {
                anyhow!("{}: missing column `{name}` (required; the format is in docs/diagnosis.md)", path.display())
            })
        };
        let required: Vec<usize> = csv_required_columns().iter().map(|n| need(n)).collect::<Result<_>>()?;
        let optional = |names: &[&str]| -> Result<Option<Vec<usize>>> {
            let found: Vec<Option<usize>> = names.iter().map(|n| col(n)).collect();
            match found.iter().filter(|f| f.is_some()).count() {
                0 => Ok(None),
                n if n == names.len() => Ok(Some(found.into_iter().flatten().collect())),
                _ => {
                    let missing: Vec<&str> =
                        names.iter().zip(&found).filter(|(_, f)| f.is_none()).map(|(n, _)| *n).collect();
                    bail!("{}: columns {names:?} go together; missing {missing:?}", path.display())
                }
            }
        };
        let est_cols = optional(&["est_q0", "est_q1", "est_q2", "est_q3"])?;
        let mag_cols = optional(&["mag_x_t", "mag_y_t", "mag_z_t"])?;
        let sun_cols = optional(&["sun_1_rad", "sun_2_rad"])?;
        let name = path.file_stem().and_then(|s| s.to_str()).unwrap_or("log").to_string();
        let mut log = Log { name, source: path.display().to_string(), ..Log::default() };
        let (mut est, mut mag, mut sun) = (Vec::new(), Vec::new(), Vec::new());
        for (row, rec) in rd.records().enumerate() {
            let line = row + 2;
            let rec = rec.with_context(|| format!("{} line {line}: malformed CSV row", path.display()))?;
            let num = |c: usize| -> Result<f64> {
                let s = rec.get(c).unwrap_or("");
                match s.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    Ok(_) => bail!(
                        "{} line {line}, column `{}`: `{s}` is not finite (NaN and inf are not allowed)",
                        path.display(),
                        header[c]
                    ),
                    Err(_) => bail!("{} line {line}, column `{}`: `{s}` is not a number", path.display(), header[c]),
                }
            };
            // 0/1, false/true, or a number equal to 0 or 1 (MATLAB writes `1.0`, `0.0`).
            let flag = |c: usize| -> Result<bool> {
                let s = rec.get(c).unwrap_or("");
                match s {
                    "0" | "false" => Ok(false),
                    "1" | "true" => Ok(true),
                    _ => match s.parse::<f64>() {
                        Ok(0.0) => Ok(false),
                        Ok(1.0) => Ok(true),
                        _ => bail!("{} line {line}, column `{}`: `{s}` is not 0/1", path.display(), header[c]),
                    },
                }
            };
            let v: Vec<f64> = required[..1 + 2 * N_UNITS].iter().map(|&c| num(c)).collect::<Result<_>>()?;
            let locks: Vec<bool> =
                required[1 + 2 * N_UNITS..1 + 3 * N_UNITS].iter().map(|&c| flag(c)).collect::<Result<_>>()?;
            let valves: Vec<bool> = required[1 + 3 * N_UNITS..1 + 3 * N_UNITS + N_THRUSTERS]
                .iter()
                .map(|&c| flag(c))
                .collect::<Result<_>>()?;
            let y: Vec<f64> =
                required[1 + 3 * N_UNITS + N_THRUSTERS..].iter().map(|&c| num(c)).collect::<Result<_>>()?;
            log.t_s.push(v[0]);
            log.cmd.push(Commands {
                wheel_torque_n_m: std::array::from_fn(|k| v[1 + k]),
                gimbal_rate_rad_s: std::array::from_fn(|k| v[1 + N_UNITS + k]),
                gimbal_lock: std::array::from_fn(|k| locks[k]),
                valves: std::array::from_fn(|k| valves[k]),
            });
            log.y.push(std::array::from_fn(|c| y[c]));
            if let Some(cs) = &est_cols {
                est.push([num(cs[0])?, num(cs[1])?, num(cs[2])?, num(cs[3])?]);
            }
            if let Some(cs) = &mag_cols {
                mag.push([num(cs[0])?, num(cs[1])?, num(cs[2])?]);
            }
            if let Some(cs) = &sun_cols {
                // Both empty (or both NaN, what MATLAB writes for a missing value): no sun.
                let empty = cs.iter().all(|&c| {
                    let s = rec.get(c).unwrap_or("");
                    s.is_empty() || s.eq_ignore_ascii_case("nan")
                });
                sun.push(if empty { None } else { Some([num(cs[0])?, num(cs[1])?]) });
            }
        }
        log.est_q = est_cols.map(|_| est);
        log.mag_t = mag_cols.map(|_| mag);
        log.sun_rad = sun_cols.map(|_| sun);
        log.finish(&path.display().to_string())?;
        Ok(log)
    }

    /// Writes the CSV log format (what `platform export --diagnosis-csv` gives).
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        let mut w = csv::Writer::from_path(path).with_context(|| format!("{}: cannot create", path.display()))?;
        let mut header: Vec<String> = csv_required_columns();
        if self.est_q.is_some() {
            header.extend(["est_q0", "est_q1", "est_q2", "est_q3"].map(String::from));
        }
        if self.mag_t.is_some() {
            header.extend(["mag_x_t", "mag_y_t", "mag_z_t"].map(String::from));
        }
        if self.sun_rad.is_some() {
            header.extend(["sun_1_rad", "sun_2_rad"].map(String::from));
        }
        w.write_record(&header)?;
        let b = |x: bool| if x { "1".to_string() } else { "0".to_string() };
        for i in 0..self.len() {
            let c = &self.cmd[i];
            let mut row = vec![self.t_s[i].to_string()];
            row.extend(c.wheel_torque_n_m.iter().map(f64::to_string));
            row.extend(c.gimbal_rate_rad_s.iter().map(f64::to_string));
            row.extend(c.gimbal_lock.iter().map(|&x| b(x)));
            row.extend(c.valves.iter().map(|&x| b(x)));
            row.extend(self.y[i].iter().map(f64::to_string));
            if let Some(e) = &self.est_q {
                row.extend(e[i].iter().map(f64::to_string));
            }
            if let Some(m) = &self.mag_t {
                row.extend(m[i].iter().map(f64::to_string));
            }
            if let Some(s) = &self.sun_rad {
                match s[i] {
                    Some(a) => row.extend(a.iter().map(f64::to_string)),
                    None => row.extend([String::new(), String::new()]),
                }
            }
            w.write_record(&row)?;
        }
        w.flush().with_context(|| format!("{}: cannot write", path.display()))?;
        Ok(())
    }
}

/// The required CSV columns, in order: time, commands, readings.
pub fn csv_required_columns() -> Vec<String> {
    let mut c = vec!["t_s".to_string()];
    c.extend((1..=N_UNITS).map(|k| format!("wheel_torque_cmd_n_m_{k}")));
    c.extend((1..=N_UNITS).map(|k| format!("gimbal_rate_cmd_rad_s_{k}")));
    c.extend((1..=N_UNITS).map(|k| format!("gimbal_lock_{k}")));
    c.extend((1..=N_THRUSTERS).map(|k| format!("valve_{k}")));
    c.extend(
        ["gyro_p_rad_s", "gyro_q_rad_s", "gyro_r_rad_s", "att_phi_rad", "att_theta_rad", "att_psi_rad"]
            .map(String::from),
    );
    c.extend((1..=N_UNITS).map(|k| format!("wheel_speed_rad_s_{k}")));
    c.extend((1..=N_UNITS).map(|k| format!("gimbal_angle_rad_{k}")));
    c.extend((1..=N_UNITS).map(|k| format!("gimbal_rate_rad_s_{k}")));
    c
}

/// The CSV column of reading channel `c` (`wheel_speed_rad_s_3` for [`CHANNELS`]' `wheel_speed_3`).
pub fn reading_column(c: usize) -> String {
    csv_required_columns().get(1 + 3 * N_UNITS + N_THRUSTERS + c).cloned().unwrap_or_else(|| format!("channel {c}"))
}

/// The compared readings of a telemetry frame: the DMU path's rates and 3-2-1 angles (the paper's
/// attitude path), wheel speeds, gimbal angles and rates.
pub fn readings_of(f: &Telemetry) -> [f64; N_CH] {
    let mut y = [0.0; N_CH];
    y[GYRO..GYRO + 3].copy_from_slice(&f.attitude_dmu.omega_rad_s);
    y[ATT..ATT + 3].copy_from_slice(&f.attitude_dmu.euler_rad);
    y[WHEEL..WHEEL + 4].copy_from_slice(&f.wheel_speed_rad_s);
    y[GAMMA..GAMMA + 4].copy_from_slice(&f.gamma_rad);
    y[GAMMA_DOT..GAMMA_DOT + 4].copy_from_slice(&f.gamma_dot_rad_s);
    y
}

/// The actuator commands of a telemetry frame, as the plant takes them.
pub fn commands_of(f: &Telemetry) -> Commands {
    let c = &f.commands;
    Commands {
        wheel_torque_n_m: c.wheel_torque_n_m,
        gimbal_rate_rad_s: c.gimbal_rate_rad_s,
        gimbal_lock: c.gimbal_lock,
        valves: c.valves,
    }
}
