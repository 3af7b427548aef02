//! The frozen pair list of one neighbour build: the union of the capillary
//! pairs (screened periodic Delaunay edges) and the short-range pairs (cell
//! list with a skin), each pair once with flags saying which forces it
//! feels, plus the particle → incident-pair index (CSR) used to sum pair
//! forces per particle in a fixed order.

/// The pair feels the lateral capillary force.
pub const CAPILLARY: u8 = 1;
/// The pair feels the short-range forces (contact, vdW, lubrication).
pub const SHORT: u8 = 2;
/// A capillary-only candidate pair of `neighbors = "cutoff" | "all"` that
/// was farther apart than the Jacobian reach at the build: left out of the
/// Jacobian (docs/DESIGN.md §15). Never set for Delaunay candidates.
pub const JACOBIAN_SKIP: u8 = 4;

/// `pairs` sorted lexicographically, as `sort_unstable` sorts them: a
/// counting sort on the first index, then each first index's few second
/// indices sorted. Linear in the pairs and the largest index, where a
/// comparison sort of the packed keys was ~1.1 M instructions of a
/// re-triangulation at N = 2000 (the Delaunay edges and the short-range
/// pairs; stop 20, validation/performance/PROFILE.md).
pub fn sort_pairs(pairs: &[[u32; 2]]) -> Vec<[u32; 2]> {
    let n = pairs.iter().map(|p| p[0] as usize + 1).max().unwrap_or(0);
    let mut start = vec![0u32; n + 1];
    for p in pairs {
        start[p[0] as usize + 1] += 1;
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    let mut fill = start[..n].to_vec();
    let mut out = vec![[0u32; 2]; pairs.len()];
    for p in pairs {
        let f = &mut fill[p[0] as usize];
        out[*f as usize] = *p;
        *f += 1;
    }
    for w in start.windows(2) {
        let run = &mut out[w[0] as usize..w[1] as usize];
        if run.len() > 1 {
            run.sort_unstable_by_key(|p| p[1]);
        }
    }
    out
}

/// Pairs (i < j, sorted), their flags and the incidence index.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PairList {
    pub pairs: Vec<[u32; 2]>,
    pub flags: Vec<u8>,
    /// `inc[inc_start[i]..inc_start[i+1]]` are `(pair << 1) | side`, side 0
    /// when i is the pair's first particle, 1 when second; ascending pair.
    inc_start: Vec<u32>,
    inc: Vec<u32>,
    /// Indices of the pairs flagged SHORT, ascending.
    pub short: Vec<u32>,
    /// Line-of-sight screening: the candidate occluders of each capillary
    /// pair (`None` for the other rules).
    pub occluders: Option<super::line_of_sight::Occluders>,
}

impl PairList {
    /// Merge two sorted, deduplicated pair lists (i < j in each pair).
    pub fn from_sets(n: usize, capillary: &[[u32; 2]], short: &[[u32; 2]]) -> Self {
        let mut pairs = Vec::with_capacity(capillary.len() + short.len());
        let mut flags = Vec::with_capacity(capillary.len() + short.len());
        let (mut a, mut b) = (0, 0);
        while a < capillary.len() || b < short.len() {
            let take = match (capillary.get(a), short.get(b)) {
                (Some(p), Some(q)) => p.cmp(q),
                (Some(_), None) => std::cmp::Ordering::Less,
                (None, _) => std::cmp::Ordering::Greater,
            };
            match take {
                std::cmp::Ordering::Less => {
                    pairs.push(capillary[a]);
                    flags.push(CAPILLARY);
                    a += 1;
                }
                std::cmp::Ordering::Greater => {
                    pairs.push(short[b]);
                    flags.push(SHORT);
                    b += 1;
                }
                std::cmp::Ordering::Equal => {
                    pairs.push(capillary[a]);
                    flags.push(CAPILLARY | SHORT);
                    a += 1;
                    b += 1;
                }
            }
        }
        let mut count = vec![0u32; n + 1];
        for &[i, j] in &pairs {
            count[i as usize + 1] += 1;
            count[j as usize + 1] += 1;
        }
        for k in 0..n {
            count[k + 1] += count[k];
        }
        let inc_start = count.clone();
        let mut fill = count;
        let mut inc = vec![0u32; 2 * pairs.len()];
        for (k, &[i, j]) in pairs.iter().enumerate() {
            inc[fill[i as usize] as usize] = (k as u32) << 1;
            fill[i as usize] += 1;
            inc[fill[j as usize] as usize] = ((k as u32) << 1) | 1;
            fill[j as usize] += 1;
        }
        let short = flags
            .iter()
            .enumerate()
            .filter(|(_, &f)| f & SHORT != 0)
            .map(|(k, _)| k as u32)
            .collect();
        PairList {
            pairs,
            flags,
            inc_start,
            inc,
            short,
            occluders: None,
        }
    }

    /// Flag the capillary-only pairs of `far` (sorted, a subset of the
    /// capillary set) with [`JACOBIAN_SKIP`].
    pub fn skip_in_jacobian(&mut self, far: &[[u32; 2]]) {
        let mut k = 0;
        for q in far {
            while k < self.pairs.len() && self.pairs[k] < *q {
                k += 1;
            }
            if k < self.pairs.len() && self.pairs[k] == *q && self.flags[k] == CAPILLARY {
                self.flags[k] |= JACOBIAN_SKIP;
            }
        }
    }

    /// Whether any pair is left out of the Jacobian.
    pub fn has_jacobian_skips(&self) -> bool {
        self.flags.iter().any(|&f| f & JACOBIAN_SKIP != 0)
    }

    /// Number of particles the list was built for.
    pub fn n(&self) -> usize {
        self.inc_start.len().saturating_sub(1)
    }

    /// Incident pair entries of particle `i` (see the field doc).
    #[inline]
    pub fn incident(&self, i: usize) -> &[u32] {
        &self.inc[self.inc_start[i] as usize..self.inc_start[i + 1] as usize]
    }

    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Number of pairs with the given flag.
    pub fn count(&self, flag: u8) -> usize {
        self.flags.iter().filter(|&&f| f & flag != 0).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The counting sort gives what `sort_unstable` gives, duplicates and
    /// empty input included.
    #[test]
    fn counting_sort_of_pairs_is_the_sort() {
        let mut s = 0x2545_F491_4F6C_DD1Du64;
        for len in [0usize, 1, 2, 7, 100, 5000] {
            let pairs: Vec<[u32; 2]> = (0..len)
                .map(|_| {
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    [(s % 97) as u32, ((s >> 20) % 1000) as u32]
                })
                .collect();
            let mut expect = pairs.clone();
            expect.sort_unstable();
            assert_eq!(sort_pairs(&pairs), expect, "{len} pairs");
        }
    }

    #[test]
    fn merge_and_incidence() {
        let pl = PairList::from_sets(4, &[[0, 1], [1, 2]], &[[0, 1], [2, 3]]);
        assert_eq!(pl.pairs, vec![[0, 1], [1, 2], [2, 3]]);
        assert_eq!(pl.flags, vec![CAPILLARY | SHORT, CAPILLARY, SHORT]);
        assert_eq!(pl.incident(1), &[1, 2]);
        assert_eq!(pl.incident(2), &[3, 4]);
        assert_eq!(pl.count(SHORT), 2);
    }
}
