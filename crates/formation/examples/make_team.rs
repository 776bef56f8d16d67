//! Prints a team scenario (TOML) for the multi-process scaling runs: 10, 30 or 100 robots in a
//! V, a ring or a grid crossing a navigation-function field with several obstacles.
//!
//! ```sh
//! cargo run --release -p formation --example make_team -- team10-v     > configs/team10-v.toml
//! cargo run --release -p formation --example make_team -- team30-ring  > configs/team30-ring.toml
//! cargo run --release -p formation --example make_team -- team100-grid > configs/team100-grid.toml
//! ```
//!
//! Edges: the shape's points are joined by a Henneberg type-I construction (start from the
//! shortest edge; repeatedly add the unplaced point that closes the best-shaped triangle on an
//! existing edge, with two new edges). Every point adds two edges, so there are 2n − 3 of them:
//! minimally rigid, and made of short, well-shaped triangles (no two anchors collinear with the
//! new point).

use std::f64::consts::PI;
use std::fmt::Write as _;

type P = [f64; 2];

fn dist(a: P, b: P) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Twice the signed area of (a, b, c).
fn area2(a: P, b: P, c: P) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// The shape of a triangle: 1 for equilateral, → 0 as it flattens (4√3·area / Σ side²).
fn quality(a: P, b: P, c: P) -> f64 {
    let s = dist(a, b).powi(2) + dist(b, c).powi(2) + dist(c, a).powi(2);
    2.0 * 3f64.sqrt() * area2(a, b, c).abs() / s
}

/// Henneberg type-I edges over `pts`: 2n − 3 of them, each new point closing a triangle on an
/// existing edge with sides at most `reach`.
fn henneberg(pts: &[P], reach: f64) -> Vec<(usize, usize)> {
    let n = pts.len();
    let mut placed = vec![false; n];
    let mut edges: Vec<(usize, usize)> = Vec::new();
    // The shortest pair, lowest indices first.
    let mut best = (f64::INFINITY, 0, 0);
    for i in 0..n {
        for j in i + 1..n {
            let d = dist(pts[i], pts[j]);
            if d < best.0 - 1e-9 {
                best = (d, i, j);
            }
        }
    }
    let (_, i0, j0) = best;
    placed[i0] = true;
    placed[j0] = true;
    edges.push((i0, j0));
    for _ in 2..n {
        // (score, point, edge): best triangle quality, then shortest longest side.
        let mut pick: Option<(f64, usize, usize, usize)> = None;
        for k in (0..n).filter(|&k| !placed[k]) {
            for &(a, b) in &edges {
                let (da, db) = (dist(pts[k], pts[a]), dist(pts[k], pts[b]));
                if da > reach || db > reach {
                    continue;
                }
                let q = quality(pts[a], pts[b], pts[k]);
                if q < 0.3 {
                    continue;
                }
                let score = q - 0.01 * da.max(db);
                if pick.is_none_or(|p| score > p.0 + 1e-12) {
                    pick = Some((score, k, a, b));
                }
            }
        }
        if pick.is_none() {
            // No triangle on an existing edge: two placed, non-collinear anchors within reach
            // (still Henneberg type I: the anchors are held by the rigid part already built).
            for k in (0..n).filter(|&k| !placed[k]) {
                for a in (0..n).filter(|&a| placed[a]) {
                    for b in (a + 1..n).filter(|&b| placed[b]) {
                        let (da, db) = (dist(pts[k], pts[a]), dist(pts[k], pts[b]));
                        let q = quality(pts[a], pts[b], pts[k]);
                        if da > reach || db > reach || q < 0.3 {
                            continue;
                        }
                        let score = q - 0.01 * da.max(db) - 1.0;
                        if pick.is_none_or(|p| score > p.0 + 1e-12) {
                            pick = Some((score, k, a, b));
                        }
                    }
                }
            }
        }
        let (_, k, a, b) = pick.expect("every point of the shape is within reach of two anchors");
        placed[k] = true;
        edges.push((a.min(k), a.max(k)));
        edges.push((b.min(k), b.max(k)));
    }
    assert_eq!(edges.len(), 2 * n - 3);
    edges
}

/// A V of 4L + 2 points on the unit triangular lattice: two arms, two rows wide, opening 120°,
/// apex at the origin pointing along +x.
fn v_shape(n: usize) -> Vec<P> {
    assert!(n >= 6 && (n - 2).is_multiple_of(4), "a V has 4L + 2 robots");
    let l = (n - 2) / 4;
    let (s, c) = (3f64.sqrt() / 2.0, 0.5);
    let mut pts = vec![[0.0, 0.0], [-1.0, 0.0]];
    for k in 1..=l {
        let k = k as f64;
        for dy in [1.0, -1.0] {
            let p = [-c * k, dy * s * k];
            pts.push(p);
            pts.push([p[0] - 1.0, p[1]]);
        }
    }
    pts
}

