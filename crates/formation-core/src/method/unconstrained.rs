//! Groups without formation (5.14)–(5.16): every robot follows the field on its own.

use super::{Downlink, Method, MethodError, MethodKind, RobotInit, RobotKinematics, Split, Uplink};
use crate::problem::Problem;
use crate::robot::{RobotModel, MAX_STATE_LEN};
use crate::time::Instant;
use crate::Vec2;

/// No constraints: each robot integrates its own model under its own command.
#[derive(Debug, Clone)]
pub struct Unconstrained {
    offsets: Vec<usize>,
}

impl Unconstrained {
    /// Lays out the state of `p`'s robots.
    pub fn new(p: &Problem) -> Result<Self, MethodError> {
        if !p.formation.is_empty() {
            return Err(MethodError::Unsupported {
                method: "free",
                reason: format!(
                    "the problem has {} formation constraints; choose lagrange, penalty or projection",
                    p.formation.len()
                ),
            });
        }
        let mut offsets = Vec::with_capacity(p.n() + 1);
        let mut o = 0;
        for r in &p.robots {
            offsets.push(o);
            o += r.model.state_len();
        }
        offsets.push(o);
        Ok(Self { offsets })
    }
}

impl Method for Unconstrained {
    fn kind(&self) -> MethodKind {
        MethodKind::Free
    }

    fn state_len(&self) -> usize {
        *self.offsets.last().unwrap_or(&0)
    }

    fn slice(&self, robot: usize) -> std::ops::Range<usize> {
        self.offsets[robot]..self.offsets[robot + 1]
    }

    fn init_state(
        &mut self,
        p: &Problem,
        _at: Instant,
        init: &[RobotInit],
        x: &mut [f64],
    ) -> Result<(), MethodError> {
        for (r, robot) in p.robots.iter().enumerate() {
            let s = &mut x[self.slice(r)];
            let i = init[r];
            s[0] = i.position.x;
            s[1] = i.position.y;
            match robot.model {
                RobotModel::PointKinematic => {}
                RobotModel::PointDynamic => {
                    s[2] = i.velocity.x;
                    s[3] = i.velocity.y;
                }
                RobotModel::UnicycleKinematic { .. } => s[2] = i.heading,
                RobotModel::OffsetUnicycle(_) => {
                    s[2] = i.velocity.x;
                    s[3] = i.velocity.y;
                    s[4] = i.heading;
                }
            }
        }
        Ok(())
    }

    fn rhs(&mut self, p: &Problem, at: Instant, x: &[f64], dx: &mut [f64]) -> Result<(), MethodError> {
        for (r, robot) in p.robots.iter().enumerate() {
            let range = self.slice(r);
            let s = &x[range.clone()];
            let u =
                super::finite(p.command(robot.model.position(s), robot.model.velocity(s), at), "command", r)?;
            robot.model.rate(robot, s, u, &mut dx[range]);
        }
        Ok(())
    }

    /// Positions, velocities (the state's for the dynamic models, the rate of the position for
    /// the kinematic ones) and headings.
    fn kinematics(
        &mut self,
        p: &Problem,
        at: Instant,
        x: &[f64],
        out: &mut [RobotKinematics],
    ) -> Result<(), MethodError> {
        let mut rate = [0.0; MAX_STATE_LEN];
        for (r, robot) in p.robots.iter().enumerate() {
            let s = &x[self.slice(r)];
            let q = robot.model.position(s);
            let velocity = if robot.model.is_dynamic() {
                robot.model.velocity(s)
            } else {
                robot.model.rate(robot, s, p.command(q, Vec2::zeros(), at), &mut rate);
                Vec2::new(rate[0], rate[1])
            };
            out[r] = RobotKinematics { position: q, velocity, heading: robot.model.heading(s) };
        }
        Ok(())
    }

    fn last_rcond(&self) -> Option<f64> {
        None
    }
}

impl Split for Unconstrained {
    fn has_coordinator(&self) -> bool {
        false
    }

    fn uplink(
        &self,
        _p: &Problem,
        _robot: usize,
        _at: Instant,
        local: &[f64],
    ) -> Result<Uplink, MethodError> {
        Ok(Uplink { q: [local[0], local[1]], ..Uplink::default() })
    }

    fn coordinate(
        &mut self,
        _p: &Problem,
        _at: Instant,
        _up: &[Uplink],
        _down: &mut [Downlink],
    ) -> Result<(), MethodError> {
        Ok(())
    }

    fn local_rate(
        &self,
        p: &Problem,
        robot: usize,
        at: Instant,
        local: &[f64],
        _up: &[Uplink],
        _down: &Downlink,
        rate: &mut [f64],
    ) -> Result<(), MethodError> {
        let model = &p.robots[robot].model;
        let u = super::finite(p.command(model.position(local), model.velocity(local), at), "command", robot)?;
        model.rate(&p.robots[robot], local, u, rate);
        Ok(())
    }
}
