//! The rig as parts: the meshes (built once from [`RigGeometry`]) and, per frame, where each part
//! is and how it looks ([`DrawItem`]s) for a [`Scene`].
//!
//! Frames: the world is the inertial frame (X forward, Z down), drawn with −Z up. Body parts are
//! moved by C_NB = C_BNᵀ (the scene's quaternion is body from inertial, `shared::attitude::dcm_bi`)
//! about the centre of rotation, the world origin. The bearing, pedestal, floor grid, tilt cone
//! and lamp stay in the world.

pub use super::convert::body_to_world;
use super::convert::vec3;
use super::mesh::v3;
use super::mesh::{self, MeshData};
use super::rig::RigGeometry;
use super::scene::Scene;
use glam::{Mat3, Mat4, Vec3};

/// The meshes, in the order [`build_meshes`] makes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshId {
    Drum,
    Plate,
    Bearing,
    BearingCup,
    Pedestal,
    GimbalMotor,
    GimbalFrame,
    Wheel,
    WheelMarker,
    Nozzle,
    Plume,
    Arrow,
    Grid,
    GridXAxis,
    GridYAxis,
    ConeSurface,
    ConeWire,
    Sphere,
    UnitLine,
}

/// How many meshes there are.
pub const MESH_COUNT: usize = MeshId::UnitLine as usize + 1;

/// Which pipeline draws a part, in drawing order: solids, lines, see-through surfaces, and the
/// ghosts of the body axes where solids hide them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pass {
    Opaque,
    Lines,
    Translucent,
    Ghost,
}

pub const PASSES: [Pass; 4] = [Pass::Opaque, Pass::Lines, Pass::Translucent, Pass::Ghost];

/// One part to draw this frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrawItem {
    pub mesh: MeshId,
    /// Part → world.
    pub model: Mat4,
    /// Linear RGB and alpha.
    pub color: [f32; 4],
    /// 1 lit by the light, 0 flat colour.
    pub lit: f32,
    pub pass: Pass,
}

/// The colours, sRGB. Brass for the hub (paper "Overview": a brass hub), grey for the VSCMG units,
/// blue for the plumes, the usual red/green/blue for x/y/z.
pub mod colours {
    pub const BRASS: [f32; 3] = [0.78, 0.60, 0.26];
    pub const BRASS_PLATE: [f32; 3] = [0.72, 0.55, 0.24];
    pub const BEARING: [f32; 3] = [0.78, 0.79, 0.81];
    pub const PEDESTAL: [f32; 3] = [0.34, 0.35, 0.37];
    pub const UNIT_MOTOR: [f32; 3] = [0.45, 0.46, 0.48];
    pub const UNIT_FRAME: [f32; 3] = [0.56, 0.57, 0.59];
    pub const WHEEL: [f32; 3] = [0.70, 0.71, 0.73];
    pub const WHEEL_MARKER: [f32; 3] = [0.10, 0.10, 0.11];
    pub const NOZZLE: [f32; 3] = [0.28, 0.28, 0.30];
    pub const PLUME: [f32; 3] = [0.45, 0.80, 1.0];
    pub const AXIS_X: [f32; 3] = [0.90, 0.12, 0.10];
    pub const AXIS_Y: [f32; 3] = [0.12, 0.78, 0.20];
    pub const AXIS_Z: [f32; 3] = [0.12, 0.22, 1.0];
    pub const GRID: [f32; 3] = [0.42, 0.44, 0.48];
    pub const GRID_X: [f32; 3] = [0.70, 0.30, 0.28];
    pub const GRID_Y: [f32; 3] = [0.30, 0.62, 0.34];
    pub const TILT_CONE: [f32; 3] = [1.0, 0.76, 0.30];
    pub const LAMP: [f32; 3] = [1.0, 0.92, 0.45];
    /// The shadow model's ghost.
    pub const GHOST: [f32; 3] = [0.55, 0.95, 1.0];
    /// The background, sRGB (cleared straight into the non-sRGB target).
    pub const BACKGROUND: [f32; 3] = [0.11, 0.12, 0.14];
}

/// The sRGB colour in linear RGB with alpha `a`.
fn linear(c: [f32; 3], a: f32) -> [f32; 4] {
    let f = |x: f32| if x <= 0.04045 { x / 12.92 } else { ((x + 0.055) / 1.055).powf(2.4) };
    [f(c[0]), f(c[1]), f(c[2]), a]
}