/// A ring of n points (n even) on two concentric circles, alternating, spacing 1 on the outer
/// one and unit spokes.
fn ring_shape(n: usize) -> Vec<P> {
    assert!(n >= 8 && n.is_multiple_of(2));
    let m = n / 2;
    let step = 2.0 * PI / m as f64;
    let r_out = 0.5 / (step / 2.0).sin();
    // Inner radius: unit distance to the two outer neighbours.
    let c = (step / 2.0).cos();
    let r_in = r_out * c - (r_out * r_out * c * c - r_out * r_out + 1.0).sqrt();
    let mut pts = Vec::new();
    for k in 0..m {
        let a = k as f64 * step;
        pts.push([r_out * a.cos(), r_out * a.sin()]);
        let b = a + step / 2.0;
        pts.push([r_in * b.cos(), r_in * b.sin()]);
    }
    pts
}

/// A rows × cols square grid, spacing 1, centred.
fn grid_shape(rows: usize, cols: usize) -> Vec<P> {
    let mut pts = Vec::new();
    for i in 0..rows {
        for j in 0..cols {
            pts.push([j as f64 - (cols - 1) as f64 / 2.0, i as f64 - (rows - 1) as f64 / 2.0]);
        }
    }
    pts
}

struct Preset {
    name: &'static str,
    title: &'static str,
    shape: Vec<P>,
    /// Where the shape's centroid starts and the direction its +x axis points.
    start: P,
    heading_deg: f64,
    target: P,
    tolerance: f64,
    workspace: f64,
    obstacles: Vec<(P, f64)>,
    kappa: f64,
    k_f: f64,
    t_final: f64,
    k_s: f64,
    /// Method III's independent coordinates: robot a's x and y, and robot b's x or y (the
    /// choice is singular when a–b turns horizontal, resp. vertical).
    independent: (usize, usize, char),
    comment: &'static str,
}

fn presets(name: &str) -> Option<Preset> {
    Some(match name {
        "team10-v" => Preset {
            name: "team10-v",
            title: "Ten robots in a V of triangles, navigation function, three obstacles",
            shape: v_shape(10),
            start: [-5.0, -4.0],
            heading_deg: 40.0,
            target: [5.0, 4.5],
            tolerance: 0.3,
            workspace: 14.0,
            obstacles: vec![([-1.5, 0.0], 1.0), ([2.5, -1.0], 0.8), ([0.0, 4.0], 0.9)],
            kappa: 6.0,
            k_f: 20.0,
            t_final: 8.0,
            k_s: 1000.0,
            independent: (6, 9, 'y'),
            comment: "the V turns by about 150° on its way, so every pair turns horizontal at\n\
                      # some time; R6–R9 (the two rows' last robots) stays at least 8° from vertical",
        },
        "team30-ring" => Preset {
            name: "team30-ring",
            title: "Thirty robots in a triangulated ring, navigation function, four obstacles",
            shape: ring_shape(30),
            start: [-8.0, -7.0],
            heading_deg: 45.0,
            target: [7.0, 7.0],
            tolerance: 0.4,
            workspace: 22.0,
            obstacles: vec![([-2.0, 0.0], 1.2), ([3.0, -3.0], 1.0), ([0.5, 6.0], 1.0), ([-7.0, 4.0], 1.5)],
            kappa: 6.5,
            k_f: 20.0,
            t_final: 11.0,
            k_s: 2000.0,
            independent: (2, 3, 'x'),
            comment: "a spoke of the ring, which stays at least 50° from horizontal",
        },
        "team100-grid" => Preset {
            name: "team100-grid",
            title: "A hundred robots in a triangulated 10 × 10 grid, navigation function, four obstacles",
            shape: grid_shape(10, 10),
            start: [-14.0, -12.0],
            heading_deg: 0.0,
            target: [12.0, 12.0],
            tolerance: 0.5,
            workspace: 40.0,
            obstacles: vec![
                ([-12.0, 6.0], 2.0),
                ([6.0, -10.0], 2.0),
                ([-2.0, 14.0], 2.5),
                ([15.0, 1.0], 1.5),
            ],
            kappa: 6.5,
            k_f: 20.0,
            t_final: 12.0,
            k_s: 5000.0,
            independent: (16, 97, 'x'),
            comment: "a long, steep diagonal of the grid, which stays at least 76° from horizontal",
        },
        _ => return None,
    })
}

