//! Reading a stepped world: states (checked finite), joint forces, contacts.

use std::collections::HashMap;

use super::{build, World};
use crate::engine::rapier::prelude::*;
use crate::engine::{from_rapier, Real};

/// A contact at the end of a step: two bodies touching or interpenetrating.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// The time, s.
    pub time: f64,
    /// One body, by name (a robot's, `payload`, or an obstacle's).
    pub a: String,
    /// The other.
    pub b: String,
    /// How deep they interpenetrate, m (0 when they touch and the solver pushes them apart).
    pub depth: f64,
}

/// Which body each collider belongs to, by name.
#[derive(Debug, Default)]
pub(super) struct Names {
    by_collider: HashMap<ColliderHandle, String>,
}

impl Names {
    pub fn add_body(&mut self, sets: &build::Sets, body: RigidBodyHandle, name: &str) {
        for c in sets.bodies[body].colliders() {
            self.by_collider.insert(*c, name.to_string());
        }
    }

    fn of(&self, c: ColliderHandle) -> &str {
        self.by_collider.get(&c).map_or("?", String::as_str)
    }
}

fn finite(v: Vector) -> bool {
    v.x.is_finite() && v.y.is_finite()
}

impl World {
    /// Copies the robots' states out; `Err(name)` of the first body that is not finite.
    pub(super) fn read_states(&mut self) -> Result<(), String> {
        for (k, h) in self.robots.iter().enumerate() {
            let rb = &self.sets.bodies[*h];
            let (q, v) = (rb.translation(), rb.linvel());
            if !(finite(q) && finite(v)) {
                return Err(self.robot_specs[k].name.clone());
            }
            self.states[k] = super::BodyState { position: from_rapier(q), velocity: from_rapier(v) };
        }
        if let Some(c) = &self.carried {
            let rb = &self.sets.bodies[c.body];
            let angle: Real = rb.rotation().angle();
            if !(finite(rb.translation())
                && finite(rb.linvel())
                && angle.is_finite()
                && rb.angvel().is_finite())
            {
                return Err("payload".into());
            }
        }
        Ok(())
    }

    /// The first body rapier disabled in the last step for a non-finite state.
    pub(super) fn quarantined(&self) -> Option<String> {
        let q = self.pipeline.quarantine();
        let body = *q.bodies().first()?;
        let name =
            self.sets.bodies.get(body).and_then(|rb| rb.colliders().first()).map(|c| self.names.of(*c));
        Some(name.unwrap_or("a body").to_string())
    }

    /// Every collider pair whose contact points touch (a point at distance ≤ 0, or one the
    /// solver pushed), with the deepest penetration; sorted by the bodies' names.
    pub(super) fn read_contacts(&mut self) {
        self.contacts.clear();
        let time = self.time();
        for pair in self.narrow_phase.contact_pairs() {
            let PairContacts::Rigid(rc) = &pair.contacts else { continue };
            let mut touching = false;
            let mut depth: f64 = 0.0;
            for m in &rc.manifolds {
                for p in &m.points {
                    let dist = f64::from(p.dist);
                    if dist <= 0.0 || p.data.impulse > 0.0 {
                        touching = true;
                        depth = depth.max(-dist);
                    }
                }
            }
            if touching {
                let (a, b) = (self.names.of(pair.collider1), self.names.of(pair.collider2));
                let (a, b) = if a <= b { (a, b) } else { (b, a) };
                self.contacts.push(Contact { time, a: a.to_string(), b: b.to_string(), depth });
            }
        }
        self.contacts.sort_by(|x, y| (&x.a, &x.b).cmp(&(&y.a, &y.b)));
    }
}
