//! What surrounds the robots at an instant: target and obstacles, looked up per time.

use formation_plot::Obstacle;
use formation_scenario::Scenario;
use serde::Serialize;

/// An obstacle's shape, as the page and the recording draw it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Shape {
    /// A disc.
    Disc {
        /// Centre.
        center: [f64; 2],
        /// Radius.
        radius: f64,
    },
    /// An axis-aligned rectangle.
    Rect {
        /// Centre.
        center: [f64; 2],
        /// Width and height.
        size: [f64; 2],
    },
}

/// Target and obstacles at one instant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorldState {
    /// The target.
    pub target: [f64; 2],
    /// Every obstacle of every potential term.
    pub obstacles: Vec<Shape>,
}

/// The world from time `t` on (until the next keyframe).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Keyframe {
    /// From this time.
    pub t: f64,
    /// The world.
    #[serde(flatten)]
    pub world: WorldState,
}

/// The scenario's target and obstacles at time `t`: the fixed obstacles first, then the moving
/// ones where they are at `t`; the target where its trajectory puts it at `t`.
pub fn world_at(sc: &Scenario, t: f64) -> WorldState {
    let (mut obstacles, _) = crate::figures::obstacles(sc);
    obstacles.extend(crate::figures::moving_obstacles(sc, t));
    let target = sc.problem.target.position(formation_core::Instant::at(t));
    WorldState {
        target: [target.x, target.y],
        obstacles: obstacles
            .into_iter()
            .map(|o| match o {
                Obstacle::Disc { center, radius } => Shape::Disc { center, radius },
                Obstacle::Rect { center, size } => Shape::Rect { center, size },
            })
            .collect(),
    }
}

/// The world at each of `times`, kept only where it changes (one keyframe for a fixed world).
pub fn keyframes(sc: &Scenario, times: &[f64]) -> Vec<Keyframe> {
    let mut out: Vec<Keyframe> = Vec::new();
    for &t in times {
        let world = world_at(sc, t);
        if out.last().is_none_or(|k| k.world != world) {
            out.push(Keyframe { t, world });
        }
    }
    out
}
