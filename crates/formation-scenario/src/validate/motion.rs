//! Moving targets and obstacles: the `position`/`center` + `velocity` or `waypoints` of a point,
//! and the world checked along the motion at every step time of the run.

use formation_core::field::{FieldError, Term};
use formation_core::grid::TimeGrid;
use formation_core::motion::Motion;
use formation_core::{Instant, Vec2};

use super::{v, Check};

/// The motion of a point given as `point` (`position` or `center`, named `anchor`) with an
/// optional `velocity`, or as `waypoints` `[t, x, y]`. `field` is the table (`target`,
/// `field.terms[2].disc`, …). None, with the issues, if it is not one of those forms or invalid.
pub(super) fn motion(
    c: &mut Check,
    field: &str,
    anchor: &str,
    point: Option<[f64; 2]>,
    velocity: Option<[f64; 2]>,
    waypoints: Option<&[[f64; 3]]>,
) -> Option<Motion> {
    match (point, waypoints) {
        (Some(_), Some(_)) => {
            c.add(
                format!("{field}.waypoints"),
                format!("is given together with {field}.{anchor}"),
                format!("give {anchor} (fixed, or with velocity) or waypoints = [[t, x, y], ...], not both"),
            );
            None
        }
        (None, None) => {
            c.add(
                format!("{field}.{anchor}"),
                "is missing",
                format!("give {anchor} = [x, y] (with velocity = [vx, vy] if it moves) or waypoints = [[t, x, y], ...]"),
            );
            None
        }
        (Some(p), None) => {
            let ok = c.finite2(&format!("{field}.{anchor}"), p);
            match velocity {
                None => ok.then(|| Motion::Fixed(v(p))),
                Some(u) => {
                    let ok = c.finite2(&format!("{field}.velocity"), u) && ok;
                    ok.then(|| Motion::Linear { start: v(p), velocity: v(u) })
                }
            }
        }
        (None, Some(w)) => {
            if velocity.is_some() {
                c.add(
                    format!("{field}.velocity"),
                    "is given with waypoints (a path's velocity is its segments' slopes)",
                    format!("remove {field}.velocity, or give {anchor} and velocity instead of waypoints"),
                );
            }
            if w.is_empty() {
                c.add(format!("{field}.waypoints"), "is empty", "list at least one [t, x, y] waypoint");
                return None;
            }
            let mut ok = true;
            for (k, p) in w.iter().enumerate() {
                let f = format!("{field}.waypoints[{k}]");
                if !p.iter().all(|x| x.is_finite()) {
                    c.add(f, format!("{p:?} is not finite"), "give three finite numbers [t, x, y]");
                    ok = false;
                } else if k > 0 && p[0] <= w[k - 1][0] {
                    c.add(
                        f,
                        format!("t = {} is not after the previous waypoint's t = {}", p[0], w[k - 1][0]),
                        "list the waypoints with strictly increasing times",
                    );
                    ok = false;
                }
            }
            (ok && velocity.is_none())
                .then(|| Motion::Waypoints(w.iter().map(|p| (p[0], Vec2::new(p[1], p[2]))).collect()))
        }
    }
}

/// The field that defines a point's motion: `<table>.waypoints`, `<table>.velocity` or
/// `<table>.<anchor>`.
pub(super) fn motion_field(table: &str, anchor: &str, m: &Motion) -> String {
    match m {
        Motion::Waypoints(_) => format!("{table}.waypoints"),
        Motion::Linear { .. } => format!("{table}.velocity"),
        Motion::Fixed(_) => format!("{table}.{anchor}"),
    }
}

/// One violation while it lasts: where it is reported, its kind, the first and last step time
/// it was seen, and its worst instance.
struct Interval {
    field: String,
    key: String,
    from: f64,
    to: f64,
    /// How bad, what, when.
    worst: (f64, String, f64),
    fix: String,
    /// Still going at the latest step time.
    open: bool,
}

/// Collects violations over the step times, one interval per uninterrupted stretch.
#[derive(Default)]
struct Timeline {
    intervals: Vec<Interval>,
}

