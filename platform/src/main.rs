//! `platform`: the IACS on-board software's command line.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use platform::sim::scenario::{InputTable, Scenario, run_plant};
use std::io::Write;
use std::path::PathBuf;

/// jemalloc, not glibc's malloc: with a flat live heap (heaptrack), a served platform's
/// resident memory crept in glibc's per-thread arena heaps (fragmentation, `/proc/PID/smaps`);
/// jemalloc's size-class slabs and its purging of unused pages keep it flat (README, Endurance).
#[cfg(not(target_env = "msvc"))]
#[global_allocator]
static GLOBAL: tikv_jemallocator::Jemalloc = tikv_jemallocator::Jemalloc;

#[derive(Parser)]
#[command(name = "platform", version, about = "IACS air-bearing test-bed: plant model and on-board software")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

// Parsed once from the command line: the size of its largest variant does not matter.
#[allow(clippy::large_enum_variant)]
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
        /// Play the experiment's steps on a rig in another process in lockstep (as fast as both
        /// sides go; docs/rig-protocol.md) instead of its simulated rig.
        #[arg(long, value_name = "HOST:PORT")]
        rig_connect: Option<String>,
    },
    /// Run the simulated rig and the flight software at 200 Hz in real time, record the session,
    /// and serve the WebSocket link (/ws), the ground station (/) and the sessions.
    Serve {
        /// The simulated rig: `sim` (its truth from assets/iacs.toml) or a rig file, the
        /// simulated rig's truth (`--config` is the older name). Default: [rig] of --hardware.
        #[arg(long, visible_alias = "config")]
        rig: Option<String>,
        /// Fly a rig in another process at HOST:PORT (docs/rig-protocol.md), e.g. one started
        /// with `platform rig --listen HOST:PORT`, instead of the simulation in this process.
        #[arg(long, value_name = "HOST:PORT", conflicts_with = "rig")]
        rig_connect: Option<String>,
        /// The remote rig's timing: lockstep or real_time (default: [remote_rig] of --hardware).
        #[arg(long)]
        rig_timing: Option<String>,
        /// The hardware file: which rig and how to reach it (default: the shipped
        /// assets/hardware.toml).
        #[arg(long)]
        hardware: Option<PathBuf>,
        /// The real DMU on this serial port (the rest from assets/dmu_serial.toml); its packets
        /// replace the simulated (or remote) rig's. `--rig none` flies no simulated rig under
        /// the boards.
        #[arg(long, value_name = "PORT")]
        dmu_serial: Option<PathBuf>,
        /// The NI boards through Comedi with this channel map (e.g. assets/comedi.toml; needs a
        /// build with `--features comedi`): their inputs replace the rig's, the outputs drive them.
        #[arg(long, value_name = "MAP")]
        comedi: Option<PathBuf>,
        /// The reference model run beside the rig as its shadow (docs/shadow.md): a rig
        /// configuration (default: the nominal assets/iacs.toml, whatever `--rig` is).
        #[arg(long)]
        model: Option<PathBuf>,
        /// Run no shadow model.
        #[arg(long, conflicts_with = "model")]
        no_shadow: bool,
        /// Do not record the demo session (assets/experiments/stabilize.toml) that a sessions
        /// folder without any recording otherwise gets first, so there is something to replay.
        #[arg(long)]
        no_demo_session: bool,
        /// Shadow configuration (default: the shipped assets/shadow.toml).
        #[arg(long)]
        shadow_config: Option<PathBuf>,
        /// Flight software configuration (default: the shipped assets/flight.toml).
        #[arg(long)]
        flight: Option<PathBuf>,
        /// Address to serve on; anything but loopback needs an operator token.
        #[arg(long, default_value = "127.0.0.1:8080")]
        bind: String,
        /// Folder of the session files.
        #[arg(long, default_value = "sessions")]
        sessions: PathBuf,
        /// Folder of diagnosis reports, served at /reports (default: SESSIONS/reports).
        #[arg(long)]
        reports: Option<PathBuf>,
        /// Operator token file (created with a fresh token if missing); else IACS_OPERATOR_TOKEN.
        #[arg(long)]
        token_file: Option<PathBuf>,
        /// The ground station's web files, served at /.
        #[arg(long)]
        web: Option<PathBuf>,
        /// Link configuration (default: the shipped assets/link.toml).
        #[arg(long)]
        link: Option<PathBuf>,
        /// Initial tilt of the simulated platform, roll and pitch [deg].
        #[arg(long, num_args = 2, allow_negative_numbers = true, value_names = ["ROLL", "PITCH"])]
        tilt_deg: Option<Vec<f64>>,
        /// Sensor-noise seed of the simulated rig.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Stop after this many seconds (default: run until Ctrl-C).
        #[arg(long)]
        duration: Option<f64>,
        /// Run the 200 Hz control loop at this SCHED_FIFO priority (1–99; needs root or
        /// CAP_SYS_NICE), so that other work on the machine cannot delay a tick.
        #[arg(long)]
        rt_priority: Option<i32>,
        /// Pin the control loop to this CPU.
        #[arg(long)]
        pin_cpu: Option<usize>,
    },
    /// Run the simulated rig as its own process, serving one platform at a time over the rig
    /// protocol (docs/rig-protocol.md): `platform serve --rig-connect HOST:PORT` flies it.
    Rig {
        /// Address to listen on.
        #[arg(long, default_value = "127.0.0.1:7100")]
        listen: String,
        /// The simulated rig's truth.
        #[arg(long, default_value = "assets/iacs.toml")]
        rig: PathBuf,
        /// Initial tilt of the simulated platform, roll and pitch [deg].
        #[arg(long, num_args = 2, allow_negative_numbers = true, value_names = ["ROLL", "PITCH"])]
        tilt_deg: Option<Vec<f64>>,
        /// Sensor-noise seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Serve one platform, then exit.
        #[arg(long)]
        once: bool,
        /// The hardware file whose [remote_rig] limits apply (default: the shipped one).
        #[arg(long)]
        hardware: Option<PathBuf>,
    },
    /// Write a session's channels as plain CSV, one file per channel (--csv DIR), or as one file
    /// in the diagnosis log format of docs/diagnosis.md (--diagnosis-csv FILE).
    Export {
        /// Session file (.mcap).
        session: PathBuf,
        /// Output folder.
        #[arg(long, required_unless_present = "diagnosis_csv")]
        csv: Option<PathBuf>,
        /// Output file in the diagnosis CSV format.
        #[arg(long)]
        diagnosis_csv: Option<PathBuf>,
    },
    /// Sim-to-real gap diagnosis: where the reference model and the recordings disagree, which
    /// library effect explains it, fitted on the training recordings and scored on held-out ones.
    Diagnose(platform::diagnosis::cli::DiagnoseArgs),
    /// Proves the diagnosis blind: each library effect withheld from the reference model while
    /// the simulated rig has it, over several seeds; null runs; pairs. Prints one table.
    GapBench(platform::diagnosis::cli::GapBenchArgs),
    /// Re-run the flight software on a session's recorded raw inputs and commands (the replay
    /// driver) and compare its outputs with the recorded ones.
    Replay {
        /// Session file (.mcap).
        session: PathBuf,
        /// Flight software configuration (default: assets/flight.toml).
        #[arg(long)]
        flight: Option<PathBuf>,
    },
    /// Benchmarks of the plant: µs per step of the bare dynamics and of the full rig; with a flag,
    /// of session replay or of the recorder instead.
    Bench {
        /// Rig configuration (TOML).
        #[arg(long, default_value = "assets/iacs.toml")]
        config: PathBuf,
        /// Simulated seconds per measurement.
        #[arg(long, default_value_t = 60.0)]
        seconds: f64,
        /// Instead: the replay benchmark (writes a 1-hour session into DIR, times open, seek and
        /// range queries, deletes it).
        #[arg(long, group = "which")]
        replay_dir: Option<PathBuf>,
        /// Instead: the recorder benchmark (messages per second for ten 200 Hz channels, by each
        /// way in; files in a temp folder, deleted).
        #[arg(long, group = "which")]
        recorder: bool,
        /// Instead: session size per minute of rig time and batch recording speed, by chunk
        /// compression (the all-modes tour; files in a temp folder, deleted).
        #[arg(long, group = "which")]
        sessions: bool,
        /// Instead: link latency, loop jitter and overruns with viewers over real sockets against
        /// a real `platform serve` (--viewers, --rate, --seconds; --rt-priority, --pin-cpu go to
        /// the server).
        #[arg(long, group = "which")]
        link: bool,
        /// Instead: the endurance run, SECONDS long, against a real `platform serve` with
        /// churning clients (operators, viewers, a slow client, a replay, range queries):
        /// resident memory, overruns, acks, the session read back.
        #[arg(long, group = "which", value_name = "SECONDS")]
        soak: Option<f64>,
        /// Instead: this many clients download a one-hour session at once over HTTP from a real
        /// `platform serve`: rates and the server's resident memory.
        #[arg(long, group = "which", value_name = "CLIENTS")]
        downloads: Option<usize>,
        /// Instead: only the closed loop (rig + flight software) per mode, without recording:
        /// µs per tick, multiples of real time against the 5000× target, and where the tick's
        /// time goes, by stage.
        #[arg(long, group = "which")]
        closed_loop: bool,
        /// Viewers of the link benchmark.
        #[arg(long, default_value_t = 32, requires = "link")]
        viewers: usize,
        /// Telemetry rate of each viewer [Hz].
        #[arg(long, default_value_t = 50.0, requires = "link")]
        rate: f64,
        /// Control-loop SCHED_FIFO priority for the served platform (--link, --soak).
        #[arg(long)]
        rt_priority: Option<i32>,
        /// CPU to pin the served platform's control loop to (--link, --soak).
        #[arg(long)]
        pin_cpu: Option<usize>,
        /// Serve without the shadow model (--link, --soak), to compare the loop's timing.
        #[arg(long)]
        no_shadow: bool,
        /// Run diagnoses beside the loop all through the link benchmark (--link), as an
        /// operator pressing Diagnose does.
        #[arg(long, requires = "link")]
        diagnose: bool,
        /// Instead: the rig protocol over a real socket to a `platform rig` process: lockstep
        /// round trips and ticks per second, then real time at 200 Hz (SECONDS each).
        #[arg(long, group = "which")]
        rig: bool,
    },
}

