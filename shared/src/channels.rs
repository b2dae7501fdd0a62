//! The readings a model is compared with, channel by channel: what the sim-to-real diagnosis and
//! the live shadow model (`platform serve --model`) score, and what the ground station plots them
//! as. SI inside; `to_display` converts to the unit researchers read.

/// Compared channels: gyro (3), attitude (3), wheel speeds (4), gimbal angles (4), gimbal rates (4).
pub const N_CH: usize = 18;
pub const GYRO: usize = 0;
pub const ATT: usize = 3;
pub const WHEEL: usize = 6;
pub const GAMMA: usize = 10;
pub const GAMMA_DOT: usize = 14;

/// A channel's name and how it is shown.
#[derive(Debug, Clone, Copy)]
pub struct ChannelInfo {
    pub name: &'static str,
    pub unit: &'static str,
    /// Display value = SI value × this.
    pub to_display: f64,
}

const DEG: f64 = 180.0 / std::f64::consts::PI;
const RPM: f64 = 30.0 / std::f64::consts::PI;

pub const CHANNELS: [ChannelInfo; N_CH] = {
    const fn c(name: &'static str, unit: &'static str, to_display: f64) -> ChannelInfo {
        ChannelInfo { name, unit, to_display }
    }
    [
        c("gyro_p", "deg/s", DEG),
        c("gyro_q", "deg/s", DEG),
        c("gyro_r", "deg/s", DEG),
        c("att_phi", "deg", DEG),
        c("att_theta", "deg", DEG),
        c("att_psi", "deg", DEG),
        c("wheel_speed_1", "rpm", RPM),
        c("wheel_speed_2", "rpm", RPM),
        c("wheel_speed_3", "rpm", RPM),
        c("wheel_speed_4", "rpm", RPM),
        c("gimbal_angle_1", "deg", DEG),
        c("gimbal_angle_2", "deg", DEG),
        c("gimbal_angle_3", "deg", DEG),
        c("gimbal_angle_4", "deg", DEG),
        c("gimbal_rate_1", "deg/s", DEG),
        c("gimbal_rate_2", "deg/s", DEG),
        c("gimbal_rate_3", "deg/s", DEG),
        c("gimbal_rate_4", "deg/s", DEG),
    ]
};

/// The channels in groups, as the residual strips show them: (name, first channel, count).
pub const GROUPS: [(&str, usize, usize); 5] = [
    ("gyro", GYRO, 3),
    ("attitude", ATT, 3),
    ("wheel speed", WHEEL, 4),
    ("gimbal angle", GAMMA, 4),
    ("gimbal rate", GAMMA_DOT, 4),
];

/// True for the attitude angles (compared modulo 2π).
pub fn is_angle(c: usize) -> bool {
    (ATT..ATT + 3).contains(&c)
}