impl Timeline {
    /// Violation `key` seen at `t` with badness `how_bad` (larger is worse) described by `what`.
    fn seen(&mut self, t: f64, field: String, key: String, how_bad: f64, what: String, fix: String) {
        if let Some(i) = self.intervals.iter_mut().find(|i| i.open && i.key == key) {
            i.to = t;
            if how_bad > i.worst.0 {
                i.worst = (how_bad, what, t);
            }
            return;
        }
        self.intervals.push(Interval {
            field,
            key,
            from: t,
            to: t,
            worst: (how_bad, what, t),
            fix,
            open: true,
        });
    }

    /// Closes the intervals not seen at the step time just checked (`seen_now` keys).
    fn close_unseen(&mut self, seen_now: &[String]) {
        for i in self.intervals.iter_mut().filter(|i| i.open) {
            if !seen_now.contains(&i.key) {
                i.open = false;
            }
        }
    }
}

/// Checks the world along the motion at every step time of `grid`: the target in free space
/// (every obstacle where it is then) and, for each navigation function, (4.10), (4.11) and the
/// target inside the workspace and out of the obstacles. Every violation is one issue, naming
/// when it starts and ends and its worst instance. `target_field` is the field that defines the
/// target's motion.
pub(super) fn check_along(
    c: &mut Check,
    target: &Motion,
    target_field: &str,
    terms: &[(usize, Term)],
    mut grid: TimeGrid,
) {
    let mut line = Timeline::default();
    let mut t = grid.time();
    loop {
        let at = Instant::at(t);
        let mut now: Vec<String> = Vec::new();
        let q = target.position(at);
        for (k, term) in terms {
            let f = format!("field.terms[{k}]");
            if let Term::Navigation(nf) = term {
                for e in nf.violations_at(at) {
                    let (field, key, bad, fix) = navigation_issue(&f, target_field, &e);
                    line.seen(t, field, key.clone(), bad, e.to_string(), fix);
                    now.push(key);
                }
                continue;
            }
            if let Some(cl) = term.clearance_at(q, at).filter(|cl| *cl <= 0.0) {
                let key = format!("target in {f}");
                let field = if target.is_fixed() { f.clone() } else { target_field.to_string() };
                line.seen(
                    t,
                    field,
                    key.clone(),
                    -cl,
                    format!("the target at [{:.3}, {:.3}] is inside the obstacle of {f} (clearance {cl:.3})", q.x, q.y),
                    "route the target's path around the obstacle, or the obstacle's path away from the target".into(),
                );
                now.push(key);
            }
        }
        line.close_unseen(&now);
        match grid.next_step() {
            Some((_, end)) => t = end,
            None => break,
        }
    }
    for i in line.intervals {
        let when = if i.from == i.to {
            format!("at t = {:.3} s", i.from)
        } else {
            format!("from t = {:.3} s to t = {:.3} s, worst at t = {:.3} s", i.from, i.to, i.worst.2)
        };
        c.add(i.field, format!("along the motion, {when}: {}", i.worst.1), i.fix);
    }
}

/// Where a navigation-function violation along the motion is reported, its key, how bad it is,
/// and its fix.
fn navigation_issue(f: &str, target_field: &str, e: &FieldError) -> (String, String, f64, String) {
    match *e {
        FieldError::ObstacleOutsideWorkspace { index, reach, workspace_radius } => (
            format!("{f}.obstacles[{index}]"),
            format!("{f} obstacle {index} outside"),
            reach - workspace_radius,
            format!("keep obstacles[{index}]'s path inside the workspace, or enlarge the workspace radius (4.10)"),
        ),
        FieldError::ObstaclesOverlap { a, b, distance, radii_sum } => (
            format!("{f}.obstacles"),
            format!("{f} obstacles {a} {b} overlap"),
            radii_sum - distance,
            format!("keep the paths of obstacles[{a}] and obstacles[{b}] apart (4.11)"),
        ),
        FieldError::TargetOutsideWorkspace { distance, workspace_radius, .. } => (
            target_field.to_string(),
            format!("{f} target outside"),
            distance - workspace_radius,
            "keep the target's path inside the workspace, or enlarge it".into(),
        ),
        FieldError::TargetInObstacle { index, clearance, .. } => (
            target_field.to_string(),
            format!("{f} target in obstacle {index}"),
            -clearance,
            format!("route the target's path around obstacles[{index}], or that obstacle's path away from the target"),
        ),
        // `violations_at` lists only the four above.
        _ => (f.to_string(), format!("{f} {e}"), 0.0, "correct the sphere world".into()),
    }
}
