//! Each integrator's observed order of accuracy on an ODE with a known solution is within 0.3
//! of its nominal order.

use formation_core::integrate::{Integrator, Stepper};

/// y' = A y with A = [[0, 1], [−1, −0.2]] (a damped oscillator) plus forcing sin(t) on y₁:
/// y(t) known in closed form is awkward, so we use y' = [y₁, −y₀] + t-dependence via
/// y₀ = sin(t) + t², which gives the non-autonomous system y' = f(t, y) below with exact
/// solution y(t) = [sin t + t², cos t + 2t].
fn f(t: f64, y: &[f64], dy: &mut [f64]) {
    // y0' = y1 ; y1' = −(y0 − t²) + 2  (since (sin t + t²)'' = −sin t + 2)
    dy[0] = y[1];
    dy[1] = -(y[0] - t * t) + 2.0;
}

fn exact(t: f64) -> [f64; 2] {
    [t.sin() + t * t, t.cos() + 2.0 * t]
}

fn error(integrator: Integrator, steps: usize, t_end: f64) -> f64 {
    let h = t_end / steps as f64;
    let mut y = exact(0.0).to_vec();
    let mut s = Stepper::new(integrator, 2);
    for k in 0..steps {
        let t = k as f64 * h;
        s.step(t, h, &mut y, |at, y, dy| -> Result<(), ()> {
            f(at.t, y, dy);
            Ok(())
        })
        .unwrap();
    }
    let e = exact(t_end);
    ((y[0] - e[0]).powi(2) + (y[1] - e[1]).powi(2)).sqrt()
}

#[test]
fn observed_orders_match_nominal_orders() {
    for integrator in Integrator::ALL {
        let nominal = integrator.tableau().order as f64;
        // Coarse enough that round-off stays far below the truncation error.
        let (n1, n2) = (20, 40);
        let (e1, e2) = (error(integrator, n1, 2.0), error(integrator, n2, 2.0));
        let observed = (e1 / e2).log2();
        println!(
            "{:>6}: errors {e1:.3e} → {e2:.3e}, observed order {observed:.3} (nominal {nominal})",
            integrator.name()
        );
        assert!(
            (observed - nominal).abs() <= 0.3,
            "{}: observed order {observed}, nominal {nominal}",
            integrator.name()
        );
    }
}
