//! The step grid of a run: whole steps of `dt` from `t0`, the last one possibly shorter, with
//! every schedule kink inside the span made a step boundary (THESIS_NOTES item 14).
//!
//! Pure and deterministic, so that every process of a multi-process run walks the same times.

/// Step boundaries of `[t0, t_final]`.
#[derive(Debug, Clone)]
pub struct TimeGrid {
    t0: f64,
    dt: f64,
    t_final: f64,
    kinks: Vec<f64>,
    /// Current time.
    t: f64,
    /// Index of the next whole step (its end is `t0 + (k + 1) dt`).
    k: usize,
}

impl TimeGrid {
    /// A grid over `[t0, t_final]` with step `dt` and the given kinks (any order).
    pub fn new(t0: f64, dt: f64, t_final: f64, kinks: &[f64]) -> Self {
        let mut kinks: Vec<f64> = kinks.iter().copied().filter(|k| *k > t0 && *k < t_final).collect();
        kinks.sort_by(f64::total_cmp);
        Self { t0, dt, t_final, kinks, t: t0, k: 0 }
    }

    fn tol(&self) -> f64 {
        1e-9 * self.dt
    }

    fn on_grid(&self, s: f64) -> bool {
        let r = (s - self.t0) / self.dt;
        (r - r.round()).abs() * self.dt <= self.tol()
    }

    /// Number of whole steps, the last one possibly shorter.
    pub fn whole_steps(&self) -> usize {
        (((self.t_final - self.t0) / self.dt) - 1e-9).ceil().max(0.0) as usize
    }

    /// Steps including the extra boundaries at kinks that are not grid times.
    pub fn planned_steps(&self) -> usize {
        self.whole_steps() + self.kinks.iter().filter(|&&k| !self.on_grid(k)).count()
    }

    /// Current time.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The next step as `(start, end)`, advancing the grid; `None` once `t_final` is reached.
    pub fn next_step(&mut self) -> Option<(f64, f64)> {
        let tol = self.tol();
        if self.t >= self.t_final - tol {
            return None;
        }
        let grid = (self.t0 + (self.k + 1) as f64 * self.dt).min(self.t_final);
        let mut end = grid;
        let mut whole = true;
        for &kink in &self.kinks {
            if kink > self.t + tol && kink <= end + tol {
                if (kink - grid).abs() <= tol {
                    end = kink;
                } else if kink < end {
                    end = kink;
                    whole = false;
                }
            }
        }
        let start = self.t;
        self.t = end;
        if whole {
            self.k += 1;
        }
        Some((start, end))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinks_become_boundaries_and_grid_kinks_are_snapped() {
        let mut g = TimeGrid::new(0.0, 0.3, 1.0, &[0.45, 0.6]);
        let steps: Vec<(f64, f64)> = std::iter::from_fn(|| g.next_step()).collect();
        let ends: Vec<f64> = steps.iter().map(|s| s.1).collect();
        assert_eq!(ends, vec![0.3, 0.45, 0.6, 0.8999999999999999, 1.0]);
        assert_eq!(TimeGrid::new(0.0, 0.3, 1.0, &[0.45, 0.6]).planned_steps(), 5);
        // Consecutive steps share their boundary exactly.
        for w in steps.windows(2) {
            assert_eq!(w[0].1, w[1].0);
        }
    }

    #[test]
    fn a_kink_at_a_grid_time_adds_no_step() {
        let mut g = TimeGrid::new(0.0, 0.001, 10.0, &[4.0]);
        let mut n = 0;
        let mut saw = false;
        while let Some((a, b)) = g.next_step() {
            n += 1;
            saw |= b == 4.0 || a == 4.0;
        }
        assert_eq!(n, 10_000);
        assert!(saw, "the kink is hit exactly");
    }
}
