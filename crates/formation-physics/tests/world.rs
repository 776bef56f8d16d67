//! The world against hand-computed answers: a free robot's step with its damping as a force,
//! the first angular acceleration of a plate held by a pin and by a weld, the impulse joints'
//! force against the momentum balance, contacts with fixed and moving obstacles, and typed
//! errors.

use formation_core::motion::Motion;
use formation_core::Vec2;
use formation_physics::{
    ContactResponse, JointModel, ObstacleShape, ObstacleSpec, PhysicsError, RobotSpec, SolverSpec, World,
    WorldSpec,
};
use formation_scenario::payload::{Attachment, Joint, Payload, SolverSettings};

fn v(x: f64, y: f64) -> Vec2 {
    Vec2::new(x, y)
}

fn robot(name: &str, position: Vec2) -> RobotSpec {
    RobotSpec { name: name.into(), mass: 1.0, damping: 0.0, radius: 0.05, position, velocity: Vec2::zeros() }
}

fn spec(robots: Vec<RobotSpec>, dt: f64, substeps: u32) -> WorldSpec {
    WorldSpec {
        t0: 0.0,
        dt,
        robots,
        payload: None,
        obstacles: Vec::new(),
        solver: SolverSpec { counts: SolverSettings { substeps, iterations: 1 }, ..SolverSpec::default() },
    }
}

/// A square plate of side 2 about its frame's origin, mass `mass`, inertia `inertia`.
fn plate(mass: f64, inertia: f64, attachments: Vec<Attachment>) -> Payload {
    Payload {
        outline: vec![v(-1.0, -1.0), v(1.0, -1.0), v(1.0, 1.0), v(-1.0, 1.0)],
        position: Vec2::zeros(),
        heading: 0.0,
        mass,
        inertia,
        center_of_mass: Vec2::zeros(),
        attachments,
        solver: SolverSettings::default(),
    }
}

#[test]
fn a_free_robot_steps_by_symplectic_euler_with_its_damping_as_a_force() {
    // m = 2, k = 3, v₀ = (1, 0), f = (4, 2): a = (f − k v₀)/m = (0.5, 1) held over the step;
    // each of the s substeps of h = dt/s adds h a to v, then moves by h v.
    let mut r = robot("A", v(1.0, 2.0));
    (r.mass, r.damping, r.velocity) = (2.0, 3.0, v(1.0, 0.0));
    let (dt, s) = (0.01, 4);
    let mut w = World::new(&spec(vec![r], dt, s)).unwrap();
    w.step(&[v(4.0, 2.0)]).unwrap();
    let a = v(0.5, 1.0);
    let h = dt / f64::from(s);
    let v1 = v(1.0, 0.0) + a * dt;
    let x1 = v(1.0, 2.0) + v(1.0, 0.0) * dt + a * (h * h * f64::from(s * (s + 1)) / 2.0);
    let st = w.robots()[0];
    assert!((st.velocity - v1).norm() < 1e-14, "{:?} vs {v1:?}", st.velocity);
    assert!((st.position - x1).norm() < 1e-14, "{:?} vs {x1:?}", st.position);
    assert_eq!(w.applied_forces()[0], v(1.0, 2.0));
    assert!(w.constraint_forces()[0].norm() < 1e-12, "nothing else acts: {:?}", w.constraint_forces()[0]);
    assert!((w.time() - dt).abs() < 1e-18 && w.steps() == 1);
}

/// Δω over one short step of a plate (mass M, inertia I) held by one robot at (0, −r) pushed
/// along x with force F: pin and weld against their rigid-body answers at rest.
#[test]
fn a_pin_and_a_weld_turn_the_plate_as_their_rigid_bodies_do() {
    let (m, big_m, inertia, r, f) = (1.0, 2.0, 0.5, 1.0, 1.0);
    let rho = 0.05; // the robot's radius: its own inertia m ρ² / 2 turns with a weld
    for joint in [Joint::Pin, Joint::Weld] {
        for joints in [JointModel::Impulse, JointModel::Multibody] {
            let mut s = spec(vec![robot("A", v(0.0, -r))], 1e-5, 4);
            let a = Attachment { robot: 0, point: v(0.0, -r), joint, grip: None };
            s.payload = Some(plate(big_m, inertia, vec![a]));
            s.solver.joints = joints;
            let mut w = World::new(&s).unwrap();
            // A multibody takes no force in its very first substep (rapier builds its dynamics
            // there): compare the steady increment of ω over one later step.
            for _ in 0..5 {
                w.step(&[v(f, 0.0)]).unwrap();
            }
            let before = w.payload().unwrap().omega;
            w.step(&[v(f, 0.0)]).unwrap();
            let omega = w.payload().unwrap().omega - before;
            let alpha = match joint {
                // (F − P)/m = P/M + r² P/I, I α = −r P (the grip below the centre turns it
                // clockwise when pushed along +x... r × P = (0, −r) × (P, 0) = r P).
                Joint::Pin => {
                    let p = f / (1.0 + m / big_m + m * r * r / inertia);
                    r * p / inertia
                }
                // One body: the combined centre d = m r / (m + M) below the plate's; torque
                // F (r − d) about it.
                Joint::Weld => {
                    let d = m * r / (m + big_m);
                    let i_tot = inertia + big_m * d * d + m * rho * rho / 2.0 + m * (r - d) * (r - d);
                    f * (r - d) / i_tot
                }
            };
            let expected = alpha * 1e-5;
            assert!(
                (omega - expected).abs() < 1e-3 * expected.abs(),
                "{joint:?}, {joints:?}: ω = {omega:e}, rigid body {expected:e}"
            );
        }
    }
}

