//! Building the rapier sets from a [`WorldSpec`]: bodies, colliders with their collision
//! groups, and the grips.

use formation_core::time::Instant;
use formation_core::Vec2;
use formation_scenario::payload::{Attachment, Joint, Payload};

use crate::engine::rapier::prelude::*;
use crate::engine::{real, to_rapier, Real};
use crate::spec::{ContactResponse, JointModel, ObstacleShape, ObstacleSpec, RobotSpec, BOUNDARY_SEGMENTS};
use crate::PhysicsError;

/// Robots collide with robots and obstacles.
const ROBOTS: Group = Group::GROUP_1;
/// The payload collides with obstacles only: never with the robots that hold it.
const PAYLOAD: Group = Group::GROUP_2;
/// Obstacles collide with robots and the payload.
const OBSTACLES: Group = Group::GROUP_3;

fn groups(member: Group, filter: Group) -> InteractionGroups {
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}

/// The sets a world steps.
pub(super) struct Sets {
    pub bodies: RigidBodySet,
    pub colliders: ColliderSet,
    pub impulse_joints: ImpulseJointSet,
    pub multibody_joints: MultibodyJointSet,
}

impl Sets {
    pub fn new() -> Self {
        Self {
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
        }
    }
}

fn check(field: String, ok: bool, problem: &str) -> Result<(), PhysicsError> {
    if ok {
        Ok(())
    } else {
        Err(PhysicsError::Spec { field, problem: problem.into() })
    }
}

fn finite(v: Vec2) -> bool {
    v.x.is_finite() && v.y.is_finite()
}

/// A robot: a dynamic ball of mass m whose rotation is free (with the inertia of a uniform
/// disc of its radius, m r² / 2, so that a weld can turn it), never asleep, no rapier damping.
pub(super) fn robot(sets: &mut Sets, k: usize, r: &RobotSpec) -> Result<RigidBodyHandle, PhysicsError> {
    let f = |what: &str| format!("robots[{k}].{what}");
    check(f("mass"), r.mass.is_finite() && r.mass > 0.0, "must be a positive finite number")?;
    check(f("damping"), r.damping.is_finite() && r.damping >= 0.0, "must be a finite number ≥ 0")?;
    check(f("radius"), r.radius.is_finite() && r.radius > 0.0, "must be a positive finite number")?;
    check(f("position"), finite(r.position), "must be finite")?;
    check(f("velocity"), finite(r.velocity), "must be finite")?;
    let inertia = r.mass * r.radius * r.radius / 2.0;
    let body = RigidBodyBuilder::dynamic()
        .translation(to_rapier(r.position))
        .linvel(to_rapier(r.velocity))
        .additional_mass_properties(MassProperties::new(Vector::ZERO, real(r.mass), real(inertia)))
        .can_sleep(false)
        .build();
    let h = sets.bodies.insert(body);
    let c = ColliderBuilder::ball(real(r.radius))
        .density(0.0)
        .collision_groups(groups(ROBOTS, ROBOTS | OBSTACLES))
        .build();
    sets.colliders.insert_with_parent(c, h, &mut sets.bodies);
    Ok(h)
}

/// The payload: a dynamic convex plate with the given mass, inertia and centre of mass, its
/// frame at `position`, turned by `heading`.
pub(super) fn payload(sets: &mut Sets, p: &Payload) -> Result<RigidBodyHandle, PhysicsError> {
    check("payload.mass".into(), p.mass.is_finite() && p.mass > 0.0, "must be a positive finite number")?;
    check(
        "payload.inertia".into(),
        p.inertia.is_finite() && p.inertia > 0.0,
        "must be a positive finite number",
    )?;
    check("payload.position".into(), finite(p.position) && p.heading.is_finite(), "must be finite")?;
    let body = RigidBodyBuilder::dynamic()
        .translation(to_rapier(p.position))
        .rotation(real(p.heading))
        .additional_mass_properties(MassProperties::new(
            to_rapier(p.center_of_mass),
            real(p.mass),
            real(p.inertia),
        ))
        .can_sleep(false)
        .build();
    let h = sets.bodies.insert(body);
    let outline: Vec<Vector> = p.outline.iter().map(|&q| to_rapier(q)).collect();
    let c = ColliderBuilder::convex_polyline(outline).ok_or_else(|| PhysicsError::Spec {
        field: "payload.outline".into(),
        problem: "is not a convex polygon with area".into(),
    })?;
    let c = c.density(0.0).collision_groups(groups(PAYLOAD, OBSTACLES)).build();
    sets.colliders.insert_with_parent(c, h, &mut sets.bodies);
    Ok(h)
}

