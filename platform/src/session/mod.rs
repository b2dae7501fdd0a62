//! Recorded sessions: every run in one MCAP file, read back, exported.
