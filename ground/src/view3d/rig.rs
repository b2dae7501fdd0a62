//! The drawn geometry of the IACS platform, body frame (x forward, z down), metres.
//!
//! The axes and thruster layout are those of the simulated rig, `assets/iacs.toml`
//! (`[[vscmg]]`, `[thrusters]`); the ground station has no copy of that file at run time, so they
//! are repeated here and `tests/view3d.rs` checks them against it. Sizes the paper does not give
//! (plate thickness, unit sizes, pedestal) are chosen to look like its Figs 1–2 and say so.

/// One VSCMG unit (paper "CMGs/VSCMGs", Fig. 6): where it is mounted and its axes at γ = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitGeometry {
    /// Gimbal axis g (body), `[[vscmg]] gimbal_axis`.
    pub gimbal_axis: [f64; 3],
    /// Spin axis s₀ at γ = 0 (body), `[[vscmg]] spin_axis_at_gamma0`.
    pub spin_axis_at_gamma0: [f64; 3],
    /// Transverse axis t₀ at γ = 0 (body), `[[vscmg]] transverse_axis_at_gamma0`; (s₀, t₀, g) is
    /// right-handed, and s(γ) = cos γ s₀ + sin γ t₀ (Schaub & Junkins, as `iacs.toml` says).
    pub transverse_axis_at_gamma0: [f64; 3],
    /// Where the gimbal motor stands on the lower plate [m] (chosen: at the rim along the
    /// horizontal part of g; the paper gives no mounting points).
    pub mount_point_m: [f64; 3],
}

/// One thruster (paper "Thruster Reaction Control System", Fig. 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrusterGeometry {
    /// Nozzle position [m], from `[thrusters] rim_radius_m`, `azimuth_deg`, `height_m`.
    pub position_m: [f64; 3],
    /// Direction of the force on the platform (unit), `[thrusters] force_direction`; the jet
    /// (and the drawn plume) leaves the other way.
    pub force_direction: [f64; 3],
}

/// The whole drawn rig.
#[derive(Debug, Clone, PartialEq)]
pub struct RigGeometry {
    /// Radius of the doughnut plates' outer edge [m]: paper "Overview": 32-in brass hub
    /// (radius 16 in = 0.4064 m, `[thrusters] rim_radius_m`).
    pub rim_radius_m: f64,
    /// Radius of the central drum [m] (chosen: leaves room for the VSCMGs around it).
    pub drum_radius_m: f64,
    /// Body-z of the drum's top and bottom [m] (chosen: the drum stands on the bearing's pole).
    pub drum_top_z_m: f64,
    pub drum_bottom_z_m: f64,
    /// Body-z of the centre planes of the upper and lower doughnut plates [m] (chosen: the lower
    /// plate carries the thrusters at `[thrusters] height_m` = -0.0254 m, the upper one covers the
    /// VSCMGs).
    pub upper_plate_z_m: f64,
    pub lower_plate_z_m: f64,
    /// Half thickness of the plates [m] (chosen).
    pub plate_half_thickness_m: f64,
    /// Inner radius of the plates' hole [m] (chosen: the drum passes through it).
    pub plate_inner_radius_m: f64,
    /// Radius of the hemispherical air bearing [m] (chosen; centred on the centre of rotation).
    pub bearing_radius_m: f64,
    /// Depth of the floor below the centre of rotation [m] (chosen: a 1 m pedestal).
    pub floor_depth_m: f64,
    pub units: [UnitGeometry; 4],
    pub thrusters: [ThrusterGeometry; 8],
}

/// 1/√3 and √(2/3): the spin axes' direction cosines at γ = 0 and at the 90° RW lock, 35.26° out of
/// the horizontal (`iacs.toml` `[[vscmg]]`; the gimbal axes lie in the platform's plane).
const C: f64 = 0.577_350_269_189_626;
const S: f64 = 0.816_496_580_927_726;

/// `[thrusters] rim_radius_m`, `height_m`, `azimuth_deg`, `force_direction` of `iacs.toml`.
const THRUSTER_RIM_RADIUS_M: f64 = 0.4064;
const THRUSTER_HEIGHT_M: f64 = -0.0254;
const THRUSTER_AZIMUTH_DEG: [f64; 8] = [-90.0, 90.0, 0.0, 180.0, 0.0, 180.0, 0.0, 180.0];
const THRUSTER_FORCE: [[f64; 3]; 8] = [
    [0.0, 0.0, -1.0],
    [0.0, 0.0, -1.0],
    [0.0, 0.0, -1.0],
    [0.0, 0.0, -1.0],
    [0.0, 1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, 1.0, 0.0],
];

/// Radius of the gimbal motors' feet on the lower plate [m] (chosen: with the gimbal axes in the
/// platform's plane (Table 2 geometry) the frames sweep ±FRAME_HALF along them; at 0.34 m the inner
/// corners reached into the drum. The units clear the drum
/// and stay inside the rim at every γ).
const UNIT_MOUNT_RADIUS_M: f64 = 0.37;

impl Default for RigGeometry {
    fn default() -> Self {
        let plate_z = -0.03;
        let half = 0.02;
        // Each unit stands where its gimbal axis leans out: the horizontal part of g.
        let unit = |g: [f64; 3], s0: [f64; 3], t0: [f64; 3]| {
            let h = (g[0] * g[0] + g[1] * g[1]).sqrt();
            UnitGeometry {
                gimbal_axis: g,
                spin_axis_at_gamma0: s0,
                transverse_axis_at_gamma0: t0,
                mount_point_m: [UNIT_MOUNT_RADIUS_M * g[0] / h, UNIT_MOUNT_RADIUS_M * g[1] / h, plate_z - half],
            }
        };
        let thruster = |k: usize| {
            let az = THRUSTER_AZIMUTH_DEG[k].to_radians();
            ThrusterGeometry {
                position_m: [THRUSTER_RIM_RADIUS_M * az.cos(), THRUSTER_RIM_RADIUS_M * az.sin(), THRUSTER_HEIGHT_M],
                force_direction: THRUSTER_FORCE[k],
            }
        };
        RigGeometry {
            rim_radius_m: THRUSTER_RIM_RADIUS_M,
            drum_radius_m: 0.12,
            drum_top_z_m: -0.36,
            drum_bottom_z_m: -0.004,
            upper_plate_z_m: -0.32,
            lower_plate_z_m: plate_z,
            plate_half_thickness_m: half,
            plate_inner_radius_m: 0.11,
            bearing_radius_m: 0.12,
            floor_depth_m: 1.0,
            units: [
                unit([0.0, -1.0, 0.0], [C, 0.0, -S], [S, 0.0, C]),
                unit([1.0, 0.0, 0.0], [0.0, C, -S], [0.0, S, C]),
                unit([0.0, 1.0, 0.0], [-C, 0.0, -S], [-S, 0.0, C]),
                unit([-1.0, 0.0, 0.0], [0.0, -C, -S], [0.0, -S, C]),
            ],
            thrusters: std::array::from_fn(thruster),
        }
    }
}
