//! The 3-D view rendered for real (wgpu; lavapipe where there is no GPU): content checks,
//! snapshots under `tests/snapshots/`, the egui widget in a kittest harness, and the drawn geometry
//! against `assets/iacs.toml`.
//!
//! Snapshots: written when missing or when `UPDATE_SNAPSHOTS=1`; otherwise a pixel fails when any
//! channel differs by more than [`PIXEL_THRESHOLD`], and the image fails when more than
//! [`MAX_FAILED_FRACTION`] of its pixels do. With no adapter a test fails, saying what to install
//! (`scripts/test.sh` installs Mesa's lavapipe); `IACS_SKIP_GPU_TESTS=1` makes it skip instead
//! (prints SKIPPED and passes), for machines that cannot have one.

use ground::view3d::{Offscreen, OrbitCamera, RigGeometry, Scene, View3d, available_adapters, render_offscreen};
use std::collections::HashSet;
use std::path::PathBuf;
use std::time::Instant;

const W: u32 = 640;
const H: u32 = 480;
/// Per-channel difference [0–255] above which a snapshot pixel counts as different.
const PIXEL_THRESHOLD: u8 = 24;
/// Largest fraction of differing pixels a snapshot may have (software rendering is deterministic;
/// this leaves room for a different rasteriser's edge pixels).
const MAX_FAILED_FRACTION: f64 = 0.01;

/// True when `backends` has no adapter and `IACS_SKIP_GPU_TESTS=1` asks to skip; with no adapter
/// and no opt-out the test fails, naming what to install.
fn no_adapter(backends: wgpu::Backends, what: &str) -> bool {
    if !available_adapters(backends).is_empty() {
        return false;
    }
    if std::env::var("IACS_SKIP_GPU_TESTS").is_ok_and(|v| v == "1") {
        println!("SKIPPED (IACS_SKIP_GPU_TESTS=1): wgpu finds no adapter{what}");
        return true;
    }
    panic!(
        "wgpu finds no adapter{what}: install Debian's mesa-vulkan-drivers (lavapipe; scripts/test.sh does), \
         or set IACS_SKIP_GPU_TESTS=1 to skip the rendering tests"
    );
}

/// An off-screen renderer, or `None` when there is no adapter and the skip was asked for.
fn offscreen() -> Option<Offscreen> {
    if no_adapter(wgpu::Backends::all(), "") {
        return None;
    }
    match Offscreen::new() {
        Ok(o) => {
            let i = o.adapter_info();
            println!("adapter: {} ({:?}, {:?})", i.name, i.backend, i.device_type);
            Some(o)
        }
        Err(e) => panic!(
            "adapters exist ({:?}) but the off-screen renderer failed: {e}",
            available_adapters(wgpu::Backends::all())
        ),
    }
}

fn level() -> Scene {
    Scene::default()
}

/// 20° roll (about body x), gimbals at 0, 45, 90, −45°.
fn rolled() -> Scene {
    let phi = 20f64.to_radians();
    Scene {
        q: [(0.5 * phi).cos(), (0.5 * phi).sin(), 0.0, 0.0],
        gamma_rad: [0.0, 45f64.to_radians(), 90f64.to_radians(), -45f64.to_radians()],
        ..Scene::default()
    }
}

/// Level, thruster T5 firing.
fn firing() -> Scene {
    let mut s = Scene::default();
    s.valves[4] = true;
    s
}

fn pixels(img: &[u8]) -> impl Iterator<Item = [u8; 3]> + '_ {
    img.chunks_exact(4).map(|p| [p[0], p[1], p[2]])
}

fn distinct_colours(img: &[u8]) -> usize {
    pixels(img).map(|[r, g, b]| u32::from_be_bytes([0, r, g, b])).collect::<HashSet<_>>().len()
}

/// Brass: a warm yellow-orange (red > green > blue, well saturated), lit or in shade.
fn is_brass([r, g, b]: [u8; 3]) -> bool {
    let (r, g, b) = (r as f64, g as f64, b as f64);
    r > 70.0 && g > 0.55 * r && g < 0.9 * r && b < 0.6 * g
}

/// The plume's blue: blue dominant with a good deal of green (the body z arrow has almost none).
fn is_plume_blue([r, g, b]: [u8; 3]) -> bool {
    let (r, g, b) = (r as f64, g as f64, b as f64);
    b > 110.0 && b > r + 45.0 && g > 0.65 * b && g < b
}