fn main() {
    let name = std::env::args().nth(1).unwrap_or_default();
    let Some(p) = presets(&name) else {
        eprintln!("usage: make_team team10-v | team30-ring | team100-grid");
        std::process::exit(2);
    };
    let n = p.shape.len();
    let edges = henneberg(&p.shape, 1.5);
    // Place: centre on the centroid, rotate by the heading, move to the start.
    let cx = p.shape.iter().map(|q| q[0]).sum::<f64>() / n as f64;
    let cy = p.shape.iter().map(|q| q[1]).sum::<f64>() / n as f64;
    let (s, c) = p.heading_deg.to_radians().sin_cos();
    let pos: Vec<P> = p
        .shape
        .iter()
        .map(|q| {
            let (x, y) = (q[0] - cx, q[1] - cy);
            [p.start[0] + c * x - s * y, p.start[1] + s * x + c * y]
        })
        .collect();
    let worst = edges.iter().map(|&(a, b)| dist(p.shape[a], p.shape[b])).fold(0.0, f64::max);
    let mut t = String::new();
    let w = &mut t;
    let _ = writeln!(w, "# {} — generated by", p.title);
    let _ = writeln!(
        w,
        "#   cargo run --release -p formation --example make_team -- {} > configs/{}.toml",
        p.name, p.name
    );
    let _ = writeln!(w, "# (crates/formation/examples/make_team.rs; edit the preset there, not this file).");
    let _ = writeln!(
        w,
        "# Not from the thesis: the multi-process runtime's scaling scenario ({n} agents). Edges: a\n\
         # Henneberg type-I construction, {} = 2n − 3 (minimally rigid), every robot added with two\n\
         # edges closing a triangle on an existing edge; longest edge {worst:.3}.",
        edges.len()
    );
    let _ = writeln!(w, "\n[scenario]\nname = \"{}\"\ntitle = \"{}\"\nmethod = \"penalty\"", p.name, p.title);
    let _ = writeln!(w, "\n[time]\ndt = 0.001\nt_final = {:?}\nintegrator = \"dp5\"", p.t_final);
    let _ = writeln!(w, "\n[target]\nposition = {:?}\ntolerance = {:?}", p.target, p.tolerance);
    let _ = writeln!(w, "\n[field]\n[[field.terms]]\nkind = \"navigation\"\nkappa = {:?}", p.kappa);
    let _ = writeln!(w, "workspace = {{ center = [0.0, 0.0], radius = {:?} }}\nobstacles = [", p.workspace);
    for (o, r) in &p.obstacles {
        let _ = writeln!(w, "  {{ center = {o:?}, radius = {r:?} }},");
    }
    let _ = writeln!(w, "]");
    let _ = writeln!(w, "\n[drive]\nmode = \"unit\"\nk_f = {:?}", p.k_f);
    let _ = writeln!(w, "\n[defaults]\nmass = 1.0\ndamping = 5.0\nmodel = \"point_dynamic\"");
    for (k, q) in pos.iter().enumerate() {
        let _ = writeln!(w, "\n[[robots]]\nname = \"R{k}\"\nposition = {q:?}");
    }
    let _ = writeln!(w, "\n[formation]\nedges = [");
    for &(a, b) in &edges {
        let _ = writeln!(w, "  {{ between = [\"R{a}\", \"R{b}\"], length = {:?} }},", dist(pos[a], pos[b]));
    }
    let _ = writeln!(w, "]");
    let _ = writeln!(w, "\n[methods.lagrange]\nsigma = 25.0\nbeta = 10.0");
    if n > 50 {
        let _ = writeln!(
            w,
            "# rcond(J M⁻¹ Jᵀ) (1-norm) of this {}-edge framework is 4e-6 at rest (condition number\n\
             # 2e5, harmless in double precision; it grows with the framework's size), below the\n\
             # default threshold 1e-5.\nrcond_min = 1e-8",
            edges.len()
        );
    }
    let _ = writeln!(w, "\n[methods.penalty]\nk_s = {:?}\nk_d = 0.0", p.k_s);
    let (a, b, c) = p.independent;
    let _ = writeln!(
        w,
        "\n[methods.projection]\nsigma = 10.0\n# The automatic choice of independent coordinates, re-picked when J_d's conditioning\n\
         # degrades. A fixed choice that also works for this motion: [\"R{a}.x\", \"R{a}.y\", \"R{b}.{c}\"]\n\
         # ({}).",
        p.comment
    );
    let _ = writeln!(w, "independent = \"auto\"");
    print!("{t}");
}
