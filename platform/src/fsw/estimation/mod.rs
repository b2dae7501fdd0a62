//! Attitude and mass-property estimation (paper Eq. 7–9, Eq. 15).
