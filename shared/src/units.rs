//! Unit conversions used where the paper states non-SI numbers (rpm, deg, psi, in³, lbf, g).

pub const RPM_TO_RAD_S: f64 = std::f64::consts::PI / 30.0;
pub const DEG_TO_RAD: f64 = std::f64::consts::PI / 180.0;
/// 1 psi in pascal (exact by definition of the pound-force and inch).
pub const PSI_TO_PA: f64 = 6894.757293168361;
/// 1 cubic inch in m³ (exact).
pub const IN3_TO_M3: f64 = 1.6387064e-5;
/// 1 pound-force in newton (exact).
pub const LBF_TO_N: f64 = 4.4482216152605;
/// 1 inch in metres (exact).
pub const IN_TO_M: f64 = 0.0254;
/// 1 gauss in tesla.
pub const GAUSS_TO_T: f64 = 1e-4;