/// The simulated rig's start: tilted by `--tilt-deg`, gimbals at the RW lock.
fn initial_state(tilt_deg: Option<Vec<f64>>) -> Result<platform::hardware::simulated::InitialState> {
    let tilt = tilt_deg.unwrap_or_default();
    if tilt.iter().any(|v| !v.is_finite() || v.abs() >= 30.0) {
        bail!("--tilt-deg: roll and pitch must be finite and inside the ±30° stops, got {tilt:?}");
    }
    Ok(platform::hardware::simulated::InitialState {
        euler_deg: [tilt.first().copied().unwrap_or(0.0), tilt.get(1).copied().unwrap_or(0.0), 0.0],
        gimbal_deg: [90.0; 4],
        ..Default::default()
    })
}

/// The rig `platform serve` flies, from its flags and the hardware file (flags win).
fn rig_source(
    rig: Option<String>,
    connect: Option<String>,
    timing: Option<String>,
    hardware: Option<&std::path::Path>,
) -> Result<platform::link::RigSource> {
    use platform::hardware::remote::{HardwareFile, RigChoiceKind};
    let file = match hardware {
        Some(p) => HardwareFile::load(p)?,
        None => HardwareFile::default_file(),
    };
    let mut remote = file.remote_rig.clone();
    if let Some(t) = timing {
        remote.timing = t.parse().map_err(|e| anyhow::anyhow!("--rig-timing: {e}"))?;
    }
    let sim = |path: &str| -> Result<platform::link::RigSource> {
        let config = platform::sim::config::RigConfig::load(std::path::Path::new(path))?;
        Ok(platform::link::RigSource::Sim { config, name: path.to_string() })
    };
    match (rig.as_deref(), connect) {
        (Some("none"), None) => Ok(platform::link::RigSource::Boards { base: None, comedi: None, dmu: None }),
        (_, Some(addr)) => {
            remote.connect = addr;
            Ok(platform::link::RigSource::Remote(remote))
        }
        (Some("sim"), None) => sim("assets/iacs.toml"),
        (Some(path), None) => sim(path),
        (None, None) => match file.rig.kind {
            RigChoiceKind::Sim => sim("assets/iacs.toml"),
            RigChoiceKind::Remote => Ok(platform::link::RigSource::Remote(remote)),
        },
    }
}