/// One grip: pin = revolute, weld = fixed, each rigid or (with a [`Grip`]) a force-based
/// spring-damper on the translation (rapier's position motors, `MotorModel::ForceBased`, so
/// the stiffness is in N/m whatever the masses).
///
/// [`Grip`]: formation_scenario::payload::Grip
pub(super) fn grip(a: &Attachment, heading: f64) -> GenericJoint {
    let mut locked = match a.joint {
        Joint::Pin => JointAxesMask::LOCKED_REVOLUTE_AXES,
        Joint::Weld => JointAxesMask::LOCKED_FIXED_AXES,
    };
    if a.grip.is_some() {
        locked.remove(JointAxesMask::LIN_X | JointAxesMask::LIN_Y);
    }
    // The weld holds the robot at the angle it has at t = 0 (zero) against the payload's
    // `heading`: frame₁ = (point, −heading) on the payload, frame₂ = identity on the robot.
    let mut b = GenericJointBuilder::new(locked)
        .local_frame1(Pose::new(to_rapier(a.point), real(-heading)))
        .local_frame2(Pose::IDENTITY)
        .contacts_enabled(false);
    if let Some(g) = a.grip {
        for axis in [JointAxis::LinX, JointAxis::LinY] {
            b = b.motor_model(axis, MotorModel::ForceBased).motor_position(
                axis,
                0.0,
                real(g.stiffness),
                real(g.damping),
            );
        }
    }
    b.build()
}

/// Inserts every grip.
pub(super) fn grips(
    sets: &mut Sets,
    model: JointModel,
    payload: RigidBodyHandle,
    robots: &[RigidBodyHandle],
    p: &Payload,
) -> Result<(), PhysicsError> {
    for (k, a) in p.attachments.iter().enumerate() {
        let Some(&robot) = robots.get(a.robot) else {
            return Err(PhysicsError::Spec {
                field: format!("payload.attachments[{k}].robot"),
                problem: format!("robot {} does not exist", a.robot),
            });
        };
        let joint = grip(a, p.heading);
        match model {
            JointModel::Impulse => {
                sets.impulse_joints.insert(payload, robot, joint, true);
            }
            JointModel::Multibody => {
                let h = sets.multibody_joints.insert(payload, robot, joint, true).ok_or_else(|| {
                    PhysicsError::Spec {
                        field: format!("payload.attachments[{k}]"),
                        problem: "closes a loop, which a multibody cannot hold".into(),
                    }
                })?;
                // Rapier damps every free angular degree of freedom of a multibody by default
                // (0.1 N m s: the payload's rotation and each pin's angle), which spun a plate
                // 10 % slower than the rigid body it models. Nothing here is damped but what
                // the spec says.
                if let Some((mb, _)) = sets.multibody_joints.get_mut(h) {
                    mb.damping_mut().fill(0.0);
                }
            }
        }
    }
    Ok(())
}

/// An obstacle: a fixed body, or a position-based kinematic one when it moves.
pub(super) fn obstacle(
    sets: &mut Sets,
    k: usize,
    o: &ObstacleSpec,
    contacts: ContactResponse,
) -> Result<RigidBodyHandle, PhysicsError> {
    let start = o.motion.position(Instant::at(0.0));
    check(format!("obstacles[{k}]"), finite(start), "its motion must be finite")?;
    let builder = if o.motion.is_fixed() {
        RigidBodyBuilder::fixed()
    } else {
        RigidBodyBuilder::kinematic_position_based()
    };
    let h = sets.bodies.insert(builder.translation(to_rapier(start)).build());
    let shape = match o.shape {
        ObstacleShape::Disc { radius } => {
            check(format!("obstacles[{k}].radius"), radius > 0.0, "must be > 0")?;
            ColliderBuilder::ball(real(radius))
        }
        ObstacleShape::Rect { half_extents: e } => {
            check(format!("obstacles[{k}].half_extents"), e.x > 0.0 && e.y > 0.0, "must be > 0")?;
            ColliderBuilder::cuboid(real(e.x), real(e.y))
        }
        ObstacleShape::Boundary { radius } => {
            check(format!("obstacles[{k}].radius"), radius > 0.0, "must be > 0")?;
            let n = BOUNDARY_SEGMENTS;
            let ring: Vec<Vector> = (0..n)
                .map(|j| {
                    let a = std::f64::consts::TAU * j as f64 / n as f64;
                    Vector::new(real(radius * a.cos()), real(radius * a.sin()))
                })
                .collect();
            let idx: Vec<[u32; 2]> = (0..n as u32).map(|j| [j, (j + 1) % n as u32]).collect();
            ColliderBuilder::polyline(ring, Some(idx))
        }
    };
    let solver = match contacts {
        ContactResponse::Solid => groups(OBSTACLES, ROBOTS | PAYLOAD),
        ContactResponse::DetectOnly => groups(OBSTACLES, Group::NONE),
    };
    let c = shape.collision_groups(groups(OBSTACLES, ROBOTS | PAYLOAD)).solver_groups(solver).build();
    sets.colliders.insert_with_parent(c, h, &mut sets.bodies);
    Ok(h)
}

/// Whether joint impulses start from the last substep's (rapier's `warmstart_joints`).
pub(super) const WARMSTART_JOINTS: bool = true;

/// Rapier's integration parameters for `dt` and the solver counts: no CCD (the bodies move
/// centimetres per step), no contact recycling (contact depths are reported fresh every step).
pub(super) fn parameters(dt: f64, substeps: u32, iterations: u32) -> IntegrationParameters {
    IntegrationParameters {
        dt: dt as Real,
        num_solver_iterations: substeps as usize,
        num_internal_pgs_iterations: iterations as usize,
        max_ccd_substeps: 0,
        contact_recycling: false,
        warmstart_joints: WARMSTART_JOINTS,
        ..IntegrationParameters::default()
    }
}