fn count(img: &[u8], f: impl Fn([u8; 3]) -> bool) -> usize {
    pixels(img).filter(|p| f(*p)).count()
}

/// Pixels where any channel differs by more than `threshold`.
fn differing(a: &[u8], b: &[u8], threshold: u8) -> usize {
    a.chunks_exact(4).zip(b.chunks_exact(4)).filter(|(p, q)| (0..3).any(|c| p[c].abs_diff(q[c]) > threshold)).count()
}

fn snapshot_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots").join(format!("{name}.png"))
}

fn write_png(path: &PathBuf, img: &[u8], w: u32, h: u32) {
    std::fs::create_dir_all(path.parent().expect("snapshot folder")).expect("create tests/snapshots");
    let file = std::fs::File::create(path).expect("create snapshot");
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().and_then(|mut wr| wr.write_image_data(img)).expect("write snapshot");
}

fn read_png(path: &PathBuf) -> (Vec<u8>, u32, u32) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).expect("open snapshot")));
    let mut reader = dec.read_info().expect("snapshot header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("snapshot pixels");
    assert_eq!((info.color_type, info.bit_depth), (png::ColorType::Rgba, png::BitDepth::Eight), "RGBA8 snapshot");
    buf.truncate(info.buffer_size());
    (buf, info.width, info.height)
}

fn update_snapshots() -> bool {
    std::env::var("UPDATE_SNAPSHOTS").is_ok_and(|v| v == "1" || v == "true")
}

/// Compares with the stored snapshot (or writes it), printing the figures.
fn check_snapshot(name: &str, img: &[u8], w: u32, h: u32) {
    let path = snapshot_path(name);
    if update_snapshots() || !path.exists() {
        // Written whole under another name, then renamed: a test reading it meanwhile sees the
        // old file or the new one.
        let tmp = path.with_extension("tmp.png");
        write_png(&tmp, img, w, h);
        std::fs::rename(&tmp, &path).expect("move the snapshot into place");
        println!("{name}: snapshot written to {}", path.display());
        return;
    }
    compare_snapshot(name, img, w, h);
}

/// Compares with the stored snapshot, printing the figures; on failure writes `NAME.new.png`.
fn compare_snapshot(name: &str, img: &[u8], w: u32, h: u32) {
    let path = snapshot_path(name);
    let (want, sw, sh) = read_png(&path);
    assert_eq!((sw, sh), (w, h), "{name}: snapshot size");
    let n = differing(img, &want, PIXEL_THRESHOLD);
    let max_diff = img.iter().zip(&want).map(|(a, b)| a.abs_diff(*b)).max().unwrap_or(0);
    let frac = n as f64 / (w * h) as f64;
    println!(
        "{name}: {n} of {} pixels differ by more than {PIXEL_THRESHOLD} ({:.4} %, limit {:.2} %), largest channel difference {max_diff}",
        w * h,
        100.0 * frac,
        100.0 * MAX_FAILED_FRACTION
    );
    if frac > MAX_FAILED_FRACTION {
        let new = path.with_extension("new.png");
        write_png(&new, img, w, h);
        panic!("{name}: differs from its snapshot; this frame is in {}", new.display());
    }
}

