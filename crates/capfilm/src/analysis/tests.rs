//! Structure measures on configurations whose answers are derived by hand
//! (docs/DESIGN.md §5): hexagonal and square lattices, hard-core Poisson sets.

use std::f64::consts::PI;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use super::*;
use crate::neighbors::{delaunay, delaunay_with_info};
use crate::system::{Boundary, SimBox};

const R: f64 = 100e-9;
const EPS: f64 = 0.05;

/// Triangular lattice of `nx` × `ny` rows (odd rows offset by a/2),
/// x spacing `a`, row spacing `h`.
fn hex_lattice(nx: usize, ny: usize, a: f64, h: f64, origin: [f64; 2]) -> Vec<[f64; 2]> {
    let mut p = Vec::with_capacity(nx * ny);
    for r in 0..ny {
        for j in 0..nx {
            let x = origin[0] + j as f64 * a + if r % 2 == 1 { 0.5 * a } else { 0.0 };
            p.push([x, origin[1] + r as f64 * h]);
        }
    }
    p
}

/// Uniform random points with no two centres closer than
/// `factor` (R_i + R_j) (random sequential addition).
fn hard_core_set(rng: &mut Pcg64, radii: &[f64], bbox: &SimBox, factor: f64) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = Vec::with_capacity(radii.len());
    for &ri in radii {
        loop {
            let c = [
                bbox.side * rng.random::<f64>(),
                bbox.side * rng.random::<f64>(),
            ];
            let free = p.iter().zip(radii).all(|(q, &rj)| {
                let d = bbox.delta(c, *q);
                d[0].hypot(d[1]) >= factor * (ri + rj)
            });
            if free {
                p.push(c);
                break;
            }
        }
    }
    p
}

/// |mean over bins − 1| < 4σ of the mean and every bin within 5σ, with
/// σ_k = 1/√E_k from the expected count E_k = pairs · shell_k / A of
/// uncorrelated points (on the torus pair indicators are pairwise
/// independent, so counts are binomial). Only bins with r_k ≥ `r_from`.
fn assert_flat(g: &[f64], pairs: f64, dr: f64, area: f64, r_from: f64, label: &str) {
    let (mut sum, mut var, mut bins) = (0.0, 0.0, 0.0);
    for (k, &gk) in g.iter().enumerate() {
        let r = k as f64 * dr;
        if r < r_from {
            continue;
        }
        let expected = pairs * PI * (dr * dr + 2.0 * r * dr) / area;
        let sigma = 1.0 / expected.sqrt();
        assert!(
            (gk - 1.0).abs() < 5.0 * sigma,
            "{label}: bin {k} g = {gk}, σ = {sigma}"
        );
        sum += gk;
        var += sigma * sigma;
        bins += 1.0;
    }
    assert!(bins >= 10.0);
    let (mean, sigma_mean) = (sum / bins, var.sqrt() / bins);
    assert!(
        (mean - 1.0).abs() < 4.0 * sigma_mean,
        "{label}: mean g = {mean}, σ = {sigma_mean}"
    );
}

#[test]
fn periodic_hexagonal_lattice() {
    // A triangular lattice cannot fill a square box exactly (√3 is
    // irrational): 26 columns at a = 2R and 30 rows at h = side/30 make the
    // row spacing 1.00074 × (√3/2) a; the oblique neighbours sit at
    // √(a²/4 + h²), still bonds.
    let (nx, ny) = (26, 30);
    let a = 2.0 * R;
    let side = nx as f64 * a;
    let h = side / ny as f64;
    let bbox = SimBox::new(side, Boundary::Periodic);
    let p = hex_lattice(nx, ny, a, h, [0.3 * a, 0.2 * h]);
    let n = p.len();
    let oblique = (0.25 * a * a + h * h).sqrt();
    assert!(oblique <= (1.0 + EPS) * 2.0 * R && oblique >= a);
    // Second shell (≥ 2h) is not bonded.
    assert!(2.0 * h > (1.0 + EPS) * 2.0 * R);
    let (tri, info) = delaunay_with_info(&p, &bbox).unwrap();
    assert!(info.is_simplicial());
    assert_eq!((tri.triangles.len(), tri.edges.len()), (2 * n, 3 * n));
    let s = measure(&p, &vec![R; n], &vec![0; n], &bbox, &tri, EPS).unwrap();
    assert_eq!(s.iof, 1.0);
    assert_eq!(s.bonded_triangles, 2 * n);
    assert_eq!(s.nbl, 0.0);
    assert_eq!(s.coordination_counts, [vec![0; 6], vec![n]].concat());
    assert_eq!(s.mean_coordination, 6.0);
    assert_eq!((s.n_clusters, s.largest_cluster), (1, n));
    // Neighbours at 0, π, ±θ0, π ± θ0 with θ0 = atan(h / (a/2)):
    // ψ6_i = (2 + 4 cos 6θ0) / 6 for every particle (= 1 if h = √3 a/2).
    let theta0 = h.atan2(0.5 * a);
    let expect = (2.0 + 4.0 * (6.0 * theta0).cos()) / 6.0;
    assert!(1.0 - expect < 1e-5);
    assert!((s.psi6 - expect).abs() < 1e-12 && (s.psi6_local - expect).abs() < 1e-12);
}

