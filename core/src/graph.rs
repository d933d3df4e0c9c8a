//! Constraint graphs: greedy bar colouring (batches that share no particle,
//! docs/MODEL.md §4.4) and CSR adjacency (particle → constraints) for
//! per-particle gathers.

/// Compressed sparse rows: `items[offsets[i]..offsets[i+1]]` belong to row i.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Csr {
    /// Row starts, length rows + 1.
    pub offsets: Vec<u32>,
    /// Row contents.
    pub items: Vec<u32>,
}

impl Csr {
    /// Builds `rows` rows from `(row, item)` pairs; items keep input order
    /// within a row (a counting sort, deterministic).
    pub fn build(rows: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Csr {
        let mut offsets = vec![0u32; rows + 1];
        for (r, _) in pairs.clone() {
            offsets[r as usize + 1] += 1;
        }
        for i in 0..rows {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut items = vec![0u32; offsets[rows] as usize];
        for (r, it) in pairs {
            items[fill[r as usize] as usize] = it;
            fill[r as usize] += 1;
        }
        Csr { offsets, items }
    }
    /// Row `i`.
    #[inline]
    pub fn row(&self, i: usize) -> &[u32] {
        &self.items[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }
    /// Number of rows.
    #[inline]
    pub fn rows(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }
}

/// Particle → incident bars, for a per-particle gather over bars.
pub fn bar_adjacency(n: usize, bars: &[(u32, u32)]) -> Csr {
    Csr::build(
        n,
        bars.iter()
            .enumerate()
            .flat_map(|(k, &(a, b))| [(a, k as u32), (b, k as u32)]),
    )
}

/// Greedy colouring of bars (edges) so that no two bars of one colour share
/// a particle; each bar takes the smallest colour free at both ends. Returns
/// the bars of each colour (a CSR with one row per colour). At most
/// 2·(max degree) − 1 colours.
pub fn colour_bars(n: usize, bars: &[(u32, u32)]) -> Csr {
    let mut used: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut colour = Vec::with_capacity(bars.len());
    let mut colours = 0u32;
    for &(a, b) in bars {
        let (ua, ub) = (&used[a as usize], &used[b as usize]);
        let mut c = 0u32;
        while ua.contains(&c) || ub.contains(&c) {
            c += 1;
        }
        used[a as usize].push(c);
        used[b as usize].push(c);
        colour.push(c);
        colours = colours.max(c + 1);
    }
    Csr::build(
        colours as usize,
        colour.iter().enumerate().map(|(k, &c)| (c, k as u32)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn colours_share_no_particle_and_cover_every_bar() {
        // A 4×4 grid of particles with horizontal, vertical and diagonal bars.
        let idx = |i: u32, j: u32| i * 4 + j;
        let mut bars = vec![];
        for i in 0..4 {
            for j in 0..4 {
                if j < 3 {
                    bars.push((idx(i, j), idx(i, j + 1)));
                }
                if i < 3 {
                    bars.push((idx(i, j), idx(i + 1, j)));
                }
                if i < 3 && j < 3 {
                    bars.push((idx(i, j), idx(i + 1, j + 1)));
                }
            }
        }
        let c = colour_bars(16, &bars);
        let mut seen = vec![false; bars.len()];
        for row in 0..c.rows() {
            let mut touched = std::collections::HashSet::new();
            for &k in c.row(row) {
                assert!(!seen[k as usize]);
                seen[k as usize] = true;
                let (a, b) = bars[k as usize];
                assert!(
                    touched.insert(a) && touched.insert(b),
                    "colour {row} shares a particle"
                );
            }
        }
        assert!(seen.iter().all(|s| *s));
        assert!(c.rows() < 2 * 6);
        let adj = bar_adjacency(16, &bars);
        assert_eq!(adj.items.len(), 2 * bars.len());
        assert_eq!(adj.row(0).len(), 3);
    }
}
