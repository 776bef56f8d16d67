//! Progress of a long run on stderr: simulated time, steps per second and the time left.
//!
//! One [`Progress`] per run (or per case of a batch). Feed it every step (or every record the
//! coordinator gathers) with [`Progress::update`]; it costs a clock read per call and writes at
//! most a few times a second. It stays silent for runs that end within [`Style::show_after`]
//! (1 s) and with `quiet`. On a terminal it redraws one line in place and erases it at the end;
//! when stderr is not a terminal (a log, a pipe, a test) it prints a plain line every
//! [`Style::plain_every`] (2 s) instead, and a last line when the run ends, so that a log shows
//! how far the run got:
//!
//! ```text
//! progress: ch7-case2 · lagrange: t = 3.200 / 10 s (32 %), 1850 steps/s, eta 3.7 s
//! ```
//!
//! ```no_run
//! use formation::progress::Progress;
//! // `formation study`, one case after another:
//! for (k, case) in ["a", "b"].iter().enumerate() {
//!     let mut p = Progress::new(format!("case {}/2 {case}", k + 1), 10.0, false);
//!     for step in 1..=10_000u64 {
//!         // … take the step …
//!         p.update(step, step as f64 * 1e-3);
//!     }
//!     p.finish();
//! }
//! ```

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// Environment variable: seconds before progress appears (default 1; `0` shows it on every
/// run, as the tests do).
pub const SHOW_AFTER_ENV: &str = "FORMATION_PROGRESS_AFTER";

/// When and how often progress is written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Style {
    /// Runs that end sooner show nothing (default 1 s, or [`SHOW_AFTER_ENV`]).
    pub show_after: Duration,
    /// Redraw interval on a terminal (default 100 ms).
    pub redraw_every: Duration,
    /// Interval between plain lines when stderr is not a terminal (default 2 s).
    pub plain_every: Duration,
    /// Redraw one line in place (a terminal) rather than print lines.
    pub terminal: bool,
}

impl Default for Style {
    fn default() -> Self {
        let show_after = std::env::var(SHOW_AFTER_ENV)
            .ok()
            .and_then(|s| s.trim().parse::<f64>().ok())
            .filter(|s| s.is_finite() && *s >= 0.0)
            .map_or(Duration::from_secs(1), Duration::from_secs_f64);
        Self {
            show_after,
            redraw_every: Duration::from_millis(100),
            plain_every: Duration::from_secs(2),
            terminal: std::io::stderr().is_terminal(),
        }
    }
}

/// The progress of one run; see the module documentation.
pub struct Progress {
    label: String,
    t_final: f64,
    style: Style,
    quiet: bool,
    out: Box<dyn Write + Send>,
    start: Instant,
    /// Time of the last line written (None: nothing written yet).
    last: Option<Instant>,
    /// Simulated time and step of the first update (rates are measured from it).
    first: Option<(f64, u64)>,
    step: u64,
    t: f64,
}

impl Progress {
    /// Progress of a run labelled `label` that ends at simulated time `t_final`, on stderr;
    /// `quiet` silences it.
    pub fn new(label: impl Into<String>, t_final: f64, quiet: bool) -> Self {
        Self::with(label, t_final, quiet, Style::default(), Box::new(std::io::stderr()))
    }

    /// Progress that never writes (for callers that run silently).
    pub fn hidden() -> Self {
        Self::new("", 0.0, true)
    }

    /// Progress written to `out` in `style` (for tests and other sinks).
    pub fn with(
        label: impl Into<String>,
        t_final: f64,
        quiet: bool,
        style: Style,
        out: Box<dyn Write + Send>,
    ) -> Self {
        Self::started_at(label, t_final, quiet, style, out, Instant::now())
    }

    fn started_at(
        label: impl Into<String>,
        t_final: f64,
        quiet: bool,
        style: Style,
        out: Box<dyn Write + Send>,
        start: Instant,
    ) -> Self {
        Self {
            label: label.into(),
            t_final,
            style,
            quiet,
            out,
            start,
            last: None,
            first: None,
            step: 0,
            t: 0.0,
        }
    }

    /// Step `step` reached simulated time `t`.
    pub fn update(&mut self, step: u64, t: f64) {
        self.update_at(step, t, Instant::now());
    }

    fn update_at(&mut self, step: u64, t: f64, now: Instant) {
        if self.quiet {
            return;
        }
        self.first.get_or_insert((t, step));
        self.step = step;
        self.t = t;
        let elapsed = now.saturating_duration_since(self.start);
        if elapsed < self.style.show_after {
            return;
        }
        let every = if self.style.terminal { self.style.redraw_every } else { self.style.plain_every };
        if self.last.is_some_and(|l| now.saturating_duration_since(l) < every) {
            return;
        }
        self.last = Some(now);
        let line = self.line(elapsed);
        // Progress is a courtesy: a closed stderr must not stop the run.
        let _ = if self.style.terminal {
            write!(self.out, "\r{line}\x1b[K").and_then(|_| self.out.flush())
        } else {
            writeln!(self.out, "{line}")
        };
    }