#[test]
fn renders_level_rolled_and_firing_frames() {
    let Some(mut o) = offscreen() else { return };
    let cam = OrbitCamera::default();
    let a = o.render(&level(), &cam, W, H).expect("frame (a)");
    let b = o.render(&rolled(), &cam, W, H).expect("frame (b)");
    let c = o.render(&firing(), &cam, W, H).expect("frame (c)");
    let n = (W * H) as usize;
    for (name, img) in [("a level", &a), ("b rolled", &b), ("c firing", &c)] {
        assert_eq!(img.len(), n * 4, "{name}: width*height*4 bytes");
        let colours = distinct_colours(img);
        let brass = count(img, is_brass);
        println!("{name}: {colours} distinct colours, {brass} brass pixels ({:.1} %)", 100.0 * brass as f64 / n as f64);
        // Lit, anti-aliased geometry makes thousands of shades; a blank or flat frame has a handful.
        assert!(colours > 1000, "{name}: too few colours");
        assert!(brass as f64 > 0.02 * n as f64, "{name}: the brass hub should cover > 2 % of the frame");
        assert!(img.chunks_exact(4).all(|p| p[3] == 255), "{name}: opaque");
    }

    // The roll and the gimbals move a good part of the picture.
    let moved = differing(&a, &b, PIXEL_THRESHOLD) as f64 / n as f64;
    println!("(b) differs from (a) in {:.2} % of pixels (needs > 3 %)", 100.0 * moved);
    assert!(moved > 0.03);

    // The open valve adds a plume: plume-blue pixels (c) has where (a) has none.
    let blue_a = count(&a, is_plume_blue);
    let blue_c = count(&c, is_plume_blue);
    let new_blue = a
        .chunks_exact(4)
        .zip(c.chunks_exact(4))
        .filter(|(p, q)| !is_plume_blue([p[0], p[1], p[2]]) && is_plume_blue([q[0], q[1], q[2]]));
    let new_blue = new_blue.count();
    println!("plume-blue pixels: (a) {blue_a}, (c) {blue_c}, new in (c) {new_blue} (needs > 300)");
    assert!(new_blue > 300);
    assert!(blue_a < 50, "no plume while every valve is shut");

    check_snapshot("view3d_level", &a, W, H);
    check_snapshot("view3d_rolled", &b, W, H);
    check_snapshot("view3d_firing", &c, W, H);
}

/// wgpu's GL backend is what a browser's WebGL2 gets: the same frames must come out of it.
#[test]
fn gl_backend_draws_the_same_frames() {
    if no_adapter(wgpu::Backends::GL, " for GL (EGL/Mesa)") {
        return;
    }
    let mut o = Offscreen::with_backends(wgpu::Backends::GL).expect("GL off-screen renderer");
    let i = o.adapter_info();
    println!("GL adapter: {} ({:?}, {:?})", i.name, i.backend, i.device_type);
    let cam = OrbitCamera::default();
    for (name, scene) in [("view3d_level", level()), ("view3d_rolled", rolled()), ("view3d_firing", firing())] {
        let img = o.render(&scene, &cam, W, H).expect("GL frame");
        // Compared only: the snapshots come from the default adapter.
        if snapshot_path(name).exists() && !update_snapshots() {
            compare_snapshot(name, &img, W, H);
        } else {
            println!("{name}: no snapshot to compare with yet (renders_level_rolled_and_firing_frames writes it)");
        }
    }
}

#[test]
fn spinning_wheels_and_orbiting_camera_change_the_frame() {
    let Some(mut o) = offscreen() else { return };
    let cam = OrbitCamera::default();
    let a = o.render(&level(), &cam, W, H).expect("frame");
    // Gimbals at 0, ±45, 90°: with the gimbal axes in the platform's plane (Table 2 geometry) the
    // wheels at the RW lock face the camera edge-on under the upper plate, so the spin is
    // checked where some wheel shows its face, from closer.
    let mut near = cam;
    near.zoom(0.5);
    let b = o.render(&rolled(), &near, W, H).expect("frame");
    let spun = Scene { wheel_angle_rad: [1.2; 4], ..rolled() };
    let s = o.render(&spun, &near, W, H).expect("frame");
    let n = (W * H) as f64;
    let by_spin = differing(&b, &s, PIXEL_THRESHOLD);
    println!("turning the wheels by 1.2 rad moves {by_spin} pixels ({:.3} %)", 100.0 * by_spin as f64 / n);
    assert!(by_spin > 100, "the wheel markers show the spin");
    let mut turned = cam;
    turned.orbit(0.8, 0.2);
    let t = o.render(&level(), &turned, W, H).expect("frame");
    let by_orbit = differing(&a, &t, PIXEL_THRESHOLD) as f64 / n;
    println!("orbiting 0.8 rad moves {:.2} % of pixels", 100.0 * by_orbit);
    assert!(by_orbit > 0.05);
    // The same scene twice gives the same bytes.
    let again = o.render(&level(), &cam, W, H).expect("frame");
    assert_eq!(differing(&a, &again, 0), 0, "repeatable");
}