/// Sizes of the drawn parts the geometry does not fix [m], chosen to read well at 1–3 m.
mod size {
    /// Gimbal motor: from the unit's centre to its foot on the plate, along g.
    pub const MOTOR_LENGTH: f64 = 0.16;
    pub const MOTOR_RADIUS: f64 = 0.025;
    /// Gimbal frame: a square ring in the (s, g) plane around the wheel.
    pub const FRAME_HALF: f64 = 0.074;
    pub const FRAME_BAR: f64 = 0.006;
    pub const FRAME_DEPTH: f64 = 0.016;
    /// Wheel disc.
    pub const WHEEL_RADIUS: f64 = 0.056;
    pub const WHEEL_HALF_THICKNESS: f64 = 0.011;
    /// Thruster nozzle length along the jet, and plume length.
    pub const NOZZLE_LENGTH: f64 = 0.05;
    pub const PLUME_LENGTH: f64 = 0.30;
    /// Body axis arrows.
    pub const AXIS_LENGTH: f64 = 0.62;
    /// Slant length of the tilt cone and distance of the lamp marker.
    pub const CONE_SLANT: f64 = 0.85;
    pub const LAMP_DISTANCE: f64 = 1.1;
    pub const LAMP_RADIUS: f64 = 0.04;
    /// The ghost hub's scale: a shell just outside the hub, so it shows where the two differ.
    pub const GHOST_SCALE: f32 = 1.08;
    /// Floor grid: half-size and spacing.
    pub const GRID_HALF: f64 = 2.0;
    pub const GRID_STEP: f64 = 0.25;
}

fn translation(p: Vec3) -> Mat4 {
    Mat4::from_translation(p)
}

fn rotation(r: Mat3) -> Mat4 {
    Mat4::from_mat3(r)
}

/// Rotation by `a` about the part's local x (`Rx`) or z (`Rz`) axis.
fn rot_x(a: f64) -> Mat4 {
    Mat4::from_rotation_x(a as f32)
}
fn rot_z(a: f64) -> Mat4 {
    Mat4::from_rotation_z(a as f32)
}

/// All meshes, indexed by [`MeshId`].
pub fn build_meshes(rig: &RigGeometry) -> Vec<MeshData> {
    use size::*;
    let id = Mat4::IDENTITY;
    let drum = mesh::frustum(rig.drum_radius_m, rig.drum_radius_m, rig.drum_top_z_m, rig.drum_bottom_z_m, 48, true);
    let (inner, outer) = (rig.plate_inner_radius_m, rig.rim_radius_m);
    let plate = mesh::torus(0.5 * (inner + outer), 0.5 * (outer - inner), rig.plate_half_thickness_m, 72, 16);
    // The bearing ball below the centre of rotation, its flat face up, sitting in a cup.
    let r = rig.bearing_radius_m;
    let mut bearing = mesh::sphere(r, 40, 24, true);
    bearing.append(&mesh::disc(r, 0.0, 40), &id);
    let cup = mesh::frustum(r + 0.006, 0.8 * r, 0.45 * r, 1.3 * r, 40, true);
    let floor = rig.floor_depth_m;
    let mut pedestal = mesh::frustum(0.055, 0.07, 1.3 * r, floor, 32, true);
    pedestal.append(&mesh::frustum(0.28, 0.28, floor - 0.03, floor, 48, true), &id);

    // VSCMG parts in the unit frame (x = s₀, y = t₀, z = g, origin at the unit's centre).
    let mut motor = mesh::frustum(MOTOR_RADIUS, MOTOR_RADIUS, FRAME_HALF, MOTOR_LENGTH, 24, true);
    motor.append(&mesh::frustum(0.04, 0.045, MOTOR_LENGTH - 0.012, MOTOR_LENGTH, 24, true), &id);
    let (h, b, d) = (FRAME_HALF, FRAME_BAR, FRAME_DEPTH);
    let mut frame = mesh::cuboid([h, d, b], [0.0, 0.0, h - b]);
    frame.append(&mesh::cuboid([h, d, b], [0.0, 0.0, -(h - b)]), &id);
    frame.append(&mesh::cuboid([b, d, h], [h - b, 0.0, 0.0]), &id);
    frame.append(&mesh::cuboid([b, d, h], [-(h - b), 0.0, 0.0]), &id);
    // The wheel's axle across the frame along s, and the lower pivot along g.
    let x_axis = mesh::rotation_z_to(Vec3::X);
    frame.append(&mesh::frustum(0.005, 0.005, -(h - b), h - b, 12, false), &x_axis);
    frame.append(&mesh::frustum(0.009, 0.009, -h - 0.012, -h, 12, true), &id);
    let mut wheel = mesh::frustum(WHEEL_RADIUS, WHEEL_RADIUS, -WHEEL_HALF_THICKNESS, WHEEL_HALF_THICKNESS, 40, true);
    wheel.append(&mesh::frustum(0.016, 0.016, -0.017, 0.017, 20, true), &id);
    let wheel = transformed(&wheel, &x_axis);
    // A radial stripe along the wheel's local y, standing proud of both faces.
    let marker = mesh::cuboid([WHEEL_HALF_THICKNESS + 0.0015, 0.024, 0.009], [0.0, 0.03, 0.0]);

    // Thruster nozzle and plume along +z (the jet).
    let mut nozzle = mesh::frustum(0.011, 0.011, 0.0, NOZZLE_LENGTH - 0.015, 16, true);
    nozzle.append(&mesh::frustum(0.006, 0.014, NOZZLE_LENGTH - 0.015, NOZZLE_LENGTH, 16, false), &id);
    let plume = mesh::frustum(0.010, 0.065, 0.0, PLUME_LENGTH, 24, false);

    let arrow = mesh::arrow(AXIS_LENGTH, 0.008, 0.022, 0.07);
    let grid = mesh::grid(GRID_HALF, GRID_STEP);
    let gx = mesh::lines(&[([-GRID_HALF, 0.0, 0.0], [GRID_HALF, 0.0, 0.0])]);
    let gy = mesh::lines(&[([0.0, -GRID_HALF, 0.0], [0.0, GRID_HALF, 0.0])]);
    let cone_surface = mesh::frustum(0.0, 1.0, 0.0, 1.0, 64, false);
    let cone_wire = mesh::cone_wireframe(12, 64);
    let sphere = mesh::sphere(1.0, 24, 16, false);
    let unit_line = mesh::lines(&[([0.0; 3], [0.0, 0.0, 1.0])]);

    let all = vec![
        drum,
        plate,
        bearing,
        cup,
        pedestal,
        motor,
        frame,
        wheel,
        marker,
        nozzle,
        plume,
        arrow,
        grid,
        gx,
        gy,
        cone_surface,
        cone_wire,
        sphere,
        unit_line,
    ];
    debug_assert_eq!(all.len(), MESH_COUNT);
    all
}