/// The real boards named by `--dmu-serial` and `--comedi`, over the rig chosen (`--rig none`:
/// over nothing).
fn with_boards(
    rig: platform::link::RigSource,
    dmu_serial: Option<PathBuf>,
    comedi: Option<PathBuf>,
) -> Result<platform::link::RigSource> {
    use platform::link::RigSource;
    if dmu_serial.is_none() && comedi.is_none() {
        if matches!(rig, RigSource::Boards { .. }) {
            bail!("--rig none flies no simulated rig: give the boards (--dmu-serial PORT, --comedi MAP)");
        }
        return Ok(rig);
    }
    let dmu = match dmu_serial {
        Some(port) => {
            let mut c = platform::hardware::dmu_serial::SerialDmuConfig::parse(
                platform::hardware::dmu_serial::SerialDmuConfig::DEFAULT_TOML,
            )?;
            c.port = port;
            Some(c)
        }
        None => None,
    };
    let comedi = match comedi {
        Some(p) => Some((platform::hardware::comedi::channel_map::ChannelMap::load(&p)?, p.display().to_string())),
        None => None,
    };
    let base = match rig {
        RigSource::Boards { base, .. } => base,
        other => Some(Box::new(other)),
    };
    Ok(RigSource::Boards { base, comedi, dmu })
}

