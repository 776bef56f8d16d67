//! One robot as the sampled model and the real-time agent both run it: its plant, its
//! controller and its injected fault, and what it does at one of its instants. The sampled
//! driver calls [`RobotLoop::instant`] at virtual instants, the real-time agent at the instants
//! CLOCK_MONOTONIC wakes it for; nothing else differs.

use formation_core::method::{MethodError, MethodKind, Split, Uplink};
use formation_core::problem::Problem;
use formation_core::Vec2;
use formation_scenario::comm::Comm;
use formation_scenario::Scenario;

use super::control::{Controller, Event, Plant, Start};

/// What a robot did at an instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tick {
    /// It computed and holds a new force; the uplink to send, if anyone reads it.
    Ran(Option<Uplink>),
    /// It died at this instant (fault injected): no force from now on, nothing sent.
    Died,
    /// It is dead.
    Dead,
}

/// One robot's plant, controller and fault.
#[derive(Debug, Clone)]
pub struct RobotLoop {
    /// Its plant.
    pub plant: Plant,
    /// Its controller.
    pub ctrl: Controller,
    dies_at: Option<f64>,
    died: bool,
}

impl RobotLoop {
    /// Robot `r` of `sc` under `kind`, timed and networked per `comm`, from `start`.
    pub fn new(sc: &Scenario, kind: MethodKind, comm: &Comm, r: usize, start: &Start) -> Self {
        let plant = Plant::new(
            sc.problem.robots[r].clone(),
            sc.sim.integrator,
            &start.x0[start.slices[r].clone()],
            start.t0,
            sc.sim.dt,
        );
        Self { plant, ctrl: Controller::new(sc, kind, comm, r, start), dies_at: comm.dies_at[r], died: false }
    }

    /// Whether it has died.
    pub fn died(&self) -> bool {
        self.died
    }

    /// Its controller's instant `t` (the plant already integrated to `t`): the injected fault,
    /// then the controller's command from the data it holds, held by the plant.
    pub fn instant(
        &mut self,
        p: &Problem,
        method: &dyn Split,
        t: f64,
        events: &mut Vec<Event>,
    ) -> Result<Tick, MethodError> {
        if self.died {
            return Ok(Tick::Dead);
        }
        if self.dies_at.is_some_and(|d| t >= d) {
            self.died = true;
            self.plant.set_force(Vec2::zeros());
            events.push(Event {
                t,
                what: "dies (fault injected): sends nothing more, applies no force".into(),
            });
            return Ok(Tick::Died);
        }
        let cmd = self.ctrl.tick(p, method, t, self.plant.state(), events)?;
        self.plant.set_force(cmd.force);
        Ok(Tick::Ran(cmd.up))
    }
}
