//! Butcher tableaus of the fixed-step explicit Runge–Kutta methods (MATLAB's ode1…ode5).

use serde::{Deserialize, Serialize};

/// An explicit Runge–Kutta method: `a` strictly lower triangular (row-major, `stages²`),
/// weights `b`, nodes `c`.
#[derive(Debug)]
pub struct Tableau {
    /// Name.
    pub name: &'static str,
    /// Order of accuracy.
    pub order: u32,
    /// Number of stages.
    pub stages: usize,
    /// Coefficients `a_ij`, row-major.
    pub a: &'static [f64],
    /// Weights.
    pub b: &'static [f64],
    /// Nodes.
    pub c: &'static [f64],
}

/// The integrators offered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Forward Euler (ode1), order 1.
    Euler,
    /// Heun (ode2), order 2.
    Heun,
    /// Bogacki–Shampine (ode3), order 3.
    Rk3,
    /// Classical Runge–Kutta (ode4), order 4.
    Rk4,
    /// Dormand–Prince (ode5), order 5, six stages.
    Dp5,
}

impl Integrator {
    /// All integrators, lowest order first.
    pub const ALL: [Integrator; 5] =
        [Integrator::Euler, Integrator::Heun, Integrator::Rk3, Integrator::Rk4, Integrator::Dp5];

    /// The tableau.
    pub fn tableau(self) -> &'static Tableau {
        match self {
            Integrator::Euler => &EULER,
            Integrator::Heun => &HEUN,
            Integrator::Rk3 => &BS3,
            Integrator::Rk4 => &RK4,
            Integrator::Dp5 => &DP5,
        }
    }

    /// Lower-case name, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Euler => "euler",
            Integrator::Heun => "heun",
            Integrator::Rk3 => "rk3",
            Integrator::Rk4 => "rk4",
            Integrator::Dp5 => "dp5",
        }
    }
}

static EULER: Tableau = Tableau { name: "euler", order: 1, stages: 1, a: &[0.0], b: &[1.0], c: &[0.0] };

static HEUN: Tableau =
    Tableau { name: "heun", order: 2, stages: 2, a: &[0.0, 0.0, 1.0, 0.0], b: &[0.5, 0.5], c: &[0.0, 1.0] };

static BS3: Tableau = Tableau {
    name: "rk3",
    order: 3,
    stages: 3,
    a: &[0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.75, 0.0],
    b: &[2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0],
    c: &[0.0, 0.5, 0.75],
};

static RK4: Tableau = Tableau {
    name: "rk4",
    order: 4,
    stages: 4,
    a: &[0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
    b: &[1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
    c: &[0.0, 0.5, 0.5, 1.0],
};

#[rustfmt::skip]
static DP5: Tableau = Tableau {
    name: "dp5",
    order: 5,
    stages: 6,
    a: &[
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0,
        44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0,
        19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0,
        9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0,
    ],
    b: &[35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
    c: &[0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0],
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tableaus_are_consistent() {
        for i in Integrator::ALL {
            let t = i.tableau();
            assert_eq!(t.a.len(), t.stages * t.stages);
            let sb: f64 = t.b.iter().sum();
            assert!((sb - 1.0).abs() < 1e-14, "{}: Σb = {sb}", t.name);
            for s in 0..t.stages {
                let row: f64 = t.a[s * t.stages..(s + 1) * t.stages].iter().sum();
                assert!((row - t.c[s]).abs() < 1e-14, "{}: row {s}", t.name);
                for j in s..t.stages {
                    assert_eq!(t.a[s * t.stages + j], 0.0);
                }
            }
        }
    }
}
