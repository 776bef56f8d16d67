//! How a process waits for what it needs: the [`WaitStrategy`] (poll, yield, block on the
//! transport), and the [`Waiter`] that runs every wait of the runtime with a deadline, the
//! awaited peers' liveness and termination requests — the same over every transport.
//!
//! Measured on the 2-core development machine (`ipc-barrier`, crates/formation-bench): a
//! blocking wake-up across cores costs ~40 µs, a `sched_yield` poll round trip ~2 µs but keeps a
//! core busy, and pure spinning collapses as soon as there are more processes than cores. The
//! default ([`WaitStrategy::DEFAULT`]) is therefore a bounded poll-then-block.
//!
//! Whatever the strategy, waits are always bounded: blocking waits end at the deadline, and
//! every wait checks termination requests and the awaited peers' liveness at least every
//! [`Waiter::check_interval`], also across calls, so a fast loop that never waits long still
//! notices them.

use core::fmt;
use core::str::FromStr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use crate::ids::Peer;
use crate::transport::{Inputs, Link, PeerGone, TransportError};
use core::time::Duration;

use serde::{Deserialize, Serialize};

/// Strategy used by [`Topic::recv_until`](crate::Topic::recv_until) while no message is
/// available.
///
/// Deserializable (internally tagged with `kind`, kebab-case), e.g. in TOML:
///
/// ```toml
/// wait = { kind = "poll-then-block", polls = 20, block = "5ms" }
/// # or: wait = { kind = "spin", spins = 64 } / { kind = "yield", polls = 1 } / { kind = "block" }
/// ```
///
/// Durations are strings with a unit (`ns`, `us`, `ms`, `s`) or integers in microseconds. On the
/// command line the same strategies are written `spin[:SPINS]`, `yield[:POLLS]`,
/// `ptb[:POLLS[:BLOCK]]` (or `poll-then-block…`) and `block`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum WaitStrategy {
    /// Busy-poll, executing `spins` CPU spin-loop hints between two polls. Never gives up the
    /// core; only sensible when every process has a core of its own.
    Spin {
        /// Spin-loop hints between two polls.
        #[serde(default = "default_spins")]
        spins: u32,
    },
    /// Poll and call `sched_yield` after every `polls` empty polls. Never blocks: lets other
    /// runnable processes on the core go first, but still burns the core when they do not.
    Yield {
        /// Empty polls between two yields (`1` = yield after every empty poll).
        #[serde(default = "default_yield_polls")]
        polls: u32,
    },
    /// Poll up to `polls` times (yielding between polls), then block on the topic's event
    /// listener for at most `block` per wake-up. Polling restarts after every notification,
    /// since the next message usually follows shortly.
    PollThenBlock {
        /// Yield-polls before blocking.
        polls: u32,
        /// Upper bound of a single blocking wait (it is also cut by the deadline and the
        /// liveness-check interval).
        #[serde(with = "duration_serde")]
        block: Duration,
    },
    /// Block on the event listener right away (with a timeout, never forever).
    Block,
}

fn default_spins() -> u32 {
    64
}

fn default_yield_polls() -> u32 {
    1
}

impl WaitStrategy {
    /// The strategy chosen by measurement on the development machine (see the crate README):
    /// `PollThenBlock { polls: 20, block: 5ms }`.
    ///
    /// Pure barrier: 3–5× the rate of `Block`, equal to `Yield` at N=3 and ahead of it at
    /// N=10; with 100 µs of work per agent and round it stays within ~20 % of `Block` while
    /// `Yield` falls behind. 20 yield-polls (~2 µs each) cost about one blocking wake-up
    /// (~40 µs), the classic bound for spinning before blocking; 10–30 measured the same
    /// within noise. `block` only caps a single wait (a safety net against lost
    /// notifications); wake-ups normally end waits much earlier.
    pub const DEFAULT: WaitStrategy =
        WaitStrategy::PollThenBlock { polls: 20, block: Duration::from_millis(5) };

    /// Whether this strategy ever blocks on the event listener (and therefore needs senders to
    /// notify).
    pub fn blocks(&self) -> bool {
        matches!(self, WaitStrategy::PollThenBlock { .. } | WaitStrategy::Block)
    }
}

