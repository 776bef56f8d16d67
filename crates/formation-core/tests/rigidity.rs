//! Rigidity verdicts on graphs whose answer is known, the rigidity matrix at special and generic
//! positions, and properties of the Henneberg construction and of the suggested completions.

use formation_core::formation::rigidity::{analyze, henneberg, rigidity_rank, Verdict, SIN_MIN};
use formation_core::Vec2;
use proptest::prelude::*;

fn pts(xy: &[(f64, f64)]) -> Vec<Vec2> {
    xy.iter().map(|&(x, y)| Vec2::new(x, y)).collect()
}

/// Points in general position (no three on a line, nothing symmetric).
fn generic(n: usize) -> Vec<Vec2> {
    (0..n)
        .map(|k| {
            let t = k as f64;
            Vec2::new((1.7 * t + 0.3).sin() * 3.0 + 0.11 * t, (2.3 * t + 1.1).cos() * 2.0 + 0.07 * t * t)
        })
        .collect()
}

#[test]
fn triangle_is_rigid() {
    let p = generic(3);
    let r = analyze(3, &[(0, 1), (1, 2), (2, 0)], Some(&p)).unwrap();
    assert_eq!(r.verdict(), Verdict::Rigid);
    assert_eq!(r.is_infinitesimally_rigid(), Some(true));
    assert!(r.suggested.is_empty());
}

#[test]
fn square_is_flexible_by_one_and_a_diagonal_completes_it() {
    let p = pts(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
    let sq = [(0, 1), (1, 2), (2, 3), (3, 0)];
    let r = analyze(4, &sq, Some(&p)).unwrap();
    assert_eq!(r.verdict(), Verdict::Flexible { dof: 1 });
    assert_eq!(r.is_infinitesimally_rigid(), Some(false));
    // The only candidates are the two diagonals, equally long: the first in index order.
    assert_eq!(r.suggested, vec![(0, 2)]);
    let with = [sq.as_slice(), &[(0, 2)]].concat();
    let r = analyze(4, &with, Some(&p)).unwrap();
    assert_eq!(r.verdict(), Verdict::Rigid);
    assert_eq!(r.is_infinitesimally_rigid(), Some(true));
}

#[test]
fn k4_is_rigid_with_one_redundant_edge_held_by_the_other_five() {
    let p = pts(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
    let k4 = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2), (1, 3)];
    let r = analyze(4, &k4, Some(&p)).unwrap();
    assert_eq!(r.verdict(), Verdict::RigidWithRedundant { redundant: 1 });
    assert_eq!(r.redundant.len(), 1);
    assert_eq!(r.redundant[0].edge, 5);
    assert_eq!(r.redundant[0].held_by, vec![0, 1, 2, 3, 4]);
    assert_eq!(r.independent, vec![0, 1, 2, 3, 4]);
    let text = r.to_string();
    assert!(
        text.contains("edge 5 (1–3) is redundant: 1 and 3 are already held rigidly by edges 0–4"),
        "{text}"
    );
}

#[test]
fn redundant_edge_names_only_its_rigid_block() {
    // Triangle 0-1-2, triangle 3-4-5, a repeat of 0–1, and a bar 2–3 joining the triangles.
    let e = [(0, 1), (1, 2), (2, 0), (3, 4), (4, 5), (5, 3), (1, 0), (2, 3)];
    let r = analyze(6, &e, None).unwrap();
    assert_eq!(r.redundant.len(), 1);
    assert_eq!(r.redundant[0].edge, 6);
    assert_eq!(r.redundant[0].held_by, vec![0, 1, 2]);
    assert_eq!(r.verdict(), Verdict::FlexibleWithRedundant { dof: 2, redundant: 1 });
}

#[test]
fn two_triangles_sharing_a_vertex_are_flexible_by_one() {
    let p = generic(5);
    let e = [(0, 1), (1, 2), (2, 0), (2, 3), (3, 4), (4, 2)];
    let r = analyze(5, &e, Some(&p)).unwrap();
    assert_eq!(r.verdict(), Verdict::Flexible { dof: 1 });
    assert!(r.redundant.is_empty());
    assert_eq!(r.infinitesimal.unwrap().rank, 6);
    assert_eq!(r.suggested.len(), 1);
    let (i, j) = r.suggested[0];
    assert!((i < 2 && j > 2) || (j < 2 && i > 2), "must bridge the hinge at 2: {i}–{j}");
    let with = [e.as_slice(), &r.suggested].concat();
    assert_eq!(analyze(5, &with, Some(&p)).unwrap().verdict(), Verdict::Rigid);
}

