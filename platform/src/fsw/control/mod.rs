//! Controllers, steering laws and modulators (paper Eq. 11, 14, Fig. 13, PWPM).