#[test]
fn square_lattice() {
    let m = 20;
    let a = 2.0 * R;
    let bbox = SimBox::new(m as f64 * a, Boundary::Periodic);
    let exact: Vec<[f64; 2]> = (0..m * m)
        .map(|k| [(k % m) as f64 * a, (k / m) as f64 * a])
        .collect();
    let n = exact.len();
    // Perturbed by 1e-9 relative (general position) and exact (cocircular
    // quadrilaterals, spade's tie-break): IOF = 0 either way, since every
    // triangle of a square lattice has a diagonal 2√2 R > (1 + ε) 2R.
    let mut rng = Pcg64::seed_from_u64(21);
    let perturbed: Vec<[f64; 2]> = exact
        .iter()
        .map(|q| {
            [
                q[0] + 1e-9 * a * rng.random_range(-1.0..1.0),
                q[1] + 1e-9 * a * rng.random_range(-1.0..1.0),
            ]
        })
        .collect();
    assert!(2.0 * 2f64.sqrt() * R > (1.0 + EPS) * 2.0 * R);
    for (p, general) in [(&perturbed, true), (&exact, false)] {
        let tri = delaunay(p, &bbox).unwrap();
        if general {
            assert_eq!((tri.triangles.len(), tri.edges.len()), (2 * n, 3 * n));
        }
        assert!(!tri.triangles.is_empty());
        let s = measure(p, &vec![R; n], &vec![0; n], &bbox, &tri, EPS).unwrap();
        assert_eq!(s.iof, 0.0);
        assert_eq!(s.bonded_triangles, 0);
        // k = 4 for all: NBL = (6 − 4) N / (6 N) = 1/3.
        assert_eq!(s.coordination_counts, [vec![0; 4], vec![n]].concat());
        assert!((s.nbl - 1.0 / 3.0).abs() < 1e-15);
        assert_eq!(s.mean_coordination, 4.0);
        assert_eq!((s.n_clusters, s.largest_cluster), (1, n));
    }
}

#[test]
fn open_hexagonal_patch() {
    let (nx, ny) = (20, 16);
    let a = 2.0 * R;
    let h = 3f64.sqrt() * R;
    let bbox = SimBox::new(1e-5, Boundary::Open);
    let p = hex_lattice(nx, ny, a, h, [1e-6, 1e-6]);
    let n = p.len();
    let tri = delaunay(&p, &bbox).unwrap();
    let s = measure(&p, &vec![R; n], &vec![0; n], &bbox, &tri, EPS).unwrap();
    let b = bonds(&p, &vec![R; n], &bbox, EPS);
    let k = coordination(n, &b);
    let interior = |i: usize| {
        let (r, j) = (i / nx, i % nx);
        r > 0 && r + 1 < ny && j > 0 && j + 1 < nx
    };
    assert!((0..n).filter(|&i| interior(i)).all(|i| k[i] == 6));
    // The star of an interior particle is its 6 lattice triangles: bonded.
    for t in &tri.triangles {
        if t.iter().any(|&v| interior(v as usize)) {
            assert_eq!(
                bonded_triangles(&single(*t), &p, &vec![R; n], &bbox, EPS),
                1
            );
        }
    }
    // Each strip between two rows holds 2 nx − 2 lattice triangles; the hull
    // notches (edges 2h > (1 + ε) 2R) are not bonded.
    let lattice = (ny - 1) * (2 * nx - 2);
    assert_eq!(s.bonded_triangles, lattice);
    assert!(s.n_triangles > lattice);
    assert!((s.iof - lattice as f64 / s.n_triangles as f64).abs() < 1e-15 && s.iof < 1.0);
    assert_eq!((s.n_clusters, s.largest_cluster), (1, n));
    // Perfect orientation everywhere: |ψ6_i| = 1 for every particle with
    // the full star; boundary ones lower the local mean below 1.
    assert!(s.psi6 > 0.5 && s.psi6 <= s.psi6_local + 1e-15 && s.psi6_local < 1.0);
}

fn single(t: [u32; 3]) -> crate::neighbors::Triangulation {
    crate::neighbors::Triangulation {
        edges: Vec::new(),
        triangles: vec![t],
    }
}