#[test]
fn render_offscreen_frame_time_at_1280x720() {
    if no_adapter(wgpu::Backends::all(), "") {
        return;
    }
    let (scene, cam) = (firing(), OrbitCamera::default());
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        0.5 * (v[4] + v[5])
    };
    let mut whole = Vec::new();
    for _ in 0..10 {
        let t0 = Instant::now();
        let img = render_offscreen(&scene, &cam, 1280, 720).expect("render_offscreen");
        whole.push(t0.elapsed().as_secs_f64() * 1e3);
        assert_eq!(img.len(), 1280 * 720 * 4);
    }
    let mut o = Offscreen::new().expect("offscreen");
    o.render(&scene, &cam, 1280, 720).expect("warm-up frame");
    let mut frames = Vec::new();
    for _ in 0..10 {
        let t0 = Instant::now();
        o.render(&scene, &cam, 1280, 720).expect("frame");
        frames.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "1280x720 on {}: render_offscreen (new device each call) median {:.1} ms; one frame on a kept Offscreen median {:.1} ms",
        o.adapter_info().name,
        median(whole),
        median(frames)
    );
}

#[test]
fn bad_sizes_are_refused() {
    let Some(mut o) = offscreen() else { return };
    let cam = OrbitCamera::default();
    let e = o.render(&level(), &cam, 0, 10).expect_err("zero width");
    println!("0x10: {e}");
    assert!(e.contains("0x10"));
    let e = o.render(&level(), &cam, 100_000, 10).expect_err("too wide");
    println!("100000x10: {e}");
    // And a small odd size (rows not a multiple of 256 bytes) reads back whole.
    let img = o.render(&level(), &cam, 33, 17).expect("33x17");
    assert_eq!(img.len(), 33 * 17 * 4);
}

#[test]
fn widget_draws_in_egui_and_the_camera_follows_the_mouse() {
    use egui_kittest::kittest::Queryable;
    if no_adapter(wgpu::Backends::all(), "") {
        return;
    }
    let rs = egui_kittest::wgpu::create_render_state(
        egui_kittest::wgpu::default_wgpu_setup(),
        egui_wgpu::RendererOptions::PREDICTABLE,
    );
    println!("widget adapter: {}", rs.adapter.get_info().name);
    let view = View3d::new(&rs);
    let scene = firing();
    let rs_ui = rs.clone();
    let mut harness = egui_kittest::Harness::builder()
        .with_size(egui::vec2(400.0, 300.0))
        .renderer(egui_kittest::wgpu::WgpuTestRenderer::from_render_state(rs))
        .build_ui_state(
            move |ui, view: &mut View3d| {
                view.show(ui, &rs_ui, &scene);
            },
            view,
        );
    harness.run();
    let img = harness.render().expect("render the harness");
    let raw = img.as_raw();
    let brass = count(raw, is_brass);
    let blue = count(raw, is_plume_blue);
    println!("widget frame {}x{}: {brass} brass, {blue} plume-blue pixels", img.width(), img.height());
    assert!(brass > 1000 && blue > 50, "the 3-D texture is painted into the ui");

    // Drag to orbit.
    let before = harness.state().camera;
    harness.drag_at(egui::pos2(200.0, 150.0));
    harness.step();
    harness.hover_at(egui::pos2(260.0, 170.0));
    harness.step();
    harness.drop_at(egui::pos2(260.0, 170.0));
    harness.run();
    let after = harness.state().camera;
    println!(
        "drag 60,20 pt: yaw {:.3} -> {:.3} rad, pitch {:.3} -> {:.3} rad",
        before.yaw_rad, after.yaw_rad, before.pitch_rad, after.pitch_rad
    );
    assert!(after != before, "dragging orbits the camera");

    // Scroll up to come closer.
    let d0 = harness.state().camera.distance_m;
    harness.hover_at(egui::pos2(150.0, 200.0));
    harness.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: egui::vec2(0.0, 60.0),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Unknown,
        modifiers: egui::Modifiers::NONE,
    });
    harness.run();
    let d1 = harness.state().camera.distance_m;
    println!("scroll 60 pt: distance {d0:.3} -> {d1:.3} m");
    assert!(d1 < d0, "scrolling up zooms in");

    // The button puts it back.
    harness.get_by_label("reset view").click();
    harness.run();
    assert_eq!(harness.state().camera, OrbitCamera::default(), "reset view");
    harness.snapshot("view3d_widget");
}

