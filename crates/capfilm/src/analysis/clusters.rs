//! Clusters: connected components of the bond graph (docs/DESIGN.md §5), by
//! union–find.

/// Cluster statistics of a bond graph.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Clusters {
    /// Number of connected components; an isolated particle is a cluster
    /// of size 1.
    pub count: usize,
    /// Size (number of particles) of the largest cluster; 0 when n = 0.
    pub largest: usize,
    /// Cluster label of each particle, 0..count, numbered in order of the
    /// smallest particle index of each cluster.
    pub label: Vec<u32>,
}

/// Connected components of the graph on `n` particles with edges `bonds`
/// (indices ≥ n ignored). Union by size with path halving: O(n + E α(n)).
pub fn clusters(n: usize, bonds: &[[u32; 2]]) -> Clusters {
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let mut size = vec![1u32; n];
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            let p = parent[x as usize];
            parent[x as usize] = parent[p as usize];
            x = parent[x as usize];
        }
        x
    }
    for &[i, j] in bonds {
        if (i as usize) >= n || (j as usize) >= n {
            continue;
        }
        let (mut a, mut b) = (find(&mut parent, i), find(&mut parent, j));
        if a == b {
            continue;
        }
        if size[a as usize] < size[b as usize] {
            std::mem::swap(&mut a, &mut b);
        }
        parent[b as usize] = a;
        size[a as usize] += size[b as usize];
    }
    let mut label = vec![u32::MAX; n];
    let mut root_label = vec![u32::MAX; n];
    let mut count = 0u32;
    let mut largest = 0usize;
    for i in 0..n as u32 {
        let r = find(&mut parent, i);
        if root_label[r as usize] == u32::MAX {
            root_label[r as usize] = count;
            count += 1;
            largest = largest.max(size[r as usize] as usize);
        }
        label[i as usize] = root_label[r as usize];
    }
    Clusters {
        count: count as usize,
        largest,
        label,
    }
}
