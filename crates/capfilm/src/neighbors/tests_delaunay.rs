//! Delaunay tests: Euler counts on the torus, agreement with spade in an
//! open box, degenerate point sets.

use std::f64::consts::PI;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use spade::{DelaunayTriangulation, Point2, Triangulation as _};

use super::{delaunay, delaunay_with_info, Triangulation};
use crate::error::Error;
use crate::system::{Boundary, SimBox};

fn random_points(rng: &mut Pcg64, n: usize, side: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|_| [side * rng.random::<f64>(), side * rng.random::<f64>()])
        .collect()
}

fn periodic(side: f64) -> SimBox {
    SimBox::new(side, Boundary::Periodic)
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// Checks that hold for any triangulation in the output format.
fn check_format(t: &Triangulation, n: usize) {
    assert!(
        t.edges.windows(2).all(|w| w[0] < w[1]),
        "edges sorted, unique"
    );
    assert!(t.edges.iter().all(|e| e[0] < e[1] && (e[1] as usize) < n));
    assert!(
        t.triangles.windows(2).all(|w| w[0] <= w[1]),
        "triangles sorted"
    );
    assert!(t
        .triangles
        .iter()
        .all(|tr| tr[0] <= tr[1] && tr[0] <= tr[2] && (tr.iter().all(|&v| (v as usize) < n))));
}

#[test]
fn torus_euler_counts_small_n() {
    let mut rng = Pcg64::seed_from_u64(1);
    for n in 3..=50 {
        for _ in 0..3 {
            let p = random_points(&mut rng, n, 1.0);
            let (t, info) = delaunay_with_info(&p, &periodic(1.0)).unwrap();
            check_format(&t, n);
            assert_eq!(t.triangles.len(), 2 * n, "N={n} {info:?}");
            assert_eq!(info.tiling_edges, 3 * n, "N={n} {info:?}");
            assert_eq!(
                t.edges.len() + info.self_edges + info.repeated_pairs,
                3 * n,
                "N={n}"
            );
        }
    }
}

#[test]
fn torus_large_n_is_a_consistent_tiling() {
    let mut rng = Pcg64::seed_from_u64(2);
    let n = 2000;
    let side = 3.5e-5;
    let bbox = periodic(side);
    let p = random_points(&mut rng, n, side);
    let (t, info) = delaunay_with_info(&p, &bbox).unwrap();
    check_format(&t, n);
    assert!(info.is_simplicial(), "{info:?}");
    assert_eq!(t.triangles.len(), 2 * n);
    assert_eq!(t.edges.len(), 3 * n);
    // Every edge borders exactly two triangles; triangles are counter-
    // clockwise, tile the box area exactly and close a full 2π fan around
    // every particle (minimum-image vectors).
    let mut uses = vec![0u32; t.edges.len()];
    let mut angle = vec![0.0; n];
    let mut area = 0.0;
    for tr in &t.triangles {
        for k in 0..3 {
            let (a, b, c) = (tr[k], tr[(k + 1) % 3], tr[(k + 2) % 3]);
            uses[t.edge_index(a, b).unwrap()] += 1;
            let u = bbox.delta(p[a as usize], p[b as usize]);
            let v = bbox.delta(p[a as usize], p[c as usize]);
            angle[a as usize] += cross(u, v).atan2(u[0] * v[0] + u[1] * v[1]);
            if k == 0 {
                assert!(cross(u, v) > 0.0, "counter-clockwise");
                area += 0.5 * cross(u, v);
            }
        }
    }
    assert!(uses.iter().all(|&u| u == 2));
    assert!(angle.iter().all(|a| (a - 2.0 * PI).abs() < 1e-9));
    assert!((area / (side * side) - 1.0).abs() < 1e-12);
}

#[test]
fn periodic_result_is_translation_invariant() {
    let mut rng = Pcg64::seed_from_u64(3);
    let bbox = periodic(1.0);
    for n in [5, 40, 500] {
        let p = random_points(&mut rng, n, 1.0);
        let t0 = delaunay(&p, &bbox).unwrap();
        for shift in [[0.31, 0.77], [-2.5, 0.05], [0.999, -0.999]] {
            let q: Vec<[f64; 2]> = p
                .iter()
                .map(|a| [a[0] + shift[0], a[1] + shift[1]])
                .collect();
            let t1 = delaunay(&q, &bbox).unwrap();
            assert_eq!(t0.edges, t1.edges, "N={n} shift={shift:?}");
            assert_eq!(t0.triangles, t1.triangles, "N={n} shift={shift:?}");
        }
    }
}

#[test]
fn margin_grows_when_the_first_one_is_too_thin() {
    // All particles in the central 20 % of the box: the first margin (3 mean
    // spacings) holds no ghosts, the coverage check must enlarge it.
    let mut rng = Pcg64::seed_from_u64(4);
    let n = 2000;
    let p: Vec<[f64; 2]> = random_points(&mut rng, n, 0.2)
        .into_iter()
        .map(|a| [a[0] + 0.4, a[1] + 0.4])
        .collect();
    let (t, info) = delaunay_with_info(&p, &periodic(1.0)).unwrap();
    assert!(
        info.attempts > 1 && info.margin > 3.0 / (n as f64).sqrt(),
        "{info:?}"
    );
    assert_eq!(t.triangles.len(), 2 * n);
    assert_eq!(info.tiling_edges, 3 * n);
}

#[test]
fn open_box_matches_spade() {
    let mut rng = Pcg64::seed_from_u64(5);
    for n in [3, 10, 100, 1000] {
        let p = random_points(&mut rng, n, 2.0e-6);
        let t = delaunay(&p, &SimBox::new(1.0e-6, Boundary::Open)).unwrap();
        check_format(&t, n);
        let mut reference: DelaunayTriangulation<Point2<f64>> = DelaunayTriangulation::new();
        for a in &p {
            reference.insert(Point2::new(a[0], a[1])).unwrap();
        }
        let mut edges: Vec<[u32; 2]> = reference
            .undirected_edges()
            .map(|e| {
                let [a, b] = e.vertices().map(|v| v.fix().index() as u32);
                [a.min(b), a.max(b)]
            })
            .collect();
        edges.sort_unstable();
        assert_eq!(t.edges, edges);
        let mut tris: Vec<[u32; 3]> = reference
            .inner_faces()
            .map(|f| {
                let v = f.vertices().map(|v| v.fix().index() as u32);
                let k = (0..3).min_by_key(|&k| v[k]).unwrap();
                [v[k], v[(k + 1) % 3], v[(k + 2) % 3]]
            })
            .collect();
        tris.sort_unstable();
        assert_eq!(t.triangles, tris);
    }
}

#[test]
fn tiny_and_collinear_sets() {
    for boundary in [Boundary::Open, Boundary::Periodic] {
        let bbox = SimBox::new(1.0, boundary);
        let t = delaunay(&[], &bbox).unwrap();
        assert!(t.edges.is_empty() && t.triangles.is_empty());
        let t = delaunay(&[[0.5, 0.5]], &bbox).unwrap();
        assert!(t.edges.is_empty());
        let t = delaunay(&[[0.2, 0.3], [0.6, 0.7]], &bbox).unwrap();
        assert_eq!(t.edges, vec![[0, 1]]);
        let t = delaunay(&[[0.2, 0.3], [0.6, 0.7], [0.5, 0.1]], &bbox).unwrap();
        check_format(&t, 3);
    }
    // Open: N = 1, 2, 3 give 0, 0, 1 triangles.
    let open = SimBox::new(1.0, Boundary::Open);
    assert!(delaunay(&[[0.5, 0.5]], &open).unwrap().triangles.is_empty());
    let t = delaunay(&[[0.2, 0.3], [0.6, 0.7], [0.5, 0.1]], &open).unwrap();
    assert_eq!(t.triangles, vec![[0, 2, 1]]);
    // Collinear (open, exactly representable): no triangles, consecutive
    // points joined. Sorted along the line: 1, 4, 2, 0, 3.
    let line: Vec<[f64; 2]> = [0.75, 0.125, 0.5, 0.875, 0.25]
        .iter()
        .map(|&s| [s, 2.0 * s - 0.25])
        .collect();
    let t = delaunay(&line, &open).unwrap();
    assert!(t.triangles.is_empty());
    assert_eq!(t.edges, vec![[0, 2], [0, 3], [1, 4], [2, 4]]);
    // Collinear (periodic): a row and its images; cocircular, must not fail.
    let t = delaunay(
        &line.iter().map(|a| [a[0], 0.5]).collect::<Vec<_>>(),
        &periodic(1.0),
    );
    let t = t.unwrap();
    check_format(&t, 5);
    assert!(!t.triangles.is_empty());
}

#[test]
fn duplicates_and_non_finite_positions_are_clear_errors() {
    for boundary in [Boundary::Open, Boundary::Periodic] {
        let bbox = SimBox::new(1.0, boundary);
        let p = [[0.1, 0.2], [0.5, 0.5], [0.3, 0.9], [0.5, 0.5]];
        match delaunay(&p, &bbox) {
            Err(Error::Geometry(m)) => assert!(m.contains("particles 1 and 3"), "{m}"),
            other => panic!("expected a geometry error, got {other:?}"),
        }
        let p = [[0.1, 0.2], [f64::NAN, 0.5], [0.3, 0.9]];
        assert!(matches!(delaunay(&p, &bbox), Err(Error::Geometry(m)) if m.contains("particle 1")));
    }
    // Periodic images of one another are duplicates too.
    let p = [[0.1, 0.2], [1.1, -0.8], [0.3, 0.9], [0.7, 0.4]];
    assert!(matches!(
        delaunay(&p, &periodic(1.0)),
        Err(Error::Geometry(_))
    ));
    assert!(delaunay(&p, &SimBox::new(1.0, Boundary::Open)).is_ok());
    assert!(delaunay(&p, &periodic(0.0)).is_err());
}

#[test]
fn points_on_and_beyond_the_box_edge() {
    let mut rng = Pcg64::seed_from_u64(6);
    let side = 1.0;
    let mut p = random_points(&mut rng, 60, side);
    p.extend_from_slice(&[
        [0.0, 0.37],
        [0.52, side],
        [side, 0.81],
        [-1e-17, 0.11],
        [0.64, -0.0],
        [1e-300, 0.93],
    ]);
    let n = p.len();
    let bbox = periodic(side);
    let (t, info) = delaunay_with_info(&p, &bbox).unwrap();
    assert_eq!(t.triangles.len(), 2 * n, "{info:?}");
    assert_eq!(info.tiling_edges, 3 * n);
    let wrapped: Vec<[f64; 2]> = p.iter().map(|&a| bbox.wrap(a)).collect();
    assert_eq!(delaunay(&wrapped, &bbox).unwrap(), t);
}