#[test]
fn the_grips_forces_balance_the_plates_momentum() {
    // Three robots holding a plate, pushed apart and around. The joint forces are the grips'
    // impulses on the robots over dt; their opposites act on the plate, so its momentum changes
    // by −Σ fⱼ dt exactly (linear), and its angular momentum by the torques about its centre of
    // mass to O(dt) (the grips move within the step).
    let pts = [v(-0.8, -0.5), v(0.8, -0.5), v(0.0, 0.9)];
    let robots: Vec<RobotSpec> = pts.iter().enumerate().map(|(k, p)| robot(&format!("R{k}"), *p)).collect();
    for joints in [JointModel::Impulse, JointModel::Multibody] {
        let mut s = spec(robots.clone(), 1e-3, 4);
        let att =
            (0..3).map(|k| Attachment { robot: k, point: pts[k], joint: Joint::Pin, grip: None }).collect();
        let (big_m, inertia) = (0.3, 0.1);
        s.payload = Some(plate(big_m, inertia, att));
        s.solver.joints = joints;
        let mut w = World::new(&s).unwrap();
        let (mut lin, mut ang, mut scale): (f64, f64, f64) = (0.0, 0.0, 0.0);
        for k in 0..300 {
            let t = k as f64 * 1e-3;
            let f = [v(-1.0, 0.3 * t), v(1.0, -0.5), v((3.0 * t).sin(), 1.0)];
            let before = w.payload().unwrap();
            let grips = w.grip_points();
            w.step(&f).unwrap();
            let after = w.payload().unwrap();
            if k < 2 {
                continue; // a multibody's first substep
            }
            let on_plate: Vec<Vec2> = w.joint_forces().iter().map(|j| -j).collect();
            let net: Vec2 = on_plate.iter().sum();
            let torque: f64 = grips
                .iter()
                .zip(&on_plate)
                .map(|(p, f)| {
                    let r = p - before.center_of_mass;
                    r.x * f.y - r.y * f.x
                })
                .sum();
            lin = lin.max(((after.velocity - before.velocity) * (big_m / 1e-3) - net).norm());
            ang = ang.max(((after.omega - before.omega) * (inertia / 1e-3) - torque).abs());
            scale = scale.max(net.norm()).max(torque.abs());
        }
        assert!(scale > 0.05, "{joints:?}: the plate must carry something: {scale}");
        // Impulse joints: exact. A multibody: 7.5e-4 N, which is (d/dt sin 3t = 3 N/s) × one
        // substep (0.25 ms): rapier's multibody applies each force one substep late.
        let tol = match joints {
            JointModel::Impulse => 1e-9 * scale,
            JointModel::Multibody => 1.5 * 3.0 * 2.5e-4,
        };
        assert!(lin < tol, "{joints:?}: linear momentum off by {lin:e} N (scale {scale})");
        assert!(ang < 2e-2 * scale, "{joints:?}: angular momentum off by {ang:e} N m (scale {scale})");
    }
}

fn disc_ahead(contacts: ContactResponse) -> World {
    // A robot driven at 1 m/s² towards a disc of radius 0.5 centred 1 m ahead.
    let mut s = spec(vec![robot("A", v(0.0, 0.0))], 1e-3, 4);
    s.obstacles.push(ObstacleSpec {
        name: "rock".into(),
        shape: ObstacleShape::Disc { radius: 0.5 },
        motion: Motion::Fixed(v(1.0, 0.0)),
    });
    s.solver.contacts = contacts;
    World::new(&s).unwrap()
}