#[test]
fn poisson_set_without_contacts() {
    let n = 2000;
    let coverage = 0.01;
    let side = (n as f64 * PI * R * R / coverage).sqrt();
    let bbox = SimBox::new(side, Boundary::Periodic);
    let radii = vec![R; n];
    let mut rng = Pcg64::seed_from_u64(31);
    // Hard core at 1.5 (1 + ε) 2R: no bonds by construction.
    let p = hard_core_set(&mut rng, &radii, &bbox, 1.5 * (1.0 + EPS));
    let tri = delaunay(&p, &bbox).unwrap();
    let s = measure(&p, &radii, &vec![0; n], &bbox, &tri, EPS).unwrap();
    assert_eq!((s.n_bonds, s.bonded_triangles), (0, 0));
    assert_eq!(s.iof, 0.0);
    assert_eq!(s.nbl, 1.0);
    assert_eq!((s.n_clusters, s.largest_cluster), (n, 1));
    let n_bins = 60;
    let g = rdf(&p, &radii, &vec![0; n], &bbox, default_r_max(&bbox), n_bins).unwrap();
    assert!((g.mean_diameter / (2.0 * R) - 1.0).abs() < 1e-12);
    assert!(g.partial.is_empty());
    assert!((g.r_over_d[0] - 0.5 * g.bin_width / (2.0 * R)).abs() < 1e-12);
    // No pair inside the hard core.
    let core = 1.5 * (1.0 + EPS) * 2.0 * R;
    for (k, &c) in g.counts.iter().enumerate() {
        if (k + 1) as f64 * g.bin_width < core {
            assert_eq!(c, 0);
        }
    }
    let pairs = (n * (n - 1)) as f64 / 2.0;
    assert_flat(
        &g.g,
        pairs,
        g.bin_width,
        bbox.area(),
        3.0 * g.mean_diameter,
        "g",
    );
}

#[test]
fn binary_partials_are_normalised() {
    let n = 2000;
    let radii: Vec<f64> = (0..n)
        .map(|i| if i % 2 == 0 { 80e-9 } else { 120e-9 })
        .collect();
    let species: Vec<u8> = (0..n).map(|i| (i % 2) as u8).collect();
    let covered: f64 = radii.iter().map(|r| PI * r * r).sum();
    let bbox = SimBox::new((covered / 0.01).sqrt(), Boundary::Periodic);
    let mut rng = Pcg64::seed_from_u64(41);
    let p = hard_core_set(&mut rng, &radii, &bbox, 1.2);
    let g = rdf(&p, &radii, &species, &bbox, default_r_max(&bbox), 50).unwrap();
    assert!((g.mean_diameter / 200e-9 - 1.0).abs() < 1e-12);
    let keys: Vec<(u8, u8)> = g.partial.iter().map(|(k, _)| *k).collect();
    assert_eq!(keys, vec![(0, 0), (0, 1), (1, 1)]);
    let half = (n / 2) as f64;
    let pairs = |k: (u8, u8)| {
        if k.0 == k.1 {
            half * (half - 1.0) / 2.0
        } else {
            half * half
        }
    };
    let area = bbox.area();
    for (k, gab) in &g.partial {
        let label = format!("g_{}{}", k.0, k.1);
        assert_flat(
            gab,
            pairs(*k),
            g.bin_width,
            area,
            3.0 * g.mean_diameter,
            &label,
        );
    }
    // Consistency: N(N−1)/2 · g = Σ_ab pairs_ab · g_ab in every bin.
    let total = (n * (n - 1)) as f64 / 2.0;
    for b in 0..g.g.len() {
        let sum: f64 = g.partial.iter().map(|(k, gab)| pairs(*k) * gab[b]).sum();
        assert!((total * g.g[b] - sum).abs() <= 1e-9 * (total * g.g[b]).max(1.0));
    }
}

#[test]
fn psi6_of_rosettes() {
    // Two hexagonal rosettes (centre + 6 spokes): |ψ6| = 1 for every
    // particle. Same orientation: global 1; rotated by 30° (exp(6i·30°) = −1):
    // global 0, local 1.
    let rosette = |c: [f64; 2], alpha: f64| -> Vec<[f64; 2]> {
        let mut v = vec![c];
        v.extend((0..6).map(|k| {
            let t = alpha + k as f64 * PI / 3.0;
            [c[0] + t.cos(), c[1] + t.sin()]
        }));
        v
    };
    let edges: Vec<[u32; 2]> = (0..2u32)
        .flat_map(|r| (1..7u32).map(move |k| [7 * r, 7 * r + k]))
        .collect();
    let bbox = SimBox::new(100.0, Boundary::Open);
    for (beta, global) in [(0.0, 1.0), (PI / 6.0, 0.0)] {
        let mut p = rosette([10.0, 10.0], 0.1);
        p.extend(rosette([50.0, 50.0], 0.1 + beta));
        let o = psi6(&p, &bbox, &edges);
        assert_eq!(o.particles, 14);
        assert!((o.global - global).abs() < 1e-12, "{o:?}");
        assert!((o.local - 1.0).abs() < 1e-12);
    }
    assert_eq!(psi6(&[[0.0, 0.0]], &bbox, &[]).particles, 0);
}