impl Default for WaitStrategy {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Error of parsing a [`WaitStrategy`] from its command-line form.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WaitStrategyParseError {
    /// Unknown strategy name.
    #[error(
        "unknown wait strategy {0:?} (expected spin[:SPINS], yield[:POLLS], ptb[:POLLS[:BLOCK]] or block)"
    )]
    UnknownKind(String),
    /// A numeric parameter did not parse.
    #[error("invalid number {0:?} in wait strategy")]
    BadNumber(String),
    /// A duration parameter did not parse.
    #[error(transparent)]
    BadDuration(#[from] DurationParseError),
    /// Too many `:`-separated parameters.
    #[error("too many parameters in wait strategy {0:?}")]
    TooManyParams(String),
}

impl FromStr for WaitStrategy {
    type Err = WaitStrategyParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut parts = s.split(':');
        let kind = parts.next().unwrap_or_default().trim().to_ascii_lowercase();
        let params: Vec<&str> = parts.collect();
        let num = |i: usize, default: u32| -> Result<u32, WaitStrategyParseError> {
            match params.get(i) {
                None => Ok(default),
                Some(p) => p.trim().parse().map_err(|_| WaitStrategyParseError::BadNumber((*p).to_owned())),
            }
        };
        let max_params = |n: usize| {
            if params.len() > n {
                Err(WaitStrategyParseError::TooManyParams(s.to_owned()))
            } else {
                Ok(())
            }
        };
        match kind.as_str() {
            "spin" => {
                max_params(1)?;
                Ok(WaitStrategy::Spin { spins: num(0, default_spins())? })
            }
            "yield" => {
                max_params(1)?;
                Ok(WaitStrategy::Yield { polls: num(0, default_yield_polls())?.max(1) })
            }
            "ptb" | "poll-then-block" | "pollthenblock" => {
                max_params(2)?;
                let (default_polls, default_block) = match WaitStrategy::DEFAULT {
                    WaitStrategy::PollThenBlock { polls, block } => (polls, block),
                    _ => (20, Duration::from_millis(5)),
                };
                let block = match params.get(1) {
                    None => default_block,
                    Some(p) => parse_duration(p)?,
                };
                Ok(WaitStrategy::PollThenBlock { polls: num(0, default_polls)?, block })
            }
            "block" => {
                max_params(0)?;
                Ok(WaitStrategy::Block)
            }
            _ => Err(WaitStrategyParseError::UnknownKind(s.to_owned())),
        }
    }
}

impl fmt::Display for WaitStrategy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WaitStrategy::Spin { spins } => write!(f, "spin:{spins}"),
            WaitStrategy::Yield { polls } => write!(f, "yield:{polls}"),
            WaitStrategy::PollThenBlock { polls, block } => {
                write!(f, "ptb:{polls}:{}", format_duration(*block))
            }
            WaitStrategy::Block => f.write_str("block"),
        }
    }
}

/// What the waiting loop should do after an empty poll.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Idle {
    /// Poll again (the idler already spun or yielded).
    Poll,
    /// Block on the listener for at most this long.
    Block(Duration),
}

/// Longest a poll phase of [`WaitStrategy::PollThenBlock`] lasts, whatever its count of polls:
/// a yield that hands the core to another busy process (a compiler beside the run) lasts that
/// process's scheduler slice, so counted yields alone can poll for tens of milliseconds while
/// a blocked process would have been woken at once. On an idle machine the default 20 polls take
/// about 40 µs (~2 µs a yield), well inside it.
pub const POLL_BUDGET: Duration = Duration::from_micros(100);

/// Per-wait state of a [`WaitStrategy`].
#[derive(Debug)]
pub struct Idler {
    strategy: WaitStrategy,
    empty_polls: u32,
    budget: Duration,
    polling_since: Option<Instant>,
}

impl Idler {
    /// A fresh idler (polling first), its poll phases bounded by [`POLL_BUDGET`].
    pub fn new(strategy: WaitStrategy) -> Self {
        Self::with_budget(strategy, POLL_BUDGET)
    }

    /// A fresh idler whose poll phases last at most `budget`.
    pub fn with_budget(strategy: WaitStrategy, budget: Duration) -> Self {
        Self { strategy, empty_polls: 0, budget, polling_since: None }
    }

    /// Called after a poll found nothing.
    pub fn on_empty(&mut self) -> Idle {
        self.on_empty_at(Instant::now())
    }

