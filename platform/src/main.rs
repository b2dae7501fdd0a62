//! `platform`: the IACS on-board software's command line.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use platform::scenario::{InputTable, Scenario, run_plant};
use std::io::Write;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "platform", version, about = "IACS air-bearing test-bed: plant model and on-board software")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the rigid-body + VSCMG dynamics alone (Eq. 1–2) from a scenario in the reference JSON
    /// format and write the trajectory in the reference CSV columns.
    Plant {
        /// Scenario file (the format of assets/reference/*.json).
        #[arg(long)]
        scenario: PathBuf,
        /// CSV with columns us1..us4, ug1..ug4 [N m]; row k is held over [t_k, t_k + dt).
        /// Without it the torques are zero.
        #[arg(long)]
        inputs: Option<PathBuf>,
        /// Simulated time [s]; default: the scenario's duration.
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Output CSV; `-` for stdout.
        #[arg(long, default_value = "-")]
        out: String,
        /// Write one row every N steps.
        #[arg(long, default_value_t = 1)]
        every: usize,
    },
    /// Play a scripted experiment closed loop on the simulated rig, in batch, faster than real
    /// time, and record it as one session (.mcap) in --out.
    Run {
        /// Experiment file (docs/experiments.md; examples in assets/experiments/).
        #[arg(long)]
        experiment: PathBuf,
        /// Folder for the session file.
        #[arg(long, default_value = "sessions")]
        out: PathBuf,
        /// Flight software configuration (default: the experiment's `flight`, else assets/flight.toml).
        #[arg(long)]
        flight: Option<PathBuf>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Write a session's channels as plain CSV, one file per channel.
    Export {
        /// Session file (.mcap).
        session: PathBuf,
        /// Output folder.
        #[arg(long)]
        csv: PathBuf,
    },
    /// Re-run the flight software on a session's recorded raw inputs and commands (the replay
    /// driver) and compare its outputs with the recorded ones.
    Replay {
        /// Session file (.mcap).
        session: PathBuf,
        /// Flight software configuration (default: assets/flight.toml).
        #[arg(long)]
        flight: Option<PathBuf>,
    },
    /// Benchmarks of the plant: µs per step of the bare dynamics and of the full rig.
    Bench {
        /// Rig configuration (TOML).
        #[arg(long, default_value = "assets/iacs.toml")]
        config: PathBuf,
        /// Simulated seconds per measurement.
        #[arg(long, default_value_t = 60.0)]
        seconds: f64,
    },
}

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Plant { scenario, inputs, duration, out, every } => {
            let sc = Scenario::load(&scenario)?;
            let table = match &inputs {
                Some(p) => InputTable::read(p)?,
                None => InputTable::default(),
            };
            let duration = duration.unwrap_or(sc.duration_s);
            if !(duration.is_finite() && duration >= 0.0) {
                bail!("--duration must be a non-negative number of seconds, got {duration}");
            }
            if out == "-" {
                let stdout = std::io::stdout();
                let mut lock = std::io::BufWriter::new(stdout.lock());
                run_plant(&sc, &table, duration, every, &mut lock)?;
                lock.flush()?;
            } else {
                let f = std::fs::File::create(&out).with_context(|| format!("{out}: cannot create"))?;
                let mut w = std::io::BufWriter::new(f);
                run_plant(&sc, &table, duration, every, &mut w).with_context(|| format!("{out}: write failed"))?;
            }
            Ok(())
        }
        Command::Run { experiment, out, flight, quiet } => {
            let exp = platform::experiment::Experiment::load(&experiment)?;
            let flight = match flight.or(exp.flight.clone()) {
                Some(p) => platform::fsw::config::FlightConfig::load(&p)?,
                None => platform::fsw::config::FlightConfig::default_flight(),
            };
            let opts = platform::batch::BatchOptions { out_dir: Some(&out), progress: !quiet, observer: None };
            let s = platform::batch::run(&exp, &flight, opts)?;
            for e in &s.events {
                println!("{:9.3} s  {:?}: {}", e.t_s, e.kind, e.message);
            }
            if let Some(t) = &s.last {
                let e = t.attitude.euler_rad.map(|a| a.to_degrees());
                println!(
                    "end: t = {:.1} s, mode {}, attitude phi {:.3} theta {:.3} psi {:.3} deg",
                    t.t_s,
                    t.mode.name(),
                    e[0],
                    e[1],
                    e[2]
                );
            }
            println!(
                "{} ticks ({:.1} s of rig time) in {:.2} s: {:.0}x real time",
                s.ticks,
                s.sim_s,
                s.wall_s,
                s.realtime_factor()
            );
            if let Some(p) = &s.session {
                println!("session: {}", p.display());
            }
            Ok(())
        }
        Command::Export { session, csv } => {
            let s = platform::session::Session::open(&session)?;
            let files = platform::session::export_csv(&s, &csv)?;
            for f in files {
                println!("{}", f.display());
            }
            Ok(())
        }
        Command::Replay { session, flight } => {
            let flight = match flight {
                Some(p) => platform::fsw::config::FlightConfig::load(&p)?,
                None => platform::fsw::config::FlightConfig::default_flight(),
            };
            let r = platform::replay::replay_session(&session, &flight)?;
            println!(
                "replayed {} ticks: {} output mismatches, {} telemetry mismatches",
                r.ticks, r.output_mismatches, r.telemetry_mismatches
            );
            if r.output_mismatches > 0 || r.telemetry_mismatches > 0 {
                bail!("replay differs from the recording (first at tick {:?})", r.first_mismatch);
            }
            Ok(())
        }
        Command::Bench { config, seconds } => platform::bench::run(&config, seconds),
    }
}
