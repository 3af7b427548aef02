//! TEMPORARY STUB (replaced by the geometry branch): neighbour structures.
pub mod pairlist;
pub mod rebuild;

use crate::error::{Error, Result};
use crate::system::SimBox;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Screening {
    None,
    Gabriel,
}

#[derive(Clone, Debug, Default)]
pub struct Triangulation {
    pub edges: Vec<[u32; 2]>,
    pub triangles: Vec<[u32; 3]>,
}

pub fn delaunay(_p: &[[f64; 2]], _b: &SimBox) -> Result<Triangulation> {
    Err(Error::Geometry("stub".into()))
}

pub fn capillary_edges(
    t: &Triangulation,
    _p: &[[f64; 2]],
    _b: &SimBox,
    _s: Screening,
) -> Vec<[u32; 2]> {
    t.edges.clone()
}

pub fn pairs_within(p: &[[f64; 2]], r: &[f64], b: &SimBox, extra: f64) -> Vec<[u32; 2]> {
    let mut out = Vec::new();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let d = b.delta(p[i], p[j]);
            if d[0].hypot(d[1]) < r[i] + r[j] + extra {
                out.push([i as u32, j as u32]);
            }
        }
    }
    out
}
