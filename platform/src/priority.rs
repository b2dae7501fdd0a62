//! Thread priorities: the 200 Hz control loop comes first. A served platform's own background
//! work — the diagnosis, the shadow model, the session recorder's compression, the link and
//! file serving — runs below it by default, at a raised nice value that needs no privilege, so
//! that pressing Diagnose or opening a browser on the lab PC cannot cost the loop a tick. The
//! loop itself takes real-time priority (SCHED_FIFO) where it is allowed
//! (`link::control_loop::Realtime`).

use std::sync::atomic::{AtomicBool, Ordering};

/// How far below the loop a background thread runs: its nice value (0 normal … 19 lowest).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Background {
    /// Work whose queue must not overflow (the session recorder): a little below.
    Recorder = 5,
    /// The link's threads (WebSocket clients, session downloads).
    Link = 10,
    /// Work that may fall behind or drop (diagnosis, shadow model).
    Lowest = 19,
}

/// Whether the control loop holds real-time priority (set by the loop once it has it).
static LOOP_REALTIME: AtomicBool = AtomicBool::new(false);

/// Says that the control loop got (or gave up) SCHED_FIFO: background threads lowered after
/// this choose their class by it ([`below_the_loop`]).
pub fn set_loop_realtime(yes: bool) {
    LOOP_REALTIME.store(yes, Ordering::SeqCst);
}

/// Whether the control loop said it holds real-time priority.
pub fn loop_is_realtime() -> bool {
    LOOP_REALTIME.load(Ordering::SeqCst)
}

/// Lowers the calling thread to `level`. Raising a nice value needs no privilege; on a system
/// that refuses it anyway the thread runs on at its old priority (nothing else depends on it).
///
/// [`Background::Lowest`] also takes SCHED_IDLE (no privilege either) where the loop is an
/// ordinary thread: nice 19 alone still left a diagnosis on both cores able to hold such a loop
/// off for milliseconds (`platform bench --link --diagnose --rt-priority 0`: 8 overruns in 30 s),
/// where an idle-class thread yields to any ordinary one at once. A SCHED_FIFO loop preempts
/// every ordinary thread anyway, so there it stays at nice 19: an idle-class diagnosis would get
/// no CPU at all while anything else on the PC is busy (a build, a browser), and Diagnose would
/// never finish.
pub fn below_the_loop(level: Background) {
    #[cfg(target_os = "linux")]
    // SAFETY: gettid has no preconditions; setpriority(PRIO_PROCESS, tid, n) changes only the
    // nice value of that one thread (Linux threads are scheduled entities of their own);
    // sched_setscheduler(0, ..) changes only the calling thread and `param` lives across it.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        libc::setpriority(libc::PRIO_PROCESS, tid, level as libc::c_int);
        if level == Background::Lowest && !loop_is_realtime() {
            let param = libc::sched_param { sched_priority: 0 };
            libc::sched_setscheduler(0, libc::SCHED_IDLE, &param);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = level;
}

/// The calling thread's nice value (for tests and the start-up line).
pub fn nice_now() -> i32 {
    #[cfg(target_os = "linux")]
    // SAFETY: as above; getpriority only reads.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        libc::getpriority(libc::PRIO_PROCESS, tid)
    }
    #[cfg(not(target_os = "linux"))]
    0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_background_thread_runs_below_and_others_are_untouched() {
        let before = nice_now();
        let lowered = std::thread::spawn(|| {
            below_the_loop(Background::Lowest);
            nice_now()
        })
        .join()
        .expect("thread");
        println!("nice: this thread {before}, a background thread {lowered}, this thread after {}", nice_now());
        #[cfg(target_os = "linux")]
        {
            // SAFETY: sched_getscheduler(0) reads the calling thread's policy.
            let idle = std::thread::spawn(|| {
                below_the_loop(Background::Lowest);
                (loop_is_realtime(), unsafe { libc::sched_getscheduler(0) })
            })
            .join()
            .expect("thread");
            println!(
                "policy of a lowest background thread (loop real-time: {}): {} (SCHED_IDLE = {}, SCHED_OTHER = {})",
                idle.0,
                idle.1,
                libc::SCHED_IDLE,
                libc::SCHED_OTHER
            );
            // Idle class beside an ordinary loop; nice 19 only beside a SCHED_FIFO one.
            assert_eq!(idle.1, if idle.0 { libc::SCHED_OTHER } else { libc::SCHED_IDLE });
        }
        #[cfg(target_os = "linux")]
        assert_eq!(lowered, 19.max(before));
        assert_eq!(nice_now(), before);
    }
}
