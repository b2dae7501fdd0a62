//! Freed heap memory handed back to the system while the platform serves.
//!
//! A served platform allocates ~11 000 times a second across its threads (link, replays, range
//! queries, the recorder, the shadow). Over a soak its live heap stayed flat (heaptrack: ~4 MB,
//! peak 6 MB), yet its resident memory crept by ~4–5 MB an hour: glibc's per-thread arenas keep
//! what is freed inside them. `malloc_trim(0)` returns those free pages; it runs on a blocking
//! thread of the runtime, never on the control loop's.

use std::time::Duration;

/// Trims the heap every `period`, forever (the task ends with the runtime).
pub async fn trim_every(period: Duration) {
    let mut every = tokio::time::interval(period);
    every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    // The first tick is immediate: nothing has been freed yet.
    every.tick().await;
    loop {
        every.tick().await;
        let _ = tokio::task::spawn_blocking(trim).await;
    }
}

/// Returns the free pages of every arena to the system.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn trim() {
    // SAFETY: malloc_trim only walks the allocator's own free lists; it takes no pointers.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// Other allocators return memory themselves.
#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn trim() {}

#[cfg(test)]
mod tests {
    use crate::link::LinkConfig;

    #[test]
    fn the_trim_period_comes_from_link_toml_and_a_negative_one_is_refused() {
        let cfg = LinkConfig::parse(LinkConfig::DEFAULT_TOML).expect("assets/link.toml");
        assert_eq!(cfg.memory_trim_period_s, 60.0);
        let bad = LinkConfig::DEFAULT_TOML.replace("memory_trim_period_s = 60.0", "memory_trim_period_s = -1.0");
        let err = LinkConfig::parse(&bad).expect_err("a negative period").to_string();
        println!("{err}");
        assert!(err.contains("link.memory_trim_period_s"), "{err}");
    }
}