#[test]
fn a_solid_obstacle_stops_the_robot_and_reports_the_contact_by_name() {
    let mut w = disc_ahead(ContactResponse::Solid);
    let mut first = None;
    for _ in 0..3000 {
        let rep = w.step(&[v(1.0, 0.0)]).unwrap();
        if rep.contacts > 0 && first.is_none() {
            first = Some(w.contacts()[0].clone());
        }
    }
    let c = first.expect("the robot reaches the rock");
    assert_eq!((c.a.as_str(), c.b.as_str()), ("A", "rock"));
    // It would reach the surface (0.45 m ahead of its centre) at t = √(2 · 0.45) = 0.949 s;
    // the solver's speculative margin (0.02 m) may catch it a little earlier.
    assert!((0.90..0.96).contains(&c.time), "first contact at {}", c.time);
    // Pushed on, it rests against the rock: within a few mm of its surface.
    let x = w.robots()[0].position.x;
    assert!((0.44..0.456).contains(&x), "x = {x}");
    assert!(w.contacts().iter().all(|c| c.depth < 0.01), "{:?}", w.contacts());
}

#[test]
fn a_detect_only_obstacle_reports_without_pushing() {
    let mut w = disc_ahead(ContactResponse::DetectOnly);
    let mut deepest: f64 = 0.0;
    for _ in 0..1200 {
        w.step(&[v(1.0, 0.0)]).unwrap();
        deepest = deepest.max(w.contacts().iter().map(|c| c.depth).fold(0.0, f64::max));
    }
    // x = t²/2 at t = 1.2 s: 0.72, the ball's front 0.77, the rock's surface at 0.5: 0.27 deep.
    let x = w.robots()[0].position.x;
    assert!((x - 0.72).abs() < 2e-3, "it moves as if alone: {x}");
    assert!((deepest - 0.27).abs() < 5e-3, "depth {deepest}");
}

#[test]
fn a_moving_obstacle_follows_its_motion_and_meets_a_robot_on_time() {
    let mut s = spec(vec![robot("A", v(0.0, 0.0))], 1e-3, 4);
    s.obstacles.push(ObstacleSpec {
        name: "cart".into(),
        shape: ObstacleShape::Rect { half_extents: v(0.5, 0.25) },
        motion: Motion::Linear { start: v(-2.0, 0.0), velocity: v(1.0, 0.0) },
    });
    let mut w = World::new(&s).unwrap();
    let mut first = None;
    for _ in 0..2000 {
        if w.step(&[Vec2::zeros()]).unwrap().contacts > 0 && first.is_none() {
            first = Some(w.time());
        }
    }
    // Its front (x + 0.5) meets the ball (at −0.05) when −2 + t + 0.5 = −0.05: t = 1.45 s.
    let t = first.expect("the cart reaches the robot");
    assert!((1.42..1.46).contains(&t), "first contact at {t}");
    // And pushes it along at its own speed.
    assert!((w.robots()[0].velocity.x - 1.0).abs() < 0.05, "{:?}", w.robots()[0].velocity);
}

#[test]
fn bad_forces_are_typed_errors() {
    let mut w = World::new(&spec(vec![robot("A", Vec2::zeros()), robot("B", v(1.0, 0.0))], 1e-3, 1)).unwrap();
    assert_eq!(w.step(&[Vec2::zeros()]), Err(PhysicsError::ForceCount { step: 1, expected: 2, got: 1 }));
    match w.step(&[Vec2::zeros(), v(f64::NAN, 0.0)]) {
        Err(PhysicsError::NonFiniteForce { step: 1, body, .. }) => assert_eq!(body, "B"),
        other => panic!("{other:?}"),
    }
    let mut bad = spec(vec![robot("A", Vec2::zeros())], 1e-3, 1);
    bad.robots[0].mass = 0.0;
    assert!(matches!(World::new(&bad), Err(PhysicsError::Spec { field, .. }) if field == "robots[0].mass"));
    bad.robots[0].mass = 1.0;
    bad.dt = 0.0;
    assert!(matches!(World::new(&bad), Err(PhysicsError::Spec { .. })));
}