/// `platform serve`'s scheduling flags, for the benchmarks that start one.
fn serve_args(rt_priority: Option<i32>, pin_cpu: Option<usize>, no_shadow: bool) -> Vec<String> {
    let mut a = Vec::new();
    if no_shadow {
        a.push("--no-shadow".to_string());
    }
    if let Some(p) = rt_priority {
        a.extend(["--rt-priority".to_string(), p.to_string()]);
    }
    if let Some(c) = pin_cpu {
        a.extend(["--pin-cpu".to_string(), c.to_string()]);
    }
    a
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
        Command::Run { experiment, out, flight, quiet, rig_connect } => {
            let mut exp = platform::executive::experiment::Experiment::load(&experiment)?;
            // The session's metadata names the flight configuration flown.
            exp.flight = flight.or(exp.flight.clone());
            let flight = match exp.flight.clone() {
                Some(p) => platform::fsw::config::FlightConfig::load(&p)?,
                None => platform::fsw::config::FlightConfig::default_flight(),
            };
            let opts =
                platform::executive::batch::BatchOptions { out_dir: Some(&out), progress: !quiet, observer: None };
            let s = match rig_connect {
                Some(addr) => {
                    let mut cfg = platform::hardware::remote::HardwareFile::default_file().remote_rig;
                    cfg.connect = addr;
                    cfg.timing = platform::hardware::remote::protocol::Timing::Lockstep;
                    let rig = platform::hardware::remote::RemoteRig::new(cfg, flight.executive.period_s);
                    platform::executive::batch::run_on(&exp, &flight, opts, Box::new(rig))?
                }
                None => platform::executive::batch::run(&exp, &flight, opts)?,
            };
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
        Command::Serve {
            rig: rig_flag,
            rig_connect,
            rig_timing,
            hardware,
            dmu_serial,
            comedi,
            model,
            no_shadow,
            no_demo_session,
            shadow_config,
            flight,
            bind,
            sessions,
            reports,
            token_file,
            web,
            link,
            tilt_deg,
            seed,
            duration,
            rt_priority,
            pin_cpu,
        } => {
            let rig =
                with_boards(rig_source(rig_flag, rig_connect, rig_timing, hardware.as_deref())?, dmu_serial, comedi)?;
            let flight_path = flight;
            let flight = match &flight_path {
                Some(p) => platform::fsw::config::FlightConfig::load(p)?,
                None => platform::fsw::config::FlightConfig::default_flight(),
            };
            let link = match link {
                Some(p) => platform::link::LinkConfig::load(&p)?,
                None => platform::link::LinkConfig::parse(platform::link::LinkConfig::DEFAULT_TOML)
                    .map_err(|e| anyhow::anyhow!("assets/link.toml: {e}"))?,
            };
            let bind: std::net::SocketAddr =
                bind.parse().map_err(|e| anyhow::anyhow!("--bind {bind}: not an address like 127.0.0.1:8080 ({e})"))?;
            if let Some(d) = duration
                && !(d.is_finite() && d > 0.0)
            {
                bail!("--duration must be a positive number of seconds, got {d}");
            }
            let initial = initial_state(tilt_deg)?;
            let shadow = if no_shadow {
                None
            } else {
                let config = match &shadow_config {
                    Some(p) => platform::shadow::ShadowConfig::load(p)?,
                    None => platform::shadow::ShadowConfig::default_config(),
                };
                let (model, name, toml) = match &model {
                    Some(p) => (
                        platform::sim::config::RigConfig::load(p)?,
                        p.display().to_string(),
                        platform::sim::config::RigConfig::resolved_text(p)?,
                    ),
                    None => (
                        platform::sim::config::RigConfig::default_rig(),
                        "nominal (assets/iacs.toml)".to_string(),
                        platform::sim::config::RigConfig::DEFAULT_TOML.to_string(),
                    ),
                };
                Some(platform::link::ShadowSetup { model, name, toml, config })
            };
            // A lab's archive of real sessions gets no simulated demo in it.
            if !no_demo_session && matches!(rig, platform::link::RigSource::Sim { .. }) {
                match platform::link::demo_session::record_if_empty(&sessions) {
                    Ok(Some(p)) => println!(
                        "demo session: {} (no recording yet: assets/experiments/stabilize.toml, to replay; --no-demo-session skips it)",
                        p.display()
                    ),
                    Ok(None) => {}
                    // Something to replay is a convenience: the platform serves without it.
                    Err(e) => eprintln!("demo session not recorded: {e:#}"),
                }
            }
            platform::link::serve(platform::link::ServeOptions {
                shadow,
                rig,
                flight,
                link,
                bind,
                reports_dir: reports.unwrap_or_else(|| sessions.join("reports")),
                sessions_dir: sessions,
                token_file,
                web_dir: web,
                initial,
                seed,
                duration_s: duration,
                realtime: platform::link::control_loop::Realtime { priority: rt_priority, cpu: pin_cpu },
                flight_source: platform::executive::batch::flight_source(flight_path.as_deref()),
            })
        }
        Command::Rig { listen, rig, tilt_deg, seed, once, hardware } => {
            let file = match &hardware {
                Some(p) => platform::hardware::remote::HardwareFile::load(p)?,
                None => platform::hardware::remote::HardwareFile::default_file(),
            };
            let config = platform::sim::config::RigConfig::load(&rig)?;
            let initial = initial_state(tilt_deg)?;
            let sim = platform::hardware::simulated::SimulatedRig::new(&config, &initial, seed)
                .map_err(|e| anyhow::anyhow!("rig {}: {e}", rig.display()))?
                .named(rig.display().to_string());
            let listener = std::net::TcpListener::bind(&listen)
                .map_err(|e| anyhow::anyhow!("--listen {listen}: cannot listen: {e}"))?;
            println!(
                "rig: listening on {} (docs/rig-protocol.md); the simulated rig of {}",
                listener.local_addr()?,
                rig.display()
            );
            let opts = platform::hardware::remote::server::RigServerOptions {
                max_message_bytes: file.remote_rig.max_message_bytes,
                max_repeated_samples: file.remote_rig.max_repeated_samples,
                once,
            };
            platform::hardware::remote::server::serve(sim, listener, &opts)
        }
        Command::Export { session, csv: _, diagnosis_csv: Some(out) } => {
            platform::diagnosis::cli::export_csv(&session, &out)
        }
        Command::Export { session, csv: None, diagnosis_csv: None } => {
            bail!("export {}: give --csv DIR or --diagnosis-csv FILE", session.display())
        }
        Command::Diagnose(args) => platform::diagnosis::cli::diagnose(args),
        Command::GapBench(args) => platform::diagnosis::cli::gap_bench(args),
        Command::Export { session, csv: Some(csv), diagnosis_csv: None } => {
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
            let r = platform::executive::rerun::replay_session(&session, &flight)?;
            println!(
                "replayed {} ticks: {} output mismatches; {} recorded telemetry frames compared, {} mismatches",
                r.ticks, r.output_mismatches, r.telemetry_compared, r.telemetry_mismatches
            );
            if r.output_mismatches > 0 || r.telemetry_mismatches > 0 {
                bail!("replay differs from the recording (first at tick {:?})", r.first_mismatch);
            }
            Ok(())
        }
        Command::Bench { replay_dir: Some(dir), .. } => {
            std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
            println!("{}", platform::bench::replay::run(&dir)?);
            Ok(())
        }
        Command::Bench { recorder: true, .. } => Ok(platform::bench::recorder::run()?),
        Command::Bench { sessions: true, .. } => platform::bench::session::run(),
        Command::Bench { downloads: Some(clients), config, .. } => platform::bench::downloads::run(&config, clients),
        Command::Bench { soak: Some(seconds), config, rt_priority, pin_cpu, no_shadow, .. } => {
            platform::bench::soak::run(&platform::bench::soak::SoakBench {
                config,
                seconds,
                serve_args: serve_args(rt_priority, pin_cpu, no_shadow),
            })
        }
        Command::Bench {
            link: true,
            config,
            seconds,
            viewers,
            rate,
            rt_priority,
            pin_cpu,
            no_shadow,
            diagnose,
            ..
        } => platform::bench::link::run(&platform::bench::link::LinkBench {
            config,
            viewers,
            rate_hz: rate,
            seconds,
            serve_args: serve_args(rt_priority, pin_cpu, no_shadow),
            diagnose,
        }),
        Command::Bench { rig: true, config, seconds, .. } => platform::bench::rig::run(&config, seconds),
        Command::Bench { closed_loop: true, config, seconds, .. } => {
            platform::bench::closed_loop::run_only(&config, seconds)
        }
        Command::Bench { config, seconds, .. } => platform::bench::plant::run(&config, seconds),
    }
}
