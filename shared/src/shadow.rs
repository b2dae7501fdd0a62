//! The live shadow of the reference model (`platform serve --model RIG.toml`, docs/shadow.md):
//! what the platform publishes a few times a second and records in the session's `/shadow`
//! channel. The model is re-simulated beside the rig on the rig's own commands, window by window
//! from the estimated state, as the sim-to-real diagnosis does; residuals are divided by each
//! channel's white-noise σ, so 1 is noise and more is a gap.

use crate::channels::{GROUPS, N_CH};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Residual strips: one per channel group of [`crate::channels::GROUPS`].
pub const N_GROUPS: usize = GROUPS.len();

/// One (regime, channel) cell of the live where-table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RegimeShare {
    /// A regime of the diagnosis's where-table (`wheel_near_zero`, `thruster_firing`, … `steady`).
    pub regime: String,
    /// A channel name of [`crate::channels::CHANNELS`].
    pub channel: String,
    /// Share of the unexplained error over the horizon that falls in this cell.
    pub share: f64,
    /// Mean normalised squared residual in the cell (1 = noise only).
    pub mean_r2: f64,
}

/// The model's prediction at one instant, for plotting over the measured traces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ShadowSample {
    /// Rig time [s].
    pub t_s: f64,
    /// Predicted readings, SI, in [`crate::channels::CHANNELS`] order.
    pub predicted: [f64; N_CH],
    /// RMS normalised residual of each channel group since the previous sample (1 = noise).
    pub group_rms: [f64; N_GROUPS],
}

/// One shadow frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ShadowFrame {
    /// Rig time of the newest compared tick [s].
    pub t_s: f64,
    /// The reference model's name (its file, or `nominal (assets/iacs.toml)`).
    pub model: String,
    /// 0 for the model the platform started with; one more for each model applied since.
    pub revision: u32,
    /// Rig time the current re-simulation window started at [s] (from the estimated state).
    pub window_t0_s: f64,
    /// Readings at `t_s`, SI.
    pub measured: [f64; N_CH],
    /// The model's readings at `t_s`, SI.
    pub predicted: [f64; N_CH],
    /// The model's attitude at `t_s` (quaternion, scalar first), for the 3-D view's ghost.
    pub predicted_q: [f64; 4],
    /// Each channel's white-noise σ the residuals are divided by, SI.
    pub sigma: [f64; N_CH],
    /// Mean normalised squared residual of each channel over the horizon (1 = noise only).
    pub mean_r2: [f64; N_CH],
    /// Each channel's share of the unexplained error (Σ r² − n) over the horizon.
    pub share: [f64; N_CH],
    /// The largest (regime, channel) cells over the horizon, largest share first.
    pub regimes: Vec<RegimeShare>,
    /// Upper edge of the noise band of `mean_r2`: a channel at or below it shows no gap.
    pub noise_band_mean_r2: f64,
    /// Rig-time span the shares cover [s] (up to the configured horizon).
    pub horizon_s: f64,
    /// Predictions since the previous frame, at the configured sample rate.
    pub series: Vec<ShadowSample>,
    /// Telemetry frames the shadow did not see since it started (it fell behind and dropped work).
    pub dropped_frames: u64,
    /// The shadow thread's CPU time per second of rig time (of a recomputed frame: the
    /// recomputation's, the flight software's re-run included).
    pub cpu_fraction: f64,
    /// Computed for a replay by the replaying platform's model, because the session was recorded
    /// without a shadow (absent in frames recorded live: false).
    #[serde(default)]
    pub recomputed: bool,
}

impl ShadowFrame {
    /// The channel with the largest share of the unexplained error, if any channel is above the
    /// noise band.
    pub fn worst_channel(&self) -> Option<usize> {
        (0..N_CH)
            .filter(|&c| self.mean_r2[c] > self.noise_band_mean_r2)
            .max_by(|a, b| self.share[*a].total_cmp(&self.share[*b]))
    }
}
