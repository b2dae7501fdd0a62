//! The 3-D view. Being written.
