//! The one operating-system call of the crate: lowering the priority of the console's threads.

/// Add `delta` (≥ 0) to the calling thread's nice value, so that the console's renderer and
/// connection threads yield the CPU to the control thread. Best effort: failures are ignored
/// (the console then runs at the process's priority). A no-op on systems other than Linux.
///
/// On Linux `setpriority(PRIO_PROCESS, 0, n)` applies to the calling thread only (threads are
/// tasks with their own nice value; `man 2 setpriority`, "BUGS" / NPTL notes).
#[cfg(target_os = "linux")]
pub(crate) fn lower_priority(delta: i32) {
    if delta <= 0 {
        return;
    }
    // SAFETY: getpriority/setpriority take plain integers and touch no memory of ours.
    unsafe {
        let current = libc::getpriority(libc::PRIO_PROCESS, 0);
        libc::setpriority(libc::PRIO_PROCESS, 0, (current + delta).min(19));
    }
}

#[cfg(not(target_os = "linux"))]
pub(crate) fn lower_priority(_delta: i32) {}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    /// The calling thread's nice value, field 19 of `/proc/thread-self/stat` (proc(5)).
    fn nice() -> i32 {
        let stat = std::fs::read_to_string("/proc/thread-self/stat").unwrap();
        // The command name (field 2) is in parentheses and may contain spaces.
        let rest = &stat[stat.rfind(')').unwrap() + 2..];
        rest.split(' ').nth(16).unwrap().parse().unwrap()
    }

    #[test]
    fn only_the_calling_thread_is_lowered() {
        // Expected: proc(5)'s per-thread nice rises by the delta (capped at 19); the spawning
        // thread keeps its own.
        let before = nice();
        let (t_before, t_after) = std::thread::spawn(|| {
            let b = nice();
            super::lower_priority(5);
            (b, nice())
        })
        .join()
        .unwrap();
        assert_eq!(t_after, (t_before + 5).min(19));
        assert_eq!(nice(), before, "the caller's thread is unchanged");
    }
}
