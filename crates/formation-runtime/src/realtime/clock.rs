//! The real-time clock: CLOCK_MONOTONIC in nanoseconds, shared by every process of one host,
//! and sleeping until an absolute deadline (`clock_nanosleep` with `TIMER_ABSTIME`), so that a
//! loop's instants never drift however long each iteration takes.

use formation_sampled::stats::LoopStats;

/// CLOCK_MONOTONIC now, ns.
#[allow(unsafe_code)] // clock_gettime
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a plain syscall writing into a local.
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns`, or a signal arrives (the caller checks
/// its termination flag and sleeps again).
#[allow(unsafe_code)] // clock_nanosleep
pub fn sleep_until(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: a plain syscall reading a local; EINTR just returns early.
    unsafe {
        libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut());
    }
}

/// The instants of one loop against the run's epoch: `epoch + phase + k · period`.
#[derive(Debug, Clone)]
pub struct Schedule {
    epoch_ns: u64,
    phase_ns: u64,
    period_ns: u64,
    /// Index of the next instant.
    k: u64,
    /// Deadline of the instant being run (the next one's start).
    running_deadline: u64,
    /// The instant being run is already counted as missed.
    counted: bool,
}

impl Schedule {
    /// A loop of `period_ns` and `phase_ns` from `epoch_ns`.
    pub fn new(epoch_ns: u64, phase_ns: u64, period_ns: u64) -> Self {
        Self { epoch_ns, phase_ns, period_ns, k: 0, running_deadline: 0, counted: false }
    }

    /// The next instant's deadline (absolute, ns).
    pub fn deadline(&self) -> u64 {
        self.epoch_ns + self.phase_ns + self.k * self.period_ns
    }

    /// The next instant in run time (ns since the epoch).
    pub fn run_time(&self) -> u64 {
        self.phase_ns + self.k * self.period_ns
    }

    /// The loop woke at `now` for the instant due: records its lateness and moves on to the
    /// next instant in the future. An instant is missed when it runs after the next one was
    /// due; the instants that passed meanwhile are skipped (never run late) and missed too.
    /// Returns the instant being run (run time, ns).
    pub fn start(&mut self, now: u64, stats: &mut LoopStats) -> u64 {
        let due = self.deadline();
        let late = now.saturating_sub(due);
        stats.jitter.record(late as f64 * 1e-9);
        let instant = self.run_time();
        let skipped = late / self.period_ns;
        self.counted = skipped > 0;
        if self.counted {
            stats.misses += skipped + 1;
        }
        self.k += 1 + skipped;
        self.running_deadline = self.deadline();
        instant
    }

    /// The instant's work ended at `now`: ending after the next instant was due is a miss.
    pub fn finish(&mut self, now: u64, stats: &mut LoopStats) {
        if !self.counted && now > self.running_deadline {
            stats.misses += 1;
            self.counted = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn late_wake_ups_count_the_instants_they_skip() {
        let mut s = Schedule::new(1_000, 0, 100);
        let mut st = LoopStats::default();
        assert_eq!(s.start(1_000, &mut st), 0);
        assert_eq!(s.deadline(), 1_100);
        s.finish(1_050, &mut st);
        assert_eq!(st.misses, 0, "done before the next instant");
        // Woke 250 ns late for the instant at 1_100: it ran after 1_200 and 1_300 were due,
        // those two are skipped; three misses.
        assert_eq!(s.start(1_350, &mut st), 100);
        assert_eq!(st.misses, 3);
        assert_eq!(s.deadline(), 1_400);
        s.finish(1_500, &mut st);
        assert_eq!(st.misses, 3, "already counted");
        assert_eq!(s.start(1_400, &mut st), 400);
        s.finish(1_501, &mut st);
        assert_eq!(st.misses, 4, "on time but overran the next instant");
        assert!(now_ns() > 0);
        let t = now_ns();
        sleep_until(t + 1_000_000);
        assert!(now_ns() >= t + 1_000_000, "sleep_until returns at or after the deadline");
    }
}