#[test]
fn drawn_geometry_matches_the_rig_configuration() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/iacs.toml");
    let text = std::fs::read_to_string(&path).expect("assets/iacs.toml");
    let cfg: toml::Value = toml::from_str(&text).expect("iacs.toml parses");
    let vec3 = |v: &toml::Value| -> [f64; 3] {
        let a = v.as_array().expect("array");
        std::array::from_fn(|i| a[i].as_float().expect("number"))
    };
    let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|i| (a[i] - b[i]).abs() < 1e-9);
    let rig = RigGeometry::default();
    let units = cfg["vscmg"].as_array().expect("[[vscmg]]");
    assert_eq!(units.len(), 4);
    for (k, u) in units.iter().enumerate() {
        let g = &rig.units[k];
        assert!(close(vec3(&u["gimbal_axis"]), g.gimbal_axis), "unit {} gimbal axis", k + 1);
        assert!(close(vec3(&u["spin_axis_at_gamma0"]), g.spin_axis_at_gamma0), "unit {} spin axis", k + 1);
        assert!(close(vec3(&u["transverse_axis_at_gamma0"]), g.transverse_axis_at_gamma0), "unit {} t axis", k + 1);
    }
    let t = &cfg["thrusters"];
    let radius = t["rim_radius_m"].as_float().expect("rim_radius_m");
    let height = t["height_m"].as_float().expect("height_m");
    let az = t["azimuth_deg"].as_array().expect("azimuth_deg");
    let force = t["force_direction"].as_array().expect("force_direction");
    for k in 0..8 {
        let a = az[k].as_float().expect("azimuth").to_radians();
        let want = [radius * a.cos(), radius * a.sin(), height];
        assert!(close(want, rig.thrusters[k].position_m), "T{} position", k + 1);
        assert!(close(vec3(&force[k]), rig.thrusters[k].force_direction), "T{} force direction", k + 1);
    }
    assert_eq!(rig.rim_radius_m, radius);
    let scene = Scene::default();
    let tilt = cfg["air_bearing"]["tilt_limit_deg"].as_float().expect("tilt_limit_deg");
    let lamp = vec3(&cfg["sensors"]["environment"]["lamp_direction_inertial"]);
    println!("4 units, 8 thrusters (rim {radius} m, height {height} m), tilt {tilt} deg, lamp {lamp:?}: as drawn");
    assert_eq!(scene.tilt_limit_deg, tilt);
    assert!(close(scene.lamp_direction_inertial, lamp));
}

/// The shadow model's ghost: drawn at its attitude as a see-through shell and axes in its own
/// colour; at the platform's own attitude only the shell shows; none without a model.
#[test]
fn the_model_ghost_shows_where_the_model_points() {
    let Some(mut o) = offscreen() else { return };
    let cam = OrbitCamera::default();
    let plain = o.render(&level(), &cam, W, H).expect("frame");
    let phi = 10f64.to_radians();
    let ghost_q = [(0.5 * phi).cos(), (0.5 * phi).sin(), 0.0, 0.0];
    let ghosted = o.render(&level().with_ghost(Some(ghost_q)), &cam, W, H).expect("frame");
    let same = o.render(&level().with_ghost(Some(level().q)), &cam, W, H).expect("frame");
    let n = (W * H) as f64;
    let by_ghost = differing(&plain, &ghosted, PIXEL_THRESHOLD) as f64 / n;
    let by_shell = differing(&plain, &same, PIXEL_THRESHOLD) as f64 / n;
    let by_turn = differing(&same, &ghosted, PIXEL_THRESHOLD) as f64 / n;
    println!(
        "a ghost rolled 10°: {:.2} % of pixels change; a ghost at the platform's attitude {:.2} %; between the two {:.2} %",
        100.0 * by_ghost,
        100.0 * by_shell,
        100.0 * by_turn
    );
    assert!(by_ghost > 0.01 && by_turn > 0.005, "the ghost's turn shows");
    let none = o.render(&level().with_ghost(Some([f64::NAN; 4])), &cam, W, H).expect("frame");
    assert_eq!(differing(&plain, &none, 0), 0, "a bad quaternion draws no ghost");
    check_snapshot("view3d_ghost", &ghosted, W, H);
}
