//! Fixed-step explicit Runge–Kutta integrators from one Butcher-tableau stepper (App. A.5).

mod stepper;
mod tableau;

pub use stepper::Stepper;
pub use tableau::{Integrator, Tableau};
