//! What one frame of the 3-D view shows: the platform's state, nothing about how it is drawn.

use shared::protocol::PlatformSummary;
use shared::telemetry::Telemetry;

/// The state drawn in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scene {
    /// Attitude quaternion, scalar first, body from inertial (C_BN), as in the telemetry.
    pub q: [f64; 4],
    /// Gimbal angles γ₁…γ₄ [rad].
    pub gamma_rad: [f64; 4],
    /// Wheel rotation angles [rad] (the integral of Ω; only used to show the wheels turn).
    pub wheel_angle_rad: [f64; 4],
    /// Thruster valves T1…T8 open.
    pub valves: [bool; 8],
    /// Air-bearing tilt limit [deg] (paper "Overview": ±30°).
    pub tilt_limit_deg: f64,
    /// Direction from the platform to the sun-sensor lamp, inertial (Z down).
    pub lamp_direction_inertial: [f64; 3],
    /// The shadow model's attitude, drawn as a see-through ghost of the hub and its axes
    /// (docs/shadow.md); `None` draws none.
    pub ghost_q: Option<[f64; 4]>,
}

/// `iacs.toml` `[sensors.environment]`: the lamp 10° above the horizon along inertial X.
const DEFAULT_LAMP: [f64; 3] = [0.984_807_753_012_208, 0.0, -0.173_648_177_666_930_33];
/// Paper "Overview": ±30° about x and y.
const DEFAULT_TILT_LIMIT_DEG: f64 = 30.0;
/// The RW lock angle of the paper's Table 2 runs ("the four CMGs were fixed to an angle of 90 deg").
const DEFAULT_GAMMA_RAD: f64 = std::f64::consts::FRAC_PI_2;

impl Default for Scene {
    /// Level, zero heading, gimbals at 90°, wheels at 0, valves shut, the default tilt limit and lamp.
    fn default() -> Self {
        Scene {
            q: [1.0, 0.0, 0.0, 0.0],
            gamma_rad: [DEFAULT_GAMMA_RAD; 4],
            wheel_angle_rad: [0.0; 4],
            valves: [false; 8],
            tilt_limit_deg: DEFAULT_TILT_LIMIT_DEG,
            lamp_direction_inertial: DEFAULT_LAMP,
            ghost_q: None,
        }
    }
}

impl Scene {
    /// The scene of one telemetry frame: the attitude the controllers use (`t.attitude`), the
    /// measured gimbal angles, the commanded valves, and the tilt limit and lamp of the platform's
    /// hello (`p`; the defaults without one). `wheel_angle_rad` is the caller's running integral of
    /// the wheel speeds (see [`advance_wheel_angles`]).
    ///
    /// Bad inputs do not reach the renderer: a non-finite or zero quaternion draws level, a
    /// non-finite angle draws the default (γ = 90°, wheel angle 0), a non-finite or out-of-range
    /// (not in (0°, 90°)) tilt limit and a non-finite or zero lamp direction draw the defaults.
    pub fn from_telemetry(t: &Telemetry, p: Option<&PlatformSummary>, wheel_angle_rad: [f64; 4]) -> Scene {
        let d = Scene::default();
        let tilt = p.map_or(d.tilt_limit_deg, |p| p.tilt_limit_deg);
        let lamp = p.map_or(d.lamp_direction_inertial, |p| p.lamp_direction_inertial);
        Scene {
            q: normalised(t.attitude.q).unwrap_or(d.q),
            gamma_rad: std::array::from_fn(|k| finite_or(t.gamma_rad[k], DEFAULT_GAMMA_RAD)),
            wheel_angle_rad: std::array::from_fn(|k| finite_or(wheel_angle_rad[k], 0.0)),
            valves: t.commands.valves,
            tilt_limit_deg: if tilt.is_finite() && tilt > 0.0 && tilt < 90.0 { tilt } else { d.tilt_limit_deg },
            lamp_direction_inertial: normalised(lamp).unwrap_or(d.lamp_direction_inertial),
            ghost_q: None,
        }
    }
}

impl Scene {
    /// The scene with the model's ghost at `q` (a non-finite or zero quaternion draws none).
    pub fn with_ghost(mut self, q: Option<[f64; 4]>) -> Scene {
        self.ghost_q = q.and_then(normalised);
        self
    }
}

/// Advances wheel angles by the wheel speeds over `dt_s` and wraps them to [0, 2π); a
/// non-finite speed or step leaves that angle where it was.
pub fn advance_wheel_angles(angle_rad: &mut [f64; 4], wheel_speed_rad_s: &[f64; 4], dt_s: f64) {
    let tau = std::f64::consts::TAU;
    for k in 0..4 {
        let next = angle_rad[k] + wheel_speed_rad_s[k] * dt_s;
        if next.is_finite() {
            angle_rad[k] = next.rem_euclid(tau);
        }
    }
}

fn finite_or(x: f64, fallback: f64) -> f64 {
    if x.is_finite() { x } else { fallback }
}

/// The vector scaled to unit length, or `None` when it is not finite or has no length.
fn normalised<const N: usize>(v: [f64; N]) -> Option<[f64; N]> {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    (n.is_finite() && n > 1e-9).then(|| v.map(|x| x / n))
}

#[cfg(test)]
mod tests;