    /// The run ended: erases the line on a terminal, or prints the last state as a plain line
    /// (only when something was shown).
    pub fn finish(self) {
        self.finish_at(Instant::now());
    }

    fn finish_at(mut self, now: Instant) {
        if self.last.is_none() {
            return;
        }
        let _ = if self.style.terminal {
            write!(self.out, "\r\x1b[K").and_then(|_| self.out.flush())
        } else {
            let line = self.line(now.saturating_duration_since(self.start));
            writeln!(self.out, "{line} (done)")
        };
    }

    /// `progress: LABEL: t = T / T_FINAL s (P %), R steps/s, eta E s`
    fn line(&self, elapsed: Duration) -> String {
        let wall = elapsed.as_secs_f64().max(1e-9);
        let (t0, s0) = self.first.unwrap_or((self.t, self.step));
        let steps_per_s = self.step.saturating_sub(s0) as f64 / wall;
        let pct = if self.t_final > 0.0 { (100.0 * self.t / self.t_final).clamp(0.0, 100.0) } else { 0.0 };
        let sim_rate = (self.t - t0) / wall;
        let eta = if sim_rate > 0.0 && self.t_final > self.t {
            format!("eta {}", seconds((self.t_final - self.t) / sim_rate))
        } else {
            "eta ?".to_string()
        };
        format!(
            "progress: {}: t = {:.3} / {} s ({pct:.0} %), {steps_per_s:.0} steps/s, {eta}",
            self.label, self.t, self.t_final
        )
    }
}

/// `3.7 s`, `12 min 5 s`.
fn seconds(s: f64) -> String {
    if s < 60.0 {
        format!("{s:.1} s")
    } else {
        let s = s.round() as u64;
        format!("{} min {} s", s / 60, s % 60)
    }
}

#[cfg(test)]
mod tests {
    use std::sync::{Arc, Mutex};

    use super::*;

    /// A writer whose bytes the test can read.
    #[derive(Clone, Default)]
    struct Buf(Arc<Mutex<Vec<u8>>>);

    impl Write for Buf {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl Buf {
        fn text(&self) -> String {
            String::from_utf8(self.0.lock().unwrap().clone()).unwrap()
        }
    }

    fn style(terminal: bool) -> Style {
        Style {
            show_after: Duration::from_secs(1),
            redraw_every: Duration::from_millis(100),
            plain_every: Duration::from_secs(2),
            terminal,
        }
    }

    /// What a run of `label` to `t_final` writes when it takes steps of 1 ms of simulated time
    /// in 1 ms of wall time each, up to `to_ms`, then finishes.
    fn record(label: &str, t_final: f64, quiet: bool, terminal: bool, to_ms: u64) -> String {
        let buf = Buf::default();
        let start = Instant::now();
        let mut p =
            Progress::started_at(label, t_final, quiet, style(terminal), Box::new(buf.clone()), start);
        for step in 0..=to_ms {
            p.update_at(step, step as f64 * 1e-3, start + Duration::from_millis(step));
        }
        p.finish_at(start + Duration::from_millis(to_ms));
        buf.text()
    }

    #[test]
    fn a_short_run_shows_nothing() {
        assert_eq!(record("x", 10.0, false, false, 999), "");
    }

    #[test]
    fn plain_lines_say_time_rate_and_eta() {
        let text = record("case · lagrange", 10.0, false, false, 5000);
        let lines: Vec<&str> = text.lines().collect();
        // At 1 s, 3 s and 5 s, then the last state.
        assert_eq!(lines.len(), 4, "{text}");
        assert_eq!(lines[0], "progress: case · lagrange: t = 1.000 / 10 s (10 %), 1000 steps/s, eta 9.0 s");
        assert!(lines[2].starts_with("progress: case · lagrange: t = 5.000 / 10 s (50 %)"), "{text}");
        assert!(lines[3].ends_with("eta 5.0 s (done)"), "{text}");
        assert!(!text.contains('\r'));
    }

    #[test]
    fn a_terminal_line_is_redrawn_and_erased() {
        let text = record("x", 2.0, false, true, 1500);
        assert_eq!(text.matches('\r').count(), 7, "6 redraws (1.0 … 1.5 s) and the erasure: {text:?}");
        assert!(text.ends_with("\r\x1b[K") && !text.contains('\n'), "{text:?}");
    }

    #[test]
    fn quiet_shows_nothing() {
        assert_eq!(record("x", 10.0, true, false, 5000), "");
    }
}
