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
        Command::Bench { config, seconds } => platform::bench::run(&config, seconds),
    }
}
