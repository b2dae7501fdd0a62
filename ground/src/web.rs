//! Web entry. Being written.