    /// [`Idler::on_empty`] with the time already read by the caller (a poll loop reads the
    /// clock once per empty poll: at two cores and ten processes yielding in turn, every
    /// nanosecond of an empty poll is paid by whichever process has work).
    pub fn on_empty_at(&mut self, now: Instant) -> Idle {
        match self.strategy {
            WaitStrategy::Spin { spins } => {
                for _ in 0..spins.max(1) {
                    core::hint::spin_loop();
                }
                Idle::Poll
            }
            WaitStrategy::Yield { polls } => {
                self.empty_polls += 1;
                if self.empty_polls >= polls.max(1) {
                    self.empty_polls = 0;
                    std::thread::yield_now();
                } else {
                    core::hint::spin_loop();
                }
                Idle::Poll
            }
            WaitStrategy::PollThenBlock { polls, block } => {
                let since = *self.polling_since.get_or_insert(now);
                if self.empty_polls < polls && now.saturating_duration_since(since) < self.budget {
                    self.empty_polls += 1;
                    std::thread::yield_now();
                    Idle::Poll
                } else {
                    Idle::Block(block.max(Duration::from_micros(1)))
                }
            }
            WaitStrategy::Block => Idle::Block(Duration::MAX),
        }
    }

    /// Called when a blocking wait was ended by a notification: start polling again.
    pub fn on_notified(&mut self) {
        self.empty_polls = 0;
        self.polling_since = None;
    }
}

/// Error of parsing a duration such as `5ms`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid duration {0:?} (expected e.g. 250us, 5ms, 1s, or an integer number of microseconds)")]
pub struct DurationParseError(pub String);

/// Parses `"<int><unit>"` with unit `ns`, `us`, `ms` or `s`; a bare integer is microseconds.
pub fn parse_duration(s: &str) -> Result<Duration, DurationParseError> {
    let t = s.trim();
    let split = t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len());
    let (digits, unit) = t.split_at(split);
    let value: u64 = digits.parse().map_err(|_| DurationParseError(s.to_owned()))?;
    match unit.trim() {
        "ns" => Ok(Duration::from_nanos(value)),
        "" | "us" | "µs" => Ok(Duration::from_micros(value)),
        "ms" => Ok(Duration::from_millis(value)),
        "s" => Ok(Duration::from_secs(value)),
        _ => Err(DurationParseError(s.to_owned())),
    }
}

/// Formats a duration in the largest unit that represents it exactly.
pub fn format_duration(d: Duration) -> String {
    let ns = d.as_nanos();
    if ns.is_multiple_of(1_000_000_000) {
        format!("{}s", ns / 1_000_000_000)
    } else if ns.is_multiple_of(1_000_000) {
        format!("{}ms", ns / 1_000_000)
    } else if ns.is_multiple_of(1_000) {
        format!("{}us", ns / 1_000)
    } else {
        format!("{ns}ns")
    }
}