#[test]
fn k33_on_generic_points_is_rigid_with_nine_edges() {
    let p = generic(6);
    let e: Vec<(usize, usize)> = (0..3).flat_map(|i| (3..6).map(move |j| (i, j))).collect();
    assert_eq!(e.len(), 9);
    let r = analyze(6, &e, Some(&p)).unwrap();
    assert_eq!(r.verdict(), Verdict::Rigid);
    assert_eq!(r.is_infinitesimally_rigid(), Some(true));
}

#[test]
fn k33_on_a_conic_is_not_infinitesimally_rigid() {
    // Bolker–Roth: K3,3 is infinitesimally flexible exactly when its six points lie on a conic.
    let p: Vec<Vec2> =
        [0.1, 0.9, 2.0, 2.9, 4.1, 5.3].iter().map(|&a: &f64| Vec2::new(a.cos(), a.sin())).collect();
    let e: Vec<(usize, usize)> = (0..3).flat_map(|i| (3..6).map(move |j| (i, j))).collect();
    let r = analyze(6, &e, Some(&p)).unwrap();
    assert_eq!(r.verdict(), Verdict::Rigid);
    assert_eq!(r.infinitesimal.unwrap().rank, 8);
}

#[test]
fn redundant_here_and_missing_there_is_caught_although_m_equals_2n_minus_3() {
    // K4 on 0..4 (one redundant) and robot 4 hanging on a single edge: 7 = 2·5 − 3 edges.
    let p = generic(5);
    let e = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2), (1, 3), (3, 4)];
    assert_eq!(e.len(), 2 * 5 - 3);
    let r = analyze(5, &e, Some(&p)).unwrap();
    assert_eq!(r.verdict(), Verdict::FlexibleWithRedundant { dof: 1, redundant: 1 });
    assert_eq!(r.redundant[0].edge, 5);
    let inf = r.infinitesimal.unwrap();
    assert_eq!((inf.rank, inf.full), (6, 7));
    assert_eq!(r.suggested.len(), 1);
    assert!(r.suggested[0].0 == 4 || r.suggested[0].1 == 4);
}

#[test]
fn collinear_triangle_is_laman_rigid_but_not_infinitesimally() {
    let p = pts(&[(0.0, 0.0), (1.0, 0.0), (3.0, 0.0)]);
    let r = analyze(3, &[(0, 1), (1, 2), (0, 2)], Some(&p)).unwrap();
    assert_eq!(r.verdict(), Verdict::Rigid);
    let inf = r.infinitesimal.unwrap();
    assert_eq!((inf.rank, inf.full), (2, 3));
    assert!(r.to_string().contains("not infinitesimally rigid"), "{r}");
    // Lift the middle robot by 1e-3: rigid again, with a small pivot ratio.
    let q = pts(&[(0.0, 0.0), (1.0, 1e-3), (3.0, 0.0)]);
    let inf = rigidity_rank(&q, &[(0, 1), (1, 2), (0, 2)]).unwrap();
    assert_eq!(inf.rank, 3);
    assert!(inf.pivot_ratio < 1e-2, "{}", inf.pivot_ratio);
}

#[test]
fn edge_lists_are_written_as_ranges_and_long_ones_counted() {
    use formation_core::formation::rigidity::edge_ranges;
    assert_eq!(edge_ranges(&[0, 1, 2, 4, 6, 7]), "0–2, 4, 6, 7");
    let long: Vec<usize> = (0..40).map(|k| 3 * k).collect();
    assert_eq!(edge_ranges(&long), "0, 3, 6, 9, 12, 15, 18, 21, 24, 27, 30, …, 117 (40 edges)");
}

#[test]
fn malformed_edges_are_errors() {
    assert!(analyze(3, &[(0, 3)], None).is_err());
    assert!(analyze(3, &[(1, 1)], None).is_err());
    assert!(analyze(3, &[(0, 1)], Some(&generic(2))).is_err());
}

#[test]
fn henneberg_rejects_shapes_without_a_rigid_framework() {
    assert!(henneberg(&pts(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (5.0, 0.0)])).is_err());
    assert!(henneberg(&pts(&[(0.0, 0.0), (1.0, 1.0), (0.0, 0.0)])).is_err());
    assert!(henneberg(&pts(&[(0.0, f64::NAN), (1.0, 1.0), (0.0, 2.0)])).is_err());
}

#[test]
fn henneberg_bridges_far_clusters() {
    // Two tight triangles 100 apart: the bridge is ill-conditioned but still rigid.
    let mut p = pts(&[(0.0, 0.0), (1.0, 0.0), (0.5, 0.8)]);
    p.extend(pts(&[(100.0, 0.0), (101.0, 0.0), (100.5, 0.8)]));
    let h = henneberg(&p).unwrap();
    assert_eq!(h.edges.len(), 9);
    let r = analyze(6, &h.edges, Some(&p)).unwrap();
    assert_eq!(r.verdict(), Verdict::Rigid);
    assert_eq!(r.is_infinitesimally_rigid(), Some(true));
    assert!(h.worst_sin < SIN_MIN);
}