#[test]
fn a_scenario_becomes_its_world() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/ch7-case2-payload.toml");
    let sc = formation_scenario::Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let s = WorldSpec::from_scenario(&sc).unwrap();
    let names: Vec<&str> = s.obstacles.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(names, ["field.terms[0].workspace", "field.terms[0].obstacles[0]"]);
    assert_eq!(s.obstacles[0].shape, ObstacleShape::Boundary { radius: 6.0 });
    assert_eq!(s.obstacles[1].shape, ObstacleShape::Disc { radius: 1.5 });
    assert_eq!(s.robots.iter().map(|r| r.name.as_str()).collect::<Vec<_>>(), ["A", "B", "C"]);
    assert_eq!((s.robots[0].mass, s.robots[0].damping, s.dt), (1.0, 5.0, 0.001));
    let w = World::new(&s).unwrap();
    // The grips are where the robots stand.
    for (g, r) in w.grip_points().iter().zip(w.robots()) {
        assert!((g - r.position).norm() < 1e-12);
    }
    let unicycles = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/unicycle-team.toml");
    let sc = formation_scenario::Scenario::load(&unicycles).unwrap_or_else(|e| panic!("{e}"));
    assert!(matches!(WorldSpec::from_scenario(&sc), Err(PhysicsError::Scenario(_))));
}

/// A triangle of robots turned by a couple (tangential forces of 0.5 N at r = 1/√3 about the
/// plate's centre) spins up at α = 3 F r / (3 m r² + I): over 2 s both joint kinds match the
/// rigid body, and the centre stays put. (Rapier's multibody damps its free angular degrees of
/// freedom by default, which spun it 10 % slow, ω = 1.541 against 1.704 rad/s, and kept
/// chapter 7 case 2 3.4 cm off Method I; build.rs zeroes that damping.)
#[test]
fn a_couple_spins_the_plate_as_a_rigid_body() {
    let r = 1.0 / 3f64.sqrt();
    let pts: Vec<Vec2> = (0..3)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 3.0;
            v(r * a.cos(), r * a.sin())
        })
        .collect();
    let (fmag, inertia) = (0.5, 0.1 * r * r / 2.0);
    let alpha = 3.0 * fmag * r / (3.0 * r * r + inertia);
    for joints in [JointModel::Impulse, JointModel::Multibody] {
        let robots: Vec<RobotSpec> =
            pts.iter().enumerate().map(|(k, p)| robot(&format!("R{k}"), *p)).collect();
        let mut s = spec(robots, 1e-3, 4);
        let att =
            (0..3).map(|k| Attachment { robot: k, point: pts[k], joint: Joint::Pin, grip: None }).collect();
        let mut p = plate(0.1, inertia, att);
        p.outline = pts.clone();
        s.payload = Some(p);
        s.solver.joints = joints;
        let mut w = World::new(&s).unwrap();
        for _ in 0..2000 {
            let c = w.payload().unwrap().center_of_mass;
            let f: Vec<Vec2> = w
                .robots()
                .iter()
                .map(|st| {
                    let d = st.position - c;
                    v(-d.y, d.x) / d.norm() * fmag
                })
                .collect();
            w.step(&f).unwrap();
        }
        let p = w.payload().unwrap();
        let ratio = p.omega / (alpha * w.time());
        assert!(p.center_of_mass.norm() < 1e-5, "{joints:?}: the centre moved to {:?}", p.center_of_mass);
        assert!((ratio - 1.0).abs() < 1e-3, "{joints:?}: ω / rigid = {ratio}");
    }
}

/// A compliant pin (stiffness 100 N/m, damping 20 N s/m) on a plate of 10⁴ kg: a robot pulled
/// with 1 N settles F / k = 1 cm from its grip point, along the pull, with either joint kind.
#[test]
fn a_compliant_grip_stretches_by_force_over_stiffness() {
    for joints in [JointModel::Impulse, JointModel::Multibody] {
        let mut s = spec(vec![robot("A", v(0.5, 0.0))], 1e-3, 4);
        let grip = formation_scenario::payload::Grip { stiffness: 100.0, damping: 20.0 };
        let a = Attachment { robot: 0, point: v(0.5, 0.0), joint: Joint::Pin, grip: Some(grip) };
        s.payload = Some(plate(1e4, 1e4, vec![a]));
        s.solver.joints = joints;
        let mut w = World::new(&s).unwrap();
        for _ in 0..3000 {
            w.step(&[v(1.0, 0.0)]).unwrap();
        }
        let stretch = w.robots()[0].position - w.grip_points()[0];
        assert!((stretch - v(0.01, 0.0)).norm() < 5e-4, "{joints:?}: stretch {stretch:?}");
        // The grip pulls back with the spring's force.
        assert!((w.joint_forces()[0] - v(-1.0, 0.0)).norm() < 2e-2, "{joints:?}: {:?}", w.joint_forces()[0]);
    }
}
