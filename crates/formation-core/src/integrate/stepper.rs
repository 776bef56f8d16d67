//! One explicit Runge–Kutta step from any [`Tableau`], with reusable stage storage.

use super::tableau::{Integrator, Tableau};
use crate::time::Instant;

/// Fixed-step explicit Runge–Kutta stepper. Holds only stage storage, sized once.
#[derive(Debug, Clone)]
pub struct Stepper {
    tableau: &'static Tableau,
    k: Vec<f64>,
    stage: Vec<f64>,
}

impl Stepper {
    /// A stepper for states of length `len`.
    pub fn new(integrator: Integrator, len: usize) -> Self {
        let tableau = integrator.tableau();
        Self { tableau, k: vec![0.0; tableau.stages * len], stage: vec![0.0; len] }
    }

    /// The tableau in use.
    pub fn tableau(&self) -> &'static Tableau {
        self.tableau
    }

    /// Advances `y` from `t` to `t + h`. `f(at, y_stage, k)` writes the derivative at stage
    /// state `y_stage` into `k`; every stage gets `at.step_start = t`.
    ///
    /// The arithmetic is element-wise, so stepping a sub-slice of a state (one robot's slice,
    /// with `f` supplying that slice's derivatives) gives bit-for-bit the values of stepping the
    /// whole state: the multi-process runtime relies on this.
    pub fn step<E>(
        &mut self,
        t: f64,
        h: f64,
        y: &mut [f64],
        mut f: impl FnMut(Instant, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        let tab = self.tableau;
        let (s, n) = (tab.stages, y.len());
        debug_assert_eq!(self.stage.len(), n);
        for i in 0..s {
            // stage = y + h Σ_j a_ij k_j, the sum accumulated in j order, element by element.
            let (done, rest) = self.k.split_at_mut(i * n);
            self.stage.fill(0.0);
            for (j, kj) in done.chunks_exact(n).enumerate() {
                let a = tab.a[i * s + j];
                if a != 0.0 {
                    for (acc, kv) in self.stage.iter_mut().zip(kj) {
                        *acc += a * kv;
                    }
                }
            }
            for (st, yv) in self.stage.iter_mut().zip(y.iter()) {
                *st = yv + h * *st;
            }
            let at = Instant { t: t + tab.c[i] * h, step_start: t };
            f(at, &self.stage, &mut rest[..n])?;
        }
        self.stage.fill(0.0);
        for (j, kj) in self.k.chunks_exact(n).enumerate() {
            let b = tab.b[j];
            if b != 0.0 {
                for (acc, kv) in self.stage.iter_mut().zip(kj) {
                    *acc += b * kv;
                }
            }
        }
        for (yv, acc) in y.iter_mut().zip(&self.stage) {
            *yv += h * acc;
        }
        Ok(())
    }
}
