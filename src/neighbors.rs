//! Neighbour pairs within a radius, stored in compressed sparse row (CSR) form: per particle
//! an offset into one index array. [`FluidWorld`](crate::FluidWorld) builds them with a
//! skin beyond `h` and keeps them over substeps while they stay valid (Verlet lists, see
//! [`FluidParams::neighbor_skin`](crate::FluidParams::neighbor_skin)).
//!
//! The rows are cut into blocks of [`exec::CHUNK`] particles, each block with its own
//! offsets and indices, so that blocks are built in parallel straight into their final
//! storage (no second pass to count, no copy). Buffers are reused: after warm-up a rebuild
//! allocates nothing.

use glam::Vec2;

use crate::exec::{self, CHUNK};
use crate::grid::SpatialHash;

/// Most neighbours within `h` kept per particle. A settled liquid has 15–25; only
/// pathological clumps (thousands of particles spawned at one point) reach this. Lists
/// built with a skin (see [`FluidParams::neighbor_skin`](crate::FluidParams::neighbor_skin))
/// keep up to `MAX_NEIGHBORS·(1 + skin)²` entries per row. Capping keeps memory
/// and time linear in the particle count there; the relaxation then separates the clump
/// over a few steps. Capped particles are counted in [`Neighbors::capped`].
pub const MAX_NEIGHBORS: usize = 128;

#[derive(Debug, Clone, Default)]
struct Block {
    /// `offsets[k]..offsets[k + 1]` is local particle `k`'s row in `indices`.
    offsets: Vec<u32>,
    indices: Vec<u32>,
    capped: usize,
}

/// Neighbour lists (CSR, in blocks). Row `i` lists every `j ≠ i` with `|xⱼ − xᵢ|² < r²`
/// for the build radius `r`, in a deterministic order (bucket order of the 3×3 cells, then
/// index).
#[derive(Debug, Clone, Default)]
pub struct Neighbors {
    blocks: Vec<Block>,
    len: usize,
}

impl Neighbors {
    /// Empty lists.
    pub fn new() -> Self {
        Self::default()
    }

    /// Rebuilds the lists for `positions`, which `grid` was built from with a cell size of
    /// at least `h`: every pair closer than `h`, at most [`MAX_NEIGHBORS`] per row.
    pub fn build(&mut self, grid: &SpatialHash, positions: &[Vec2], h: f32) {
        self.build_capped(grid, positions, h, MAX_NEIGHBORS);
    }

    /// [`build`](Self::build) with at most `cap` entries per row (at least one).
    pub fn build_capped(&mut self, grid: &SpatialHash, positions: &[Vec2], h: f32, cap: usize) {
        let cap = cap.max(1);
        let n = positions.len();
        self.len = n;
        let blocks = n.div_ceil(CHUNK);
        self.blocks.resize_with(blocks, Block::default);
        let h2 = h * h;
        let sorted = grid.sorted();
        exec::for_each_item(&mut self.blocks, |c, block| {
            let start = c * CHUNK;
            let end = (start + CHUNK).min(n);
            block.offsets.clear();
            block.indices.clear();
            block.capped = 0;
            block.offsets.push(0);
            let mut last_cell = grid.particle_cell(start);
            let mut ranges = grid.cell_neighborhood(last_cell.0, last_cell.1);
            let mut candidates: usize = ranges.iter().map(|r| r.len()).sum();
            for (i, &p) in positions.iter().enumerate().take(end).skip(start) {
                let row_start = block.indices.len();
                // Particles are kept in cell order, so most share their cell (and its nine
                // candidate ranges) with the one before.
                let cell = grid.particle_cell(i);
                if cell != last_cell {
                    last_cell = cell;
                    ranges = grid.cell_neighborhood(cell.0, cell.1);
                    candidates = ranges.iter().map(|r| r.len()).sum();
                }
                // Grow by a quarter at a time (not Vec's doubling) so the index array
                // carries little slack: it is most of the memory per particle.
                if block.indices.capacity() - row_start < candidates {
                    let extra = (block.indices.capacity() / 4).max(candidates + 2 * cap);
                    block.indices.reserve_exact(extra);
                }
                // Branch-free filter: write every candidate, advance only past accepted ones.
                // In a liquid about a third of the candidates are neighbours, in no pattern
                // a branch predictor could learn.
                block.indices.resize(row_start + candidates, 0);
                let row = &mut block.indices[row_start..];
                let mut count = 0usize;
                for range in ranges.iter().cloned() {
                    for k in range {
                        let j = sorted[k];
                        let d = positions[j as usize] - p;
                        row[count] = j;
                        count += (d.dot(d) < h2 && j as usize != i) as usize;
                    }
                }
                block.capped += (count > cap) as usize;
                block.indices.truncate(row_start + count.min(cap));
                block.offsets.push(block.indices.len() as u32);
            }
        });
    }

    /// Neighbours of particle `i`.
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        let block = &self.blocks[i / CHUNK];
        let k = i % CHUNK;
        &block.indices[block.offsets[k] as usize..block.offsets[k + 1] as usize]
    }

    /// Number of rows (particles).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Total number of (directed) pairs.
    pub fn pair_count(&self) -> usize {
        self.blocks.iter().map(|b| b.indices.len()).sum()
    }

    /// Directed pairs `(i, j)` in the lists that are closer than `h` at `positions` (the
    /// positions the rows refer to): the neighbours the stages use, without the skin.
    pub fn count_within(&self, positions: &[Vec2], h: f32) -> usize {
        let h2 = h * h;
        (0..self.len.min(positions.len()))
            .map(|i| {
                self.of(i)
                    .iter()
                    .filter(|&&j| {
                        positions
                            .get(j as usize)
                            .is_some_and(|p| p.distance_squared(positions[i]) < h2)
                    })
                    .count()
            })
            .sum()
    }

    /// Particles whose row hit its cap in the last build.
    pub fn capped(&self) -> usize {
        self.blocks.iter().map(|b| b.capped).sum()
    }

    /// Heap bytes held (capacity, not length): for memory reports.
    pub fn heap_bytes(&self) -> usize {
        self.blocks
            .iter()
            .map(|b| (b.offsets.capacity() + b.indices.capacity()) * 4)
            .sum::<usize>()
            + self.blocks.capacity() * std::mem::size_of::<Block>()
    }
}
