//! The split form of a method run in one process.

use super::{Downlink, Method, MethodError, MethodKind, Repicks, RobotInit, RobotKinematics, Split, Uplink};
use crate::problem::Problem;
use crate::time::Instant;

/// Runs a method's split form in one process: every robot's uplink, the coordinator, every
/// robot's local rate — exactly the computation the multi-process runtime distributes.
#[derive(Debug, Clone)]
pub struct Composed<M> {
    inner: M,
    up: Vec<Uplink>,
    down: Vec<Downlink>,
}

/// [`Composed`] over a boxed split method (when the method is chosen at run time).
pub type SplitBox = Composed<Box<dyn Split>>;

impl<M: Split + ?Sized> Split for Box<M> {
    fn has_coordinator(&self) -> bool {
        (**self).has_coordinator()
    }
    fn uplink(&self, p: &Problem, robot: usize, at: Instant, local: &[f64]) -> Result<Uplink, MethodError> {
        (**self).uplink(p, robot, at, local)
    }
    fn coordinate(
        &mut self,
        p: &Problem,
        at: Instant,
        up: &[Uplink],
        down: &mut [Downlink],
    ) -> Result<(), MethodError> {
        (**self).coordinate(p, at, up, down)
    }
    fn local_rate(
        &self,
        p: &Problem,
        robot: usize,
        at: Instant,
        local: &[f64],
        up: &[Uplink],
        down: &Downlink,
        rate: &mut [f64],
    ) -> Result<(), MethodError> {
        (**self).local_rate(p, robot, at, local, up, down, rate)
    }
}

impl<M: Method + ?Sized> Method for Box<M> {
    fn kind(&self) -> MethodKind {
        (**self).kind()
    }
    fn state_len(&self) -> usize {
        (**self).state_len()
    }
    fn slice(&self, robot: usize) -> std::ops::Range<usize> {
        (**self).slice(robot)
    }
    fn init_state(
        &mut self,
        p: &Problem,
        at: Instant,
        init: &[RobotInit],
        x: &mut [f64],
    ) -> Result<(), MethodError> {
        (**self).init_state(p, at, init, x)
    }
    fn rhs(&mut self, p: &Problem, at: Instant, x: &[f64], dx: &mut [f64]) -> Result<(), MethodError> {
        (**self).rhs(p, at, x, dx)
    }
    fn kinematics(
        &mut self,
        p: &Problem,
        at: Instant,
        x: &[f64],
        out: &mut [RobotKinematics],
    ) -> Result<(), MethodError> {
        (**self).kinematics(p, at, x, out)
    }
    fn last_rcond(&self) -> Option<f64> {
        (**self).last_rcond()
    }
    fn repicks(&self) -> Option<&Repicks> {
        (**self).repicks()
    }
}

impl<M: Split> Composed<M> {
    /// Wraps `inner` for a problem of `n` robots.
    pub fn new(inner: M, n: usize) -> Self {
        Self { inner, up: vec![Uplink::default(); n], down: vec![Downlink::default(); n] }
    }

    /// The wrapped method.
    pub fn inner(&self) -> &M {
        &self.inner
    }
}

impl<M: Split> Method for Composed<M> {
    fn kind(&self) -> MethodKind {
        self.inner.kind()
    }

    fn state_len(&self) -> usize {
        self.inner.state_len()
    }

    fn slice(&self, robot: usize) -> std::ops::Range<usize> {
        self.inner.slice(robot)
    }

    fn init_state(
        &mut self,
        p: &Problem,
        at: Instant,
        init: &[RobotInit],
        x: &mut [f64],
    ) -> Result<(), MethodError> {
        self.inner.init_state(p, at, init, x)
    }

    fn rhs(&mut self, p: &Problem, at: Instant, x: &[f64], dx: &mut [f64]) -> Result<(), MethodError> {
        let n = self.up.len();
        for r in 0..n {
            self.up[r] = self.inner.uplink(p, r, at, &x[self.inner.slice(r)])?;
        }
        self.inner.coordinate(p, at, &self.up, &mut self.down)?;
        for r in 0..n {
            let range = self.inner.slice(r);
            self.inner.local_rate(p, r, at, &x[range.clone()], &self.up, &self.down[r], &mut dx[range])?;
        }
        Ok(())
    }

    fn kinematics(
        &mut self,
        p: &Problem,
        at: Instant,
        x: &[f64],
        out: &mut [RobotKinematics],
    ) -> Result<(), MethodError> {
        self.inner.kinematics(p, at, x, out)
    }

    fn last_rcond(&self) -> Option<f64> {
        self.inner.last_rcond()
    }

    fn repicks(&self) -> Option<&Repicks> {
        self.inner.repicks()
    }
}
