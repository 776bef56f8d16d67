//! What a process has received and not read yet: one FIFO per input channel, filled by Zenoh's
//! subscriber callbacks (on Zenoh's threads), drained by the runtime's `recv_*`, and a condition
//! variable that wakes the runtime's `wait`.

use std::collections::VecDeque;
use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::Instant;

/// One input channel's queue.
#[derive(Debug)]
struct Queue {
    name: String,
    frames: VecDeque<Vec<u8>>,
    /// Frames beyond this are dropped (and counted): only a flood can reach it, since the
    /// runtime's senders stay within the capacities the trait states.
    cap: usize,
    /// Whether a frame here wakes a waiting receiver (`rec` does not).
    wakes: bool,
    dropped: u64,
}

#[derive(Debug, Default)]
struct State {
    queues: Vec<Queue>,
    /// Something other than a frame happened (a member appeared or vanished).
    event: bool,
}

/// The inputs of one process.
#[derive(Debug, Default)]
pub(crate) struct Inbox {
    state: Mutex<State>,
    ready: Condvar,
}

impl Inbox {
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Adds an input channel; returns its index.
    pub(crate) fn channel(&self, name: &str, cap: usize, wakes: bool) -> usize {
        let mut s = self.lock();
        s.queues.push(Queue { name: name.into(), frames: VecDeque::new(), cap, wakes, dropped: 0 });
        s.queues.len() - 1
    }

    /// A frame arrived on channel `ch`.
    pub(crate) fn push(&self, ch: usize, frame: Vec<u8>) {
        let mut s = self.lock();
        let Some(q) = s.queues.get_mut(ch) else { return };
        if q.frames.len() >= q.cap {
            q.dropped += 1;
            if q.dropped.is_power_of_two() {
                tracing::warn!(channel = %q.name, dropped = q.dropped, "a flood on {}: frames beyond {} unread are dropped", q.name, q.cap);
            }
            return;
        }
        q.frames.push_back(frame);
        let wakes = q.wakes;
        drop(s);
        if wakes {
            self.ready.notify_all();
        }
    }

    /// Something that a waiting receiver should look at (a liveliness change).
    pub(crate) fn event(&self) {
        self.lock().event = true;
        self.ready.notify_all();
    }

    /// The oldest frame of channel `ch` into `buf`.
    pub(crate) fn pop(&self, ch: usize, buf: &mut Vec<u8>) -> bool {
        let mut s = self.lock();
        match s.queues.get_mut(ch).and_then(|q| q.frames.pop_front()) {
            Some(f) => {
                buf.clear();
                buf.extend_from_slice(&f);
                true
            }
            None => false,
        }
    }

    /// Blocks until a waking channel holds a frame, an event happened, or `until`; true unless
    /// `until` ended it. It looks at what is queued, not at notifications, so a frame already
    /// taken never ends a wait.
    pub(crate) fn wait(&self, until: Instant) -> bool {
        let mut s = self.lock();
        loop {
            if s.event || s.queues.iter().any(|q| q.wakes && !q.frames.is_empty()) {
                s.event = false;
                return true;
            }
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return false;
            }
            s = self.ready.wait_timeout(s, left).unwrap_or_else(|p| p.into_inner()).0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use std::time::Duration;

    #[test]
    fn frames_keep_their_order_and_a_flood_is_cut_at_the_cap() {
        let inbox = Inbox::default();
        let a = inbox.channel("a", 3, true);
        for i in 0..5u8 {
            inbox.push(a, vec![i]);
        }
        let mut buf = Vec::new();
        let mut got = Vec::new();
        while inbox.pop(a, &mut buf) {
            got.push(buf[0]);
        }
        assert_eq!(got, [0, 1, 2]);
        assert!(!inbox.pop(7, &mut buf), "an unknown channel is empty");
    }

    #[test]
    fn wait_returns_on_a_waking_frame_and_not_on_a_silent_one() {
        let inbox = Arc::new(Inbox::default());
        let quiet = inbox.channel("rec", 8, false);
        let loud = inbox.channel("ctl", 8, true);
        inbox.push(quiet, vec![1]);
        let t0 = Instant::now();
        assert!(!inbox.wait(t0 + Duration::from_millis(50)), "the deadline ended it");
        assert!(t0.elapsed() >= Duration::from_millis(50), "a record does not wake");
        let i2 = Arc::clone(&inbox);
        let h = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            i2.push(loud, vec![2]);
        });
        let t0 = Instant::now();
        assert!(inbox.wait(t0 + Duration::from_secs(10)), "a wake-up ended it");
        assert!(t0.elapsed() < Duration::from_secs(5), "a control frame wakes");
        h.join().unwrap();
        inbox.event();
        let t0 = Instant::now();
        let mut buf = Vec::new();
        assert!(inbox.pop(loud, &mut buf));
        assert!(inbox.wait(t0 + Duration::from_secs(10)), "the event ended it");
        assert!(t0.elapsed() < Duration::from_secs(5), "an event wakes");
    }
}