fn transformed(m: &MeshData, t: &Mat4) -> MeshData {
    let mut out = MeshData::new(m.topology);
    out.append(m, t);
    out
}

/// The parts of one frame, appended to `out` (cleared first).
pub fn assemble(scene: &Scene, rig: &RigGeometry, out: &mut Vec<DrawItem>) {
    use colours::*;
    use size::*;
    out.clear();
    let mut push = |mesh: MeshId, model: Mat4, colour: [f32; 3], alpha: f32, lit: f32, pass: Pass| {
        out.push(DrawItem { mesh, model, color: linear(colour, alpha), lit, pass });
    };
    let body = rotation(body_to_world(scene.q));

    // The hub: drum and the two doughnut plates.
    push(MeshId::Drum, body, BRASS, 1.0, 1.0, Pass::Opaque);
    for z in [rig.upper_plate_z_m, rig.lower_plate_z_m] {
        push(MeshId::Plate, body * translation(v3(0.0, 0.0, z)), BRASS_PLATE, 1.0, 1.0, Pass::Opaque);
    }

    // World-fixed: the bearing, its cup, the pedestal.
    let world = Mat4::IDENTITY;
    push(MeshId::Bearing, world, BEARING, 1.0, 1.0, Pass::Opaque);
    push(MeshId::BearingCup, world, PEDESTAL, 1.0, 1.0, Pass::Opaque);
    push(MeshId::Pedestal, world, PEDESTAL, 1.0, 1.0, Pass::Opaque);

    // The VSCMGs: the motor is fixed to the body; the frame turns by γ about g; the wheel
    // turns by its angle about s(γ) = cos γ s₀ + sin γ t₀ (`iacs.toml` [[vscmg]]).
    for (k, u) in rig.units.iter().enumerate() {
        let g = vec3(u.gimbal_axis);
        let centre = vec3(u.mount_point_m) - g * MOTOR_LENGTH as f32;
        let unit =
            body * translation(centre) * mesh::basis(vec3(u.spin_axis_at_gamma0), vec3(u.transverse_axis_at_gamma0), g);
        let gimbal = unit * rot_z(scene.gamma_rad[k]);
        let spin = gimbal * rot_x(scene.wheel_angle_rad[k]);
        push(MeshId::GimbalMotor, unit, UNIT_MOTOR, 1.0, 1.0, Pass::Opaque);
        push(MeshId::GimbalFrame, gimbal, UNIT_FRAME, 1.0, 1.0, Pass::Opaque);
        push(MeshId::Wheel, spin, WHEEL, 1.0, 1.0, Pass::Opaque);
        push(MeshId::WheelMarker, spin, WHEEL_MARKER, 1.0, 1.0, Pass::Opaque);
    }

    // Thrusters: nozzles along the jet (opposite the force), a plume while the valve is open.
    for (k, t) in rig.thrusters.iter().enumerate() {
        let jet = -vec3(t.force_direction);
        let nozzle = body * translation(vec3(t.position_m)) * mesh::rotation_z_to(jet);
        push(MeshId::Nozzle, nozzle, NOZZLE, 1.0, 1.0, Pass::Opaque);
        if scene.valves[k] {
            let plume = nozzle * translation(v3(0.0, 0.0, NOZZLE_LENGTH));
            push(MeshId::Plume, plume, PLUME, 0.7, 0.25, Pass::Translucent);
        }
    }

    // Body axes, with ghosts where the hub or the pedestal hides them.
    for (axis, colour) in [(Vec3::X, AXIS_X), (Vec3::Y, AXIS_Y), (Vec3::Z, AXIS_Z)] {
        let m = body * mesh::rotation_z_to(axis);
        push(MeshId::Arrow, m, colour, 1.0, 1.0, Pass::Opaque);
        push(MeshId::Arrow, m, colour, 0.35, 0.0, Pass::Ghost);
    }

    // The shadow model's ghost: a see-through shell of the hub and its axes at the model's attitude.
    if let Some(q) = scene.ghost_q {
        let ghost = rotation(body_to_world(q));
        let shell = ghost * Mat4::from_scale(Vec3::splat(GHOST_SCALE));
        push(MeshId::Drum, shell, GHOST, 0.22, 0.6, Pass::Translucent);
        for z in [rig.upper_plate_z_m, rig.lower_plate_z_m] {
            push(MeshId::Plate, shell * translation(v3(0.0, 0.0, z)), GHOST, 0.22, 0.6, Pass::Translucent);
        }
        for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
            let m = ghost * mesh::rotation_z_to(axis) * Mat4::from_scale(Vec3::splat(1.15));
            push(MeshId::Arrow, m, GHOST, 0.7, 0.0, Pass::Translucent);
        }
    }

    // The inertial grid on the floor, X and Y drawn in their axis colours.
    let floor = translation(v3(0.0, 0.0, rig.floor_depth_m - 0.001));
    push(MeshId::Grid, floor, GRID, 1.0, 0.0, Pass::Lines);
    push(MeshId::GridXAxis, floor, GRID_X, 1.0, 0.0, Pass::Lines);
    push(MeshId::GridYAxis, floor, GRID_Y, 1.0, 0.0, Pass::Lines);

    // The ±tilt-limit cone about the inertial vertical, below the centre of rotation: body z
    // (blue, pointing down) stays inside it while the bearing is off its stops.
    let tilt = scene.tilt_limit_deg.to_radians();
    let (depth, radius) = (CONE_SLANT * tilt.cos(), CONE_SLANT * tilt.sin());
    let cone = Mat4::from_scale(v3(radius, radius, depth));
    push(MeshId::ConeSurface, cone, TILT_CONE, 0.10, 0.0, Pass::Translucent);
    push(MeshId::ConeWire, cone, TILT_CONE, 0.55, 0.0, Pass::Lines);

    // The lamp: a small bright sphere out along its direction, and a ray towards it.
    let lamp = vec3(scene.lamp_direction_inertial);
    let lamp = if lamp.length() > 1e-9 { lamp.normalize() } else { Vec3::X };
    let sphere = translation(lamp * LAMP_DISTANCE as f32) * Mat4::from_scale(Vec3::splat(LAMP_RADIUS as f32));
    push(MeshId::Sphere, sphere, LAMP, 1.0, 0.0, Pass::Opaque);
    let ray = mesh::rotation_z_to(lamp)
        * translation(v3(0.0, 0.0, 0.5))
        * Mat4::from_scale(v3(1.0, 1.0, LAMP_DISTANCE - 0.5 - LAMP_RADIUS));
    push(MeshId::UnitLine, ray, LAMP, 0.8, 0.0, Pass::Lines);
}

#[cfg(test)]
mod tests;