#[test]
fn nbl_and_clusters_by_hand() {
    // k = 0, 6, 7, 3: (6 + 0 + 0 + 3) / (6 · 4).
    assert_eq!(nbl(&[0, 6, 7, 3]), 9.0 / 24.0);
    assert!(nbl(&[]).is_nan());
    assert_eq!(coordination_histogram(&[0, 2, 2]), vec![1, 0, 2]);
    let c = clusters(6, &[[0, 1], [1, 2], [4, 5], [2, 0], [9, 1]]);
    assert_eq!((c.count, c.largest), (3, 3));
    assert_eq!(c.label, vec![0, 0, 0, 1, 2, 2]);
    assert_eq!(clusters(0, &[]).largest, 0);
    // Bond exactly at (1 + ε)(R_i + R_j) counts; just beyond does not.
    let bbox = SimBox::new(1.0, Boundary::Open);
    let l = (1.0 + EPS) * 0.2;
    assert_eq!(
        bonds(&[[0.0, 0.0], [l, 0.0]], &[0.1, 0.1], &bbox, EPS).len(),
        1
    );
    let p = [[0.0, 0.0], [l * (1.0 + 1e-12), 0.0]];
    assert!(bonds(&p, &[0.1, 0.1], &bbox, EPS).is_empty());
    // Negative tolerance: bonds only below (1 + ε)(R_i + R_j) < contact.
    let p = [[0.0, 0.0], [0.19, 0.0], [0.5, 0.0], [0.5 + 0.199, 0.0]];
    assert_eq!(bonds(&p, &[0.1; 4], &bbox, -0.02), vec![[0, 1]]);
}

#[test]
fn bad_input_is_an_error() {
    let bbox = SimBox::new(1.0, Boundary::Periodic);
    let p = [[0.1, 0.1], [0.5, 0.5], [0.2, 0.8]];
    let tri = delaunay(&p, &bbox).unwrap();
    let r = [0.01; 3];
    let sp = [0u8; 3];
    assert!(measure(&[], &[], &[], &bbox, &tri, EPS).is_err());
    assert!(measure(&p, &r[..2], &sp, &bbox, &tri, EPS).is_err());
    assert!(measure(&p, &[0.01, -1.0, 0.01], &sp, &bbox, &tri, EPS).is_err());
    assert!(measure(&p, &r, &sp, &bbox, &tri, f64::NAN).is_err());
    assert!(measure(&p, &r, &sp, &bbox, &tri, -1.0).is_err());
    assert!(measure(&p[..2], &r[..2], &sp[..2], &bbox, &tri, EPS).is_err());
    assert!(measure(&p, &r, &sp, &bbox, &tri, EPS).is_ok());
    assert!(rdf(&p, &r, &sp, &bbox, 0.6, 10).is_err());
    assert!(rdf(&p, &r, &sp, &bbox, 0.5, 0).is_err());
    assert!(rdf(&p[..1], &r[..1], &sp[..1], &bbox, 0.5, 10).is_err());
    assert!(rdf(&p, &r, &sp, &bbox, f64::NAN, 10).is_err());
    assert!(rdf(&p, &r, &sp, &bbox, 0.5, 10).is_ok());
}

#[test]
fn partials_follow_species_labels() {
    // Labels 2 and 9 give the same partials as 0 and 1, under their own keys.
    let mut rng = Pcg64::seed_from_u64(51);
    let bbox = SimBox::new(1.0, Boundary::Periodic);
    let p: Vec<[f64; 2]> = (0..300)
        .map(|_| [rng.random::<f64>(), rng.random::<f64>()])
        .collect();
    let r = vec![0.001; 300];
    let s01: Vec<u8> = (0..300).map(|i| (i % 3 == 0) as u8).collect();
    let s29: Vec<u8> = s01.iter().map(|&s| if s == 0 { 2 } else { 9 }).collect();
    let a = rdf(&p, &r, &s01, &bbox, 0.5, 20).unwrap();
    let b = rdf(&p, &r, &s29, &bbox, 0.5, 20).unwrap();
    let keys: Vec<(u8, u8)> = b.partial.iter().map(|(k, _)| *k).collect();
    assert_eq!(keys, vec![(2, 2), (2, 9), (9, 9)]);
    for (x, y) in a.partial.iter().zip(&b.partial) {
        assert_eq!(x.1, y.1);
    }
    assert_eq!(a.g, b.g);
}