mod duration_serde {
    use core::time::Duration;
    use serde::{de, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&super::format_duration(*d))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Duration, D::Error> {
        struct V;
        impl de::Visitor<'_> for V {
            type Value = Duration;
            fn expecting(&self, f: &mut core::fmt::Formatter) -> core::fmt::Result {
                f.write_str("a duration like \"5ms\" or an integer number of microseconds")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Duration, E> {
                super::parse_duration(v).map_err(E::custom)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Duration, E> {
                Ok(Duration::from_micros(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Duration, E> {
                u64::try_from(v).map(Duration::from_micros).map_err(|_| E::custom("negative duration"))
            }
        }
        d.deserialize_any(V)
    }
}

/// SIGINT / SIGTERM received: the runtime's own flag (transports install no signal handler).
#[derive(Debug, Clone)]
pub struct Termination(Arc<AtomicBool>);

impl Termination {
    /// Registers SIGINT and SIGTERM to set the flag (they no longer kill the process).
    pub fn install() -> std::io::Result<Self> {
        let flag = Arc::new(AtomicBool::new(false));
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register(sig, Arc::clone(&flag))?;
        }
        Ok(Self(flag))
    }

    /// A flag no signal sets (tests, in-process runs).
    pub fn never() -> Self {
        Self(Arc::new(AtomicBool::new(false)))
    }

    /// Whether termination was requested.
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    /// Requests termination (tests).
    pub fn request(&self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Why a wait ended without what it waited for.
#[derive(Debug, thiserror::Error)]
pub enum WaitError<E> {
    /// SIGINT/SIGTERM.
    #[error("termination requested")]
    Terminated,
    /// The deadline passed.
    #[error("nothing arrived for {waited:?}")]
    Timeout {
        /// Time spent in this wait.
        waited: Duration,
    },
    /// An awaited peer's process is gone.
    #[error(transparent)]
    Gone(PeerGone),
    /// The transport failed.
    #[error(transparent)]
    Transport(TransportError),
    /// The caller's poll failed.
    #[error("{0}")]
    Poll(E),
}

impl WaitError<()> {
    /// The same error for a wait whose poll cannot fail.
    pub fn lift<E>(self) -> WaitError<E> {
        match self {
            WaitError::Terminated | WaitError::Poll(()) => WaitError::Terminated,
            WaitError::Timeout { waited } => WaitError::Timeout { waited },
            WaitError::Gone(g) => WaitError::Gone(g),
            WaitError::Transport(t) => WaitError::Transport(t),
        }
    }
}

/// Runs the waits of one process: polls by the [`WaitStrategy`], blocks on the transport, and
/// checks termination and the awaited peers at least every [`Waiter::check_interval`].
#[derive(Debug)]
pub struct Waiter {
    strategy: WaitStrategy,
    termination: Termination,
    check_interval: Duration,
    next_check: Instant,
}

impl Waiter {
    /// Liveness and termination are checked every 50 ms of waiting (and of busy looping).
    pub const DEFAULT_CHECK_INTERVAL: Duration = Duration::from_millis(50);

    /// A waiter with `strategy`, watching `termination`.
    pub fn new(strategy: WaitStrategy, termination: Termination) -> Self {
        Self {
            strategy,
            termination,
            check_interval: Self::DEFAULT_CHECK_INTERVAL,
            next_check: Instant::now(),
        }
    }

    /// How often termination and liveness are checked.
    pub fn check_interval(&self) -> Duration {
        self.check_interval
    }

    /// The termination flag.
    pub fn termination(&self) -> &Termination {
        &self.termination
    }

    /// Checks termination and `peers` now if the interval is up (between waits of a fast loop).
    pub fn checkpoint<L: Link + ?Sized>(
        &mut self,
        link: &mut L,
        peers: &[Peer],
    ) -> Result<(), WaitError<()>> {
        let now = Instant::now();
        if now >= self.next_check {
            self.next_check = now + self.check_interval;
            if self.termination.requested() {
                return Err(WaitError::Terminated);
            }
            link.check_peers(peers).map_err(WaitError::Gone)?;
        }
        Ok(())
    }

    /// Calls `poll` until it is [`Polled::Ready`], waiting by the strategy in between on the
    /// inputs it names; fails at `deadline`, on termination, or when one of `peers` is gone.
    /// `poll` is called at least once, and once more after the deadline before giving up (what
    /// arrived in time is taken).
    ///
    /// Its second argument says whether frames the wait is not for may have arrived since the
    /// last look: true after a wake-up (or one found pending) and after every liveness check,
    /// false at the first poll (the caller has just looked, between its waits) and in between.
    /// A poll that also watches a channel it does not wait on (an agent's `ctl` while it waits
    /// for its downlink) reads it then, not at every empty poll: such frames wake the process,
    /// so one is read at the latest when the poll phase ends, or at the next check under
    /// strategies that never block.
    pub fn until<L, T, E>(
        &mut self,
        link: &mut L,
        deadline: Instant,
        peers: &[Peer],
        mut poll: impl FnMut(&mut L, bool) -> Result<Polled<T>, E>,
    ) -> Result<T, WaitError<E>>
    where
        L: Link + ?Sized,
    {
        let start = Instant::now();
        let mut idler = Idler::new(self.strategy);
        let mut fresh = false;
        loop {
            let on = match poll(link, fresh).map_err(WaitError::Poll)? {
                Polled::Ready(v) => return Ok(v),
                Polled::Pending(on) => on,
            };
            fresh = false;
            let now = Instant::now();
            if now >= self.next_check || now >= deadline {
                self.next_check = now + self.check_interval;
                fresh = true;
                if self.termination.requested() {
                    return Err(WaitError::Terminated);
                }
                link.check_peers(peers).map_err(WaitError::Gone)?;
                if now >= deadline {
                    // A last look: what arrived by the deadline counts.
                    if let Polled::Ready(v) = poll(link, true).map_err(WaitError::Poll)? {
                        return Ok(v);
                    }
                    return Err(WaitError::Timeout { waited: now - start });
                }
            }
            match idler.on_empty_at(now) {
                Idle::Poll => {}
                Idle::Block(max) => {
                    // The wake-ups of frames the polls already took would end the block at once
                    // and start the polls over: consume them, and poll once more before
                    // blocking (a frame is sent before its wake-up, so none is missed).
                    if link.take_wakeups(on).map_err(WaitError::Transport)? {
                        fresh = true;
                        continue;
                    }
                    let until =
                        now.checked_add(max).map_or(deadline, |t| t.min(deadline)).min(self.next_check);
                    if link.wait_on(until, on).map_err(WaitError::Transport)? {
                        idler.on_notified();
                        fresh = true;
                    }
                }
            }
        }
    }
}

/// What one poll of [`Waiter::until`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Polled<T> {
    /// What the wait is for.
    Ready(T),
    /// Not yet: wait (when the strategy blocks) for a frame of these inputs.
    Pending(Inputs),
}

impl Polled<()> {
    /// A lock-step gather, one uplink per sender (`have`, indexed as the link's `recv_up`):
    /// ready when all are in, else waiting for the first still missing (the others have
    /// usually arrived by the time it does, and are taken by polling).
    pub fn first_missing(have: &[bool]) -> Self {
        match have.iter().position(|&h| !h) {
            None => Polled::Ready(()),
            Some(i) => Polled::Pending(Inputs::Up(i as u32)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_cli_forms() {
        assert_eq!("spin".parse::<WaitStrategy>().unwrap(), WaitStrategy::Spin { spins: 64 });
        assert_eq!("spin:8".parse::<WaitStrategy>().unwrap(), WaitStrategy::Spin { spins: 8 });
        assert_eq!("yield".parse::<WaitStrategy>().unwrap(), WaitStrategy::Yield { polls: 1 });
        assert_eq!("yield:4".parse::<WaitStrategy>().unwrap(), WaitStrategy::Yield { polls: 4 });
        assert_eq!("block".parse::<WaitStrategy>().unwrap(), WaitStrategy::Block);
        assert_eq!("ptb".parse::<WaitStrategy>().unwrap(), WaitStrategy::DEFAULT);
        assert_eq!(
            "ptb:100:2ms".parse::<WaitStrategy>().unwrap(),
            WaitStrategy::PollThenBlock { polls: 100, block: Duration::from_millis(2) }
        );
        assert_eq!(
            "poll-then-block:7:250us".parse::<WaitStrategy>().unwrap(),
            WaitStrategy::PollThenBlock { polls: 7, block: Duration::from_micros(250) }
        );
        assert!("nap".parse::<WaitStrategy>().is_err());
        assert!("spin:x".parse::<WaitStrategy>().is_err());
        assert!("block:1".parse::<WaitStrategy>().is_err());
        assert!("ptb:1:5parsecs".parse::<WaitStrategy>().is_err());
        for s in [
            WaitStrategy::Spin { spins: 3 },
            WaitStrategy::Yield { polls: 2 },
            WaitStrategy::PollThenBlock { polls: 9, block: Duration::from_micros(1500) },
            WaitStrategy::Block,
        ] {
            assert_eq!(s.to_string().parse::<WaitStrategy>().unwrap(), s);
        }
    }

    #[test]
    fn deserialize_toml_and_json() {
        #[derive(Deserialize)]
        struct Cfg {
            wait: WaitStrategy,
        }
        let c: Cfg =
            toml::from_str(r#"wait = { kind = "poll-then-block", polls = 50, block = "5ms" }"#).unwrap();
        assert_eq!(c.wait, WaitStrategy::PollThenBlock { polls: 50, block: Duration::from_millis(5) });
        let c: Cfg = toml::from_str(r#"wait = { kind = "spin" }"#).unwrap();
        assert_eq!(c.wait, WaitStrategy::Spin { spins: 64 });
        let c: Cfg = toml::from_str(r#"wait = { kind = "block" }"#).unwrap();
        assert_eq!(c.wait, WaitStrategy::Block);
        let w: WaitStrategy =
            serde_json::from_str(r#"{"kind":"poll-then-block","polls":3,"block":750}"#).unwrap();
        assert_eq!(w, WaitStrategy::PollThenBlock { polls: 3, block: Duration::from_micros(750) });
        let w: WaitStrategy = serde_json::from_str(r#"{"kind":"yield","polls":2}"#).unwrap();
        assert_eq!(w, WaitStrategy::Yield { polls: 2 });
        assert!(serde_json::from_str::<WaitStrategy>(r#"{"kind":"nap"}"#).is_err());
        // Round trip through JSON.
        let s = serde_json::to_string(&WaitStrategy::DEFAULT).unwrap();
        assert_eq!(serde_json::from_str::<WaitStrategy>(&s).unwrap(), WaitStrategy::DEFAULT);
    }

    #[test]
    fn idler_poll_then_block() {
        let ptb = WaitStrategy::PollThenBlock { polls: 2, block: Duration::from_millis(1) };
        let mut idler = Idler::with_budget(ptb, Duration::MAX);
        assert_eq!(idler.on_empty(), Idle::Poll);
        assert_eq!(idler.on_empty(), Idle::Poll);
        assert_eq!(idler.on_empty(), Idle::Block(Duration::from_millis(1)));
        assert_eq!(idler.on_empty(), Idle::Block(Duration::from_millis(1)));
        idler.on_notified();
        assert_eq!(idler.on_empty(), Idle::Poll);
        let mut block = Idler::new(WaitStrategy::Block);
        assert!(matches!(block.on_empty(), Idle::Block(_)));
        let mut spin = Idler::new(WaitStrategy::Spin { spins: 1 });
        assert_eq!(spin.on_empty(), Idle::Poll);
    }

    #[test]
    fn idler_poll_phase_ends_with_its_budget() {
        let ptb = WaitStrategy::PollThenBlock { polls: 1000, block: Duration::from_millis(1) };
        // A spent budget blocks at once, however many polls are left.
        let mut idler = Idler::with_budget(ptb, Duration::ZERO);
        assert_eq!(idler.on_empty(), Idle::Block(Duration::from_millis(1)));
        idler.on_notified();
        assert_eq!(idler.on_empty(), Idle::Block(Duration::from_millis(1)));
        // A budget that outlasts the polls leaves the count in charge.
        let mut idler = Idler::with_budget(
            WaitStrategy::PollThenBlock { polls: 1, block: Duration::from_millis(1) },
            Duration::MAX,
        );
        assert_eq!(idler.on_empty(), Idle::Poll);
        assert_eq!(idler.on_empty(), Idle::Block(Duration::from_millis(1)));
    }

    #[test]
    fn the_budget_runs_on_the_callers_clock() {
        // The poll loop hands the idler the time it read for its own checks: the budget is
        // measured from the first empty poll's time to the current one's, not by a clock of
        // the idler's own (so a loop reading the time once per poll sees the same phase).
        let ptb = WaitStrategy::PollThenBlock { polls: 1000, block: Duration::from_millis(5) };
        let mut idler = Idler::with_budget(ptb, Duration::from_millis(1));
        let t0 = Instant::now();
        assert_eq!(idler.on_empty_at(t0), Idle::Poll);
        assert_eq!(idler.on_empty_at(t0 + Duration::from_micros(999)), Idle::Poll);
        assert_eq!(idler.on_empty_at(t0 + Duration::from_millis(1)), Idle::Block(Duration::from_millis(5)));
        // A wake-up starts a new phase at the next empty poll's time.
        idler.on_notified();
        let t1 = t0 + Duration::from_secs(1);
        assert_eq!(idler.on_empty_at(t1), Idle::Poll);
        assert_eq!(idler.on_empty_at(t1 + Duration::from_micros(500)), Idle::Poll);
        // A time before the phase began (a caller's stale reading) does not underflow.
        assert_eq!(idler.on_empty_at(t0), Idle::Poll);
    }

    #[test]
    fn durations() {
        assert_eq!(parse_duration("5ms").unwrap(), Duration::from_millis(5));
        assert_eq!(parse_duration("250").unwrap(), Duration::from_micros(250));
        assert_eq!(parse_duration("3s").unwrap(), Duration::from_secs(3));
        assert_eq!(parse_duration("10ns").unwrap(), Duration::from_nanos(10));
        assert!(parse_duration("ms").is_err());
        assert!(parse_duration("-1ms").is_err());
        assert_eq!(format_duration(Duration::from_micros(1500)), "1500us");
        assert_eq!(format_duration(Duration::from_millis(5)), "5ms");
    }
}
