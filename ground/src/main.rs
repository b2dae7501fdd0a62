//! `ground`: the IACS ground station as a native window, or headless (off-screen through wgpu)
//! writing a PNG, for tests and reports.

#[cfg(not(target_arch = "wasm32"))]
fn main() {
    if let Err(e) = native::run() {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}

#[cfg(target_arch = "wasm32")]
fn main() {}

#[cfg(not(target_arch = "wasm32"))]
mod native {
    use anyhow::{Context, Result, anyhow, bail};
    use clap::Parser;
    use ground::app::GroundApp;
    use std::path::PathBuf;
    use std::time::{Duration, Instant};

    #[derive(Parser)]
    #[command(name = "ground", version, about = "IACS ground station")]
    struct Cli {
        /// The platform's WebSocket, e.g. ws://127.0.0.1:8080/ws.
        url: Option<String>,
        /// Render off-screen instead of opening a window (needs --screenshot).
        #[arg(long)]
        headless: bool,
        /// Headless: the platform to connect to.
        #[arg(long)]
        connect: Option<String>,
        /// Headless: write the rendered window to this PNG.
        #[arg(long)]
        screenshot: Option<PathBuf>,
        /// Headless: window size in points, WxH.
        #[arg(long, default_value = "1280x720")]
        size: String,
        /// Headless: seconds to run (receiving telemetry) before the screenshot.
        #[arg(long, default_value_t = 3.0)]
        wait: f64,
    }

    fn parse_size(s: &str) -> Result<(u32, u32)> {
        let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| anyhow!("--size {s}: expected WxH, e.g. 1280x720"))?;
        let w: u32 = w.trim().parse().map_err(|_| anyhow!("--size {s}: width `{w}` is not a whole number"))?;
        let h: u32 = h.trim().parse().map_err(|_| anyhow!("--size {s}: height `{h}` is not a whole number"))?;
        if !(64..=8192).contains(&w) || !(64..=8192).contains(&h) {
            bail!("--size {s}: width and height must be within 64–8192");
        }
        Ok((w, h))
    }

    fn check_url(u: &str) -> Result<()> {
        if !(u.starts_with("ws://") || u.starts_with("wss://")) {
            bail!("`{u}` is not a WebSocket URL: expected ws://HOST:PORT/ws");
        }
        Ok(())
    }

    pub fn run() -> Result<()> {
        let cli = Cli::parse();
        if cli.headless {
            let url = cli
                .connect
                .clone()
                .or(cli.url.clone())
                .ok_or_else(|| anyhow!("--headless needs --connect ws://HOST:PORT/ws"))?;
            check_url(&url)?;
            let shot = cli.screenshot.clone().ok_or_else(|| anyhow!("--headless needs --screenshot FILE.png"))?;
            let (w, h) = parse_size(&cli.size)?;
            if !(cli.wait.is_finite() && cli.wait >= 0.0 && cli.wait <= 600.0) {
                bail!("--wait must be within 0–600 s, got {}", cli.wait);
            }
            return headless(&url, &shot, w, h, cli.wait);
        }
        let url = cli.url.unwrap_or_else(|| "ws://127.0.0.1:8080/ws".into());
        check_url(&url)?;
        let options = eframe::NativeOptions {
            viewport: egui::ViewportBuilder::default()
                .with_inner_size([1400.0, 900.0])
                .with_title("IACS ground station"),
            ..Default::default()
        };
        eframe::run_native(
            "IACS ground station",
            options,
            Box::new(move |cc| Ok(Box::new(GroundApp::new(cc, Some(url))))),
        )
        .map_err(|e| anyhow!("cannot open the window: {e}"))
    }

    /// Runs the app off-screen for `wait` seconds against the platform, then writes a PNG and
    /// prints the frame time.
    fn headless(url: &str, shot: &std::path::Path, w: u32, h: u32, wait: f64) -> Result<()> {
        let url = url.to_string();
        let mut harness = egui_kittest::Harness::builder()
            .with_size(egui::vec2(w as f32, h as f32))
            .wgpu()
            .build_eframe(move |cc| GroundApp::new(cc, Some(url.clone())));
        let end = Instant::now() + Duration::from_secs_f64(wait);
        let mut frames = 0u32;
        while Instant::now() < end {
            harness.step();
            frames += 1;
            std::thread::sleep(Duration::from_millis(20));
        }
        harness.step();
        let mut times = Vec::new();
        let mut img = None;
        for _ in 0..5 {
            let t0 = Instant::now();
            harness.step();
            let i = harness.render().map_err(|e| anyhow!("off-screen rendering failed: {e}"))?;
            times.push(t0.elapsed().as_secs_f64());
            img = Some(i);
        }
        let img = img.ok_or_else(|| anyhow!("no frame rendered"))?;
        times.sort_by(f64::total_cmp);
        let (iw, ih) = (img.width(), img.height());
        let f = std::fs::File::create(shot).with_context(|| format!("{}: cannot create", shot.display()))?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(f), iw, ih);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        enc.write_header()
            .and_then(|mut wr| wr.write_image_data(&img.into_raw()))
            .with_context(|| format!("{}: cannot write the PNG", shot.display()))?;
        println!(
            "wrote {} ({iw}x{ih} px) after {frames} frames; frame time (step + render) median {:.1} ms",
            shot.display(),
            times[times.len() / 2] * 1e3
        );
        Ok(())
    }
}
