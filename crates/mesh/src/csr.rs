//! Compressed sparse rows: one flat array of items and an offset per row.

/// A table of variable-length rows stored in two flat arrays (compressed sparse row form).
///
/// Row `r` is `items[offsets[r]..offsets[r + 1]]`. Used for every vertex-to-element incidence in drape,
/// so that a one-ring query is two loads and a slice, with no per-vertex allocation.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Csr {
    offsets: Vec<u32>,
    items: Vec<u32>,
}

impl Csr {
    /// Builds the table from `(row, item)` pairs by a counting sort.
    ///
    /// Within a row, items keep the order in which the pairs were given, so that a caller that
    /// enumerates elements in ascending order gets ascending rows.
    pub fn from_pairs(rows: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Csr {
        let mut offsets = vec![0u32; rows + 1];
        for (r, _) in pairs.clone() {
            offsets[r as usize + 1] += 1;
        }
        for r in 0..rows {
            offsets[r + 1] += offsets[r];
        }
        let mut next = offsets.clone();
        let mut items = vec![0u32; offsets[rows] as usize];
        for (r, item) in pairs {
            let slot = &mut next[r as usize];
            items[*slot as usize] = item;
            *slot += 1;
        }
        Csr { offsets, items }
    }

    /// The number of rows.
    pub fn rows(&self) -> usize {
        self.offsets.len() - 1
    }

    /// The items of row `r`.
    pub fn row(&self, r: usize) -> &[u32] {
        &self.items[self.offsets[r] as usize..self.offsets[r + 1] as usize]
    }

    /// The offsets array (`rows() + 1` entries, starting at 0).
    pub fn offsets(&self) -> &[u32] {
        &self.offsets
    }

    /// All items, row after row.
    pub fn items(&self) -> &[u32] {
        &self.items
    }

    /// The length of the longest row.
    pub fn max_row_len(&self) -> usize {
        self.offsets
            .windows(2)
            .map(|w| (w[1] - w[0]) as usize)
            .max()
            .unwrap_or(0)
    }
}

impl Csr {
    /// Sorts the items of every row ascending.
    pub fn sort_rows(&mut self) {
        for r in 0..self.rows() {
            let (s, e) = (self.offsets[r] as usize, self.offsets[r + 1] as usize);
            self.items[s..e].sort_unstable();
        }
    }
}
