//! The ground station app (panels, plots, commands). Being written.
