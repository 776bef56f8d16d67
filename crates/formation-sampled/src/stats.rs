//! What the sampled and real-time clocks measure: per robot its control deadlines and loop
//! jitter, per link the messages lost and the age of the data used, kept in fixed-size
//! logarithmic histograms (no allocation per sample, percentiles to ±2 %, the maximum exact).

use serde::{Deserialize, Serialize};

use formation_link::comm::{Percentiles, RobotComm};

/// Bins per decade of [`LogHistogram`].
const PER_DECADE: usize = 64;
/// Smallest value resolved (s): anything below counts as 0.
const LOW: f64 = 1e-7;
/// Decades covered above `LOW`.
const DECADES: usize = 10;

/// A histogram of non-negative values on a logarithmic scale from 10⁻⁷ to 10³.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogHistogram {
    counts: Vec<u32>,
    /// Values below 10⁻⁷ (zero included).
    under: u64,
    /// Values of 10³ and above.
    over: u64,
    n: u64,
    max: f64,
}

impl Default for LogHistogram {
    fn default() -> Self {
        Self { counts: vec![0; PER_DECADE * DECADES], under: 0, over: 0, n: 0, max: 0.0 }
    }
}

impl LogHistogram {
    /// Adds one value (negative and NaN values count as 0).
    pub fn record(&mut self, v: f64) {
        self.n += 1;
        if v.is_nan() || v < LOW {
            self.under += 1;
            return;
        }
        self.max = self.max.max(v);
        let bin = ((v / LOW).log10() * PER_DECADE as f64) as usize;
        match self.counts.get_mut(bin) {
            Some(c) => *c = c.saturating_add(1),
            None => self.over += 1,
        }
    }

    /// Values recorded.
    pub fn len(&self) -> u64 {
        self.n
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The `q`-quantile (0 ≤ q ≤ 1): the geometric centre of its bin, 0 below 10⁻⁷, the maximum
    /// at the top; 0 when empty.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.n == 0 {
            return 0.0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.n as f64).ceil() as u64).max(1);
        let mut seen = self.under;
        if seen >= rank {
            return 0.0;
        }
        for (b, &c) in self.counts.iter().enumerate() {
            seen += u64::from(c);
            if seen >= rank {
                let centre = LOW * 10f64.powf((b as f64 + 0.5) / PER_DECADE as f64);
                return centre.min(self.max);
            }
        }
        self.max
    }

    /// p50, p99 and the maximum.
    pub fn percentiles(&self) -> Percentiles {
        Percentiles { p50: self.quantile(0.5), p99: self.quantile(0.99), max: self.max }
    }

    /// Adds every value of `other`.
    pub fn merge(&mut self, other: &LogHistogram) {
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a = a.saturating_add(*b);
        }
        self.under += other.under;
        self.over += other.over;
        self.n += other.n;
        self.max = self.max.max(other.max);
    }
}

/// One receiver's counts of one link.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LinkStats {
    /// Messages that reached the receiver's model (sent, in the single-process model).
    pub received: u64,
    /// Lost by the model's random loss.
    pub lost: u64,
    /// Lost in a scheduled outage.
    pub outage: u64,
    /// Lost by the transport (a receive buffer overwritten: sequence numbers skipped).
    pub overwritten: u64,
    /// Delivered after a newer one (reordered by jitter) and dropped.
    pub late: u64,
    /// Age of the data held at each of the receiver's instants, s.
    pub age: LogHistogram,
}

/// One process's control loop.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LoopStats {
    /// Instants run.
    pub ticks: u64,
    /// Instants missed: run after the next instant was due (or skipped altogether).
    pub misses: u64,
    /// How late each instant ran (wake-up minus deadline), s.
    pub jitter: LogHistogram,
    /// Time spent in the safe action (stale data), s.
    pub stale_s: f64,
    /// Times the process entered the safe action.
    pub stale_episodes: u32,
    /// Real time: this robot's trajectory records lost on the way to the coordinator (a
    /// receive buffer overwritten: sequence numbers skipped).
    pub records_skipped: u64,
}

impl LoopStats {
    /// The summary entry of robot `name`.
    pub fn summary(&self, name: &str, period: f64, phase: f64) -> RobotComm {
        RobotComm {
            name: name.to_string(),
            period_s: period,
            phase_s: phase,
            ticks: self.ticks,
            deadline_misses: self.misses,
            jitter_s: self.jitter.percentiles(),
            stale_s: self.stale_s,
            stale_episodes: self.stale_episodes,
            records_skipped: self.records_skipped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_within_the_bin_resolution() {
        let mut h = LogHistogram::default();
        for k in 1..=1000 {
            h.record(k as f64 * 1e-4);
        }
        let p = h.percentiles();
        assert!((p.p50 / 0.05 - 1.0).abs() < 0.02, "p50 {}", p.p50);
        assert!((p.p99 / 0.099 - 1.0).abs() < 0.02, "p99 {}", p.p99);
        assert_eq!(p.max, 0.1);
        let mut z = LogHistogram::default();
        z.record(0.0);
        z.record(0.0);
        z.record(1.0);
        assert_eq!(z.quantile(0.5), 0.0);
        assert_eq!(z.percentiles().max, 1.0);
        let mut m = LogHistogram::default();
        m.merge(&h);
        m.merge(&z);
        assert_eq!(m.len(), 1003);
        assert!(LogHistogram::default().is_empty());
    }
}
