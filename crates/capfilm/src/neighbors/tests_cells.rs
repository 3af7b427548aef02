//! Cell-list tests against the O(N²) brute force.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use super::{pairs_within, CellList};
use crate::system::{Boundary, SimBox};

fn brute(p: &[[f64; 2]], r: &[f64], bbox: &SimBox, gap: f64) -> Vec<[u32; 2]> {
    let mut out = Vec::new();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let d = bbox.delta(p[i], p[j]);
            let c = r[i] + r[j] + gap;
            if c > 0.0 && d[0] * d[0] + d[1] * d[1] < c * c {
                out.push([i as u32, j as u32]);
            }
        }
    }
    out
}

fn random_set(rng: &mut Pcg64, n: usize, side: f64, spill: f64) -> Vec<[f64; 2]> {
    // Points in [-spill, side + spill)²: unwrapped, as during a run.
    (0..n)
        .map(|_| {
            [
                rng.random_range(-spill..side + spill),
                rng.random_range(-spill..side + spill),
            ]
        })
        .collect()
}

#[test]
fn matches_brute_force_mono_and_mixed() {
    let mut rng = Pcg64::seed_from_u64(11);
    for boundary in [Boundary::Periodic, Boundary::Open] {
        for &(n, side, mixed) in &[(500, 1.0, false), (500, 1.0, true), (1500, 3.0, true)] {
            let bbox = SimBox::new(side, boundary);
            let p = random_set(&mut rng, n, side, 0.1 * side);
            let r: Vec<f64> = (0..n)
                .map(|k| if mixed && k % 3 == 0 { 0.03 } else { 0.02 })
                .collect();
            for gap in [0.0, 0.01, 0.05] {
                let got = pairs_within(&p, &r, &bbox, gap);
                let want = brute(&p, &r, &bbox, gap);
                assert!(!want.is_empty());
                assert_eq!(got, want, "{boundary:?} n={n} side={side} gap={gap}");
            }
        }
    }
}

#[test]
fn tiny_grids_do_not_double_count() {
    // Cut-off comparable to the box: 1, 2 and 3 cells per side.
    let mut rng = Pcg64::seed_from_u64(12);
    for boundary in [Boundary::Periodic, Boundary::Open] {
        for &rad in &[0.3, 0.2, 0.14] {
            let bbox = SimBox::new(1.0, boundary);
            let p = random_set(&mut rng, 60, 1.0, 0.0);
            let r = vec![rad; p.len()];
            let cl = CellList::new(&p, &bbox, 2.0 * rad);
            let dims = cl.dims();
            assert!(dims[0] <= 3 && dims[1] <= 3, "{dims:?}");
            let mut got = Vec::new();
            cl.pairs_within(&r, 0.0, &mut got);
            assert_eq!(got, brute(&p, &r, &bbox, 0.0), "{boundary:?} R={rad}");
        }
    }
}

#[test]
fn cell_counts_follow_the_cutoff() {
    let p = [[0.1, 0.1], [0.9, 0.9]];
    let bbox = SimBox::new(1.0, Boundary::Periodic);
    assert_eq!(CellList::new(&p, &bbox, 0.4).dims(), [2, 2]);
    assert_eq!(CellList::new(&p, &bbox, 0.5).dims(), [1, 1]);
    assert_eq!(CellList::new(&p, &bbox, 2.0).dims(), [1, 1]);
    // Periodic: the pair is 0.2·√2 apart through the corner.
    assert_eq!(pairs_within(&p, &[0.15, 0.15], &bbox, 0.0), vec![[0, 1]]);
    let open = SimBox::new(1.0, Boundary::Open);
    assert!(pairs_within(&p, &[0.15, 0.15], &open, 0.0).is_empty());
}

#[test]
fn rebuild_and_visitor_give_vectors_and_distances() {
    let mut rng = Pcg64::seed_from_u64(13);
    let bbox = SimBox::new(2.0, Boundary::Periodic);
    let p = random_set(&mut rng, 400, 2.0, 0.5);
    let mut cl = CellList::new(&p[..10], &bbox, 0.2);
    cl.rebuild(&p);
    let mut seen = Vec::new();
    cl.for_each_pair(|i, j, d, r2| {
        let want = bbox.delta(p[i as usize], p[j as usize]);
        assert!((d[0] - want[0]).abs() < 1e-12 && (d[1] - want[1]).abs() < 1e-12);
        assert!((r2 - (want[0] * want[0] + want[1] * want[1])).abs() < 1e-12);
        seen.push([i, j]);
    });
    seen.sort_unstable();
    assert_eq!(seen, brute(&p, &vec![0.1; p.len()], &bbox, 0.0));
}

#[test]
fn degenerate_inputs_do_not_panic() {
    let bbox = SimBox::new(1.0, Boundary::Periodic);
    assert!(pairs_within(&[], &[], &bbox, 0.1).is_empty());
    assert!(pairs_within(&[[0.5, 0.5]], &[0.1], &bbox, 0.1).is_empty());
    // Non-positive cut-off, NaN and infinite positions.
    assert!(pairs_within(&[[0.5, 0.5], [0.5, 0.5]], &[0.1, 0.1], &bbox, -0.3).is_empty());
    let p = [
        [f64::NAN, 0.5],
        [0.5, 0.5],
        [f64::INFINITY, 0.5],
        [0.55, 0.5],
    ];
    for b in [bbox, SimBox::new(1.0, Boundary::Open)] {
        assert_eq!(pairs_within(&p, &[0.1; 4], &b, 0.0), vec![[1, 3]]);
    }
    // Coincident points pair (distance 0 < cut-off).
    assert_eq!(
        pairs_within(&[[0.2, 0.2], [0.2, 0.2]], &[0.1, 0.1], &bbox, 0.0),
        vec![[0, 1]]
    );
    // A far outlier in an open box: cells stay capped, result exact.
    let p = [[0.0, 0.0], [0.1, 0.0], [1e12, 0.0]];
    let open = SimBox::new(1.0, Boundary::Open);
    assert_eq!(pairs_within(&p, &[0.06; 3], &open, 0.0), vec![[0, 1]]);
}
