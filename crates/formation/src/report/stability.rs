//! Where an explicit Runge–Kutta method stops following an oscillation: its stability function
//! R(z) = 1 + z bᵀ (I − z A)⁻¹ 1 on the line Re z = −h k / (2 m) of a damped spring mode, and
//! the penalty springs' fastest mode.

use formation_core::integrate::Integrator;

/// A complex number, just enough for R(z).
#[derive(Debug, Clone, Copy, PartialEq)]
struct C(f64, f64);

impl C {
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn scale(self, s: f64) -> C {
        C(self.0 * s, self.1 * s)
    }
    fn abs(self) -> f64 {
        self.0.hypot(self.1)
    }
}

/// |R(z)| of an explicit tableau: one step of y' = λ y from y = 1, z = h λ.
pub fn amplification(integrator: Integrator, re: f64, im: f64) -> f64 {
    let tab = integrator.tableau();
    let s = tab.stages;
    let z = C(re, im);
    // Stage values Y_i = 1 + z Σ_j a_ij Y_j (explicit: j < i); y_1 = 1 + z Σ b_i Y_i.
    let mut y = vec![C(0.0, 0.0); s];
    for i in 0..s {
        let mut acc = C(0.0, 0.0);
        for (j, yj) in y.iter().enumerate().take(i) {
            acc = acc.add(yj.scale(tab.a[i * s + j]));
        }
        y[i] = C(1.0, 0.0).add(z.mul(acc));
    }
    let mut acc = C(0.0, 0.0);
    for (i, yi) in y.iter().enumerate() {
        acc = acc.add(yi.scale(tab.b[i]));
    }
    C(1.0, 0.0).add(z.mul(acc)).abs()
}

/// The largest h ω (in steps of 0.001) up to which a mode y' = (−δ ± i ω) y with h δ = `h_delta`
/// is not amplified by one step: |R(−h δ + i h ω)| ≤ 1 (+ 1e-12 for rounding) for every
/// smaller h ω.
pub fn oscillation_limit(integrator: Integrator, h_delta: f64) -> f64 {
    let mut w = 0.0;
    while w < 10.0 {
        let next = w + 1e-3;
        if amplification(integrator, -h_delta, next) > 1.0 + 1e-12 {
            return w;
        }
        w = next;
    }
    w
}

/// The fastest mode of penalty springs K_s on an equilateral triangle of side `c` with robots
/// of mass `m`: the breathing mode, ω² = 12 c² K_s / m (the largest eigenvalue of K_s Jᵀ J / m
/// for C = ‖qᵢ − qⱼ‖² − c²).
pub fn breathing_omega(k_s: f64, c: f64, m: f64) -> f64 {
    (12.0 * c * c * k_s / m).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_and_rk4_limits() {
        // Forward Euler amplifies every undamped oscillation; RK4 is stable up to 2√2.
        assert_eq!(oscillation_limit(Integrator::Euler, 0.0), 0.0);
        let rk4 = oscillation_limit(Integrator::Rk4, 0.0);
        assert!((rk4 - 8f64.sqrt()).abs() < 2e-3, "{rk4}");
        assert!((amplification(Integrator::Euler, -1.0, 0.0)).abs() < 1e-15);
    }
}