/// Random graphs at random positions: the pebble game's count equals the rigidity matrix's rank
/// (generic positions realize the generic rank).
#[test]
fn pebble_count_equals_rank_at_random_positions() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    for _ in 0..300 {
        let n = 2 + (next() % 12) as usize;
        let p: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new((next() % 10_000) as f64 / 997.0, (next() % 10_000) as f64 / 1009.0))
            .collect();
        let m = (next() % (3 * n as u64)) as usize;
        let e: Vec<(usize, usize)> =
            (0..m).map(|_| (next() as usize % n, next() as usize % n)).filter(|(i, j)| i != j).collect();
        let r = analyze(n, &e, Some(&p)).unwrap();
        assert_eq!(r.independent.len(), r.infinitesimal.unwrap().rank, "n {n}, edges {e:?}");
        // Every redundant edge's witness is a rigid block containing both its ends.
        for red in &r.redundant {
            let block: Vec<(usize, usize)> = red.held_by.iter().map(|&k| e[k]).collect();
            let mut verts: Vec<usize> = block.iter().flat_map(|&(i, j)| [i, j]).collect();
            verts.sort_unstable();
            verts.dedup();
            let (i, j) = e[red.edge];
            assert!(verts.contains(&i) && verts.contains(&j));
            assert!(red.held_by.iter().all(|&k| k < red.edge && r.independent.contains(&k)));
            assert_eq!(block.len(), 2 * verts.len() - 3, "witness of edge {} is not tight", red.edge);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn henneberg_on_random_shapes_is_minimally_and_infinitesimally_rigid(
        n in 3usize..=60,
        raw in prop::collection::vec(-10.0..10.0f64, 120),
    ) {
        let p: Vec<Vec2> = (0..n).map(|k| Vec2::new(raw[2 * k], raw[2 * k + 1])).collect();
        let h = henneberg(&p).unwrap();
        prop_assert_eq!(h.edges.len(), 2 * n - 3);
        let r = analyze(n, &h.edges, Some(&p)).unwrap();
        prop_assert_eq!(r.verdict(), Verdict::Rigid);
        let inf = r.infinitesimal.unwrap();
        prop_assert_eq!(inf.rank, 2 * n - 3);
    }

    #[test]
    fn henneberg_on_a_unit_grid_uses_no_edge_longer_than_the_diagonal(
        rows in 1usize..8,
        cols in 2usize..9,
        angle in 0.0..std::f64::consts::PI,
        shift in prop::collection::vec(-50.0..50.0f64, 2),
    ) {
        prop_assume!(rows * cols >= 3 && rows >= 2);
        let (c, s) = (angle.cos(), angle.sin());
        let p: Vec<Vec2> = (0..rows * cols)
            .map(|k| {
                let (x, y) = ((k % cols) as f64, (k / cols) as f64);
                Vec2::new(c * x - s * y + shift[0], s * x + c * y + shift[1])
            })
            .collect();
        let h = henneberg(&p).unwrap();
        let n = p.len();
        prop_assert_eq!(h.edges.len(), 2 * n - 3);
        for &(i, j) in &h.edges {
            prop_assert!((p[i] - p[j]).norm() <= 2f64.sqrt() + 1e-9, "{}–{} is {}", i, j, (p[i] - p[j]).norm());
        }
        prop_assert!(h.worst_sin >= SIN_MIN);
        prop_assert_eq!(analyze(n, &h.edges, Some(&p)).unwrap().is_infinitesimally_rigid(), Some(true));
    }

    #[test]
    fn suggested_edges_complete_a_random_flexible_graph(
        n in 3usize..30,
        raw in prop::collection::vec(-10.0..10.0f64, 60),
        picks in prop::collection::vec((0usize..30, 0usize..30), 0..50),
    ) {
        let p: Vec<Vec2> = (0..n).map(|k| Vec2::new(raw[2 * k], raw[2 * k + 1])).collect();
        let e: Vec<(usize, usize)> = picks.iter().map(|&(i, j)| (i % n, j % n)).filter(|(i, j)| i != j).collect();
        let r = analyze(n, &e, Some(&p)).unwrap();
        prop_assert_eq!(r.suggested.len(), r.missing_dof);
        let with = [e.as_slice(), &r.suggested].concat();
        let r2 = analyze(n, &with, Some(&p)).unwrap();
        prop_assert!(r2.is_rigid());
        prop_assert_eq!(r2.redundant.len(), r.redundant.len());
        // None repeats a given pair (a repeat is never independent).
        for s in &r.suggested {
            prop_assert!(!e.iter().any(|&(i, j)| (i, j) == *s || (j, i) == *s));
        }
    }
}
