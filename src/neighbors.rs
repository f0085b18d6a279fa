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

use std::ops::Range;

use crate::error::Error;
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
/// index). Every index in every row is below [`len`](Self::len) (each was read from the
/// positions the lists were built for): the pair passes rely on this to gather without
/// bounds checks from arrays at least `len` long.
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
    /// Positions other than the grid's (of the same count) give lists that miss pairs, never
    /// a panic.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] if `grid` was built from a different number of positions;
    /// the lists are left empty then.
    pub fn build(&mut self, grid: &SpatialHash, positions: &[Vec2], h: f32) -> Result<(), Error> {
        self.build_capped(grid, positions, h, MAX_NEIGHBORS)
    }

    /// [`build`](Self::build) with at most `cap` entries per row (at least one).
    ///
    /// # Errors
    /// As [`build`](Self::build).
    pub fn build_capped(
        &mut self,
        grid: &SpatialHash,
        positions: &[Vec2],
        h: f32,
        cap: usize,
    ) -> Result<(), Error> {
        if grid.len() != positions.len() {
            self.len = 0;
            self.blocks.clear();
            return Err(Error::LengthMismatch {
                name: "positions",
                expected: grid.len(),
                actual: positions.len(),
            });
        }
        self.build_rows(grid, positions, h, cap);
        Ok(())
    }

    /// [`build_capped`](Self::build_capped) for positions the caller built `grid` from.
    pub(crate) fn build_rows(
        &mut self,
        grid: &SpatialHash,
        positions: &[Vec2],
        h: f32,
        cap: usize,
    ) {
        debug_assert_eq!(grid.len(), positions.len());
        let cap = cap.max(1);
        let n = positions.len();
        // Set once every block is built: lists whose build panicked (and was caught) have no
        // rows, so the passes' length checks reject them instead of reading stale blocks.
        self.len = 0;
        let blocks = n.div_ceil(CHUNK);
        self.blocks.resize_with(blocks, Block::default);
        let h2 = h * h;
        exec::for_each_item(&mut self.blocks, |c, block| {
            let start = c * CHUNK;
            BuildBlock {
                block,
                grid,
                positions,
                rows: start..(start + CHUNK).min(n),
                h2,
                cap,
            }
            .run()
        });
        self.len = n;
    }

    /// Neighbours of particle `i`.
    ///
    /// # Panics
    /// If `i` is not below [`len`](Self::len), as slice indexing does.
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

/// Most candidates (particles of a 3×3 cell neighbourhood) gathered into contiguous
/// arrays. A liquid at rest has about 60 with the default skin; neighbourhoods of denser
/// clumps are read through the hash directly.
const GATHER: usize = 512;
const _: () = assert!(GATHER.is_power_of_two() && GATHER >= 8);

/// The candidates of one cell's 3×3 neighbourhood, copied out of the hash once and tested by
/// every particle of that cell (particles are kept in cell order, so a cell's particles
/// follow each other): one contiguous pass per particle instead of two dependent loads
/// (`sorted[k]`, then `positions[j]`) per candidate.
struct Gathered {
    x: [f32; GATHER],
    y: [f32; GATHER],
    j: [u32; GATHER],
    keep: [u8; GATHER],
    len: usize,
}

impl Gathered {
    fn new() -> Self {
        Self {
            x: [0.0; GATHER],
            y: [0.0; GATHER],
            j: [0; GATHER],
            keep: [0; GATHER],
            len: 0,
        }
    }

    /// Copies the candidates of `ranges` (at most [`GATHER`] in all), in order.
    #[inline(always)]
    fn fill(&mut self, ranges: &[Range<usize>; 9], sorted: &[u32], positions: &[Vec2]) {
        let mut m = 0;
        for range in ranges.iter().cloned() {
            for &j in &sorted[range] {
                let q = positions[j as usize];
                let slot = m & (GATHER - 1);
                (self.x[slot], self.y[slot], self.j[slot]) = (q.x, q.y, j);
                m += 1;
            }
        }
        debug_assert!(m <= GATHER, "callers gather at most GATHER candidates");
        self.len = m;
    }

    /// Writes the candidates `j ≠ i` closer than `√h2` to `p` to the front of `row`, in
    /// candidate order; returns how many. The distance is computed as `(qⱼ − p)·(qⱼ − p)`,
    /// the same operations as the direct path.
    #[inline(always)]
    fn accept(&mut self, p: Vec2, i: u32, h2: f32, row: &mut [u32; GATHER]) -> usize {
        let m = self.len;
        let (xs, ys, js) = (&self.x[..m], &self.y[..m], &self.j[..m]);
        // Two passes: a test that vectorises, then a branch-free compaction (about a third
        // of the candidates are neighbours, in no pattern a branch predictor could learn).
        for (((keep, &x), &y), &j) in self.keep[..m].iter_mut().zip(xs).zip(ys).zip(js) {
            let (dx, dy) = (x - p.x, y - p.y);
            *keep = ((dx * dx + dy * dy < h2) & (j != i)) as u8;
        }
        let mut count = 0usize;
        for (&j, &keep) in js.iter().zip(&self.keep[..m]) {
            // count ≤ candidates seen so far < m ≤ GATHER: the mask only drops the bounds check.
            row[count & (GATHER - 1)] = j;
            count += keep as usize;
        }
        count
    }

    /// [`accept`](Self::accept) eight candidates at a time: the same test in AVX2 lanes (no
    /// fused multiply-add, so bitwise the same distances), then the accepted lanes packed to
    /// the front with a permutation looked up from the lane mask.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn accept_avx2(&self, p: Vec2, i: u32, h2: f32, row: &mut [u32; GATHER]) -> usize {
        use std::arch::x86_64::*;
        // `fill` keeps len ≤ GATHER; the bounds below rest on it, so it is enforced here.
        let m = self.len.min(GATHER);
        let (px, py) = (_mm256_set1_ps(p.x), _mm256_set1_ps(p.y));
        let (h2v, iv) = (_mm256_set1_ps(h2), _mm256_set1_epi32(i as i32));
        let mut count = 0usize;
        let mut k = 0usize;
        while k < m {
            // SAFETY: k is a multiple of 8 below m ≤ GATHER (a multiple of 8), so the lanes
            // k..k + 8 lie inside the arrays (those at or past m hold stale values and are
            // masked off); count ≤ k, so the 8-lane store at count lies inside `row`.
            unsafe {
                let x = _mm256_loadu_ps(self.x.as_ptr().add(k));
                let y = _mm256_loadu_ps(self.y.as_ptr().add(k));
                let j = _mm256_loadu_si256(self.j.as_ptr().add(k).cast());
                let (dx, dy) = (_mm256_sub_ps(x, px), _mm256_sub_ps(y, py));
                let r2 = _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy));
                let near = _mm256_cmp_ps::<_CMP_LT_OQ>(r2, h2v);
                let me = _mm256_castsi256_ps(_mm256_cmpeq_epi32(j, iv));
                let mut bits = _mm256_movemask_ps(_mm256_andnot_ps(me, near)) as usize;
                if m - k < 8 {
                    bits &= (1 << (m - k)) - 1;
                }
                let order = _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(PACK[bits] as i64));
                let packed = _mm256_permutevar8x32_epi32(j, order);
                _mm256_storeu_si256(row.as_mut_ptr().add(count).cast(), packed);
                count += bits.count_ones() as usize;
            }
            k += 8;
        }
        count
    }
}

/// For each 8-lane mask, the indices of its set lanes in ascending order, one per byte from
/// the lowest (the rest 0): the permutation that packs those lanes to the front.
#[cfg(target_arch = "x86_64")]
const PACK: [u64; 256] = {
    let mut table = [0u64; 256];
    let mut mask = 0;
    while mask < 256 {
        let (mut entry, mut n, mut lane) = (0u64, 0, 0);
        while lane < 8 {
            if (mask >> lane) & 1 == 1 {
                entry |= (lane as u64) << (8 * n);
                n += 1;
            }
            lane += 1;
        }
        table[mask] = entry;
        mask += 1;
    }
    table
};

/// Builds the rows of one block.
struct BuildBlock<'a> {
    block: &'a mut Block,
    grid: &'a SpatialHash,
    positions: &'a [Vec2],
    rows: Range<usize>,
    h2: f32,
    cap: usize,
}

impl BuildBlock<'_> {
    /// Builds the rows with the AVX2 candidate test where the CPU has it (the same rows
    /// either way: the same test, and the compaction keeps candidate order).
    fn run(self) {
        #[cfg(target_arch = "x86_64")]
        if exec::avx2() {
            // SAFETY: the CPU has AVX2 (checked just above).
            unsafe { self.run_avx2() };
            return;
        }
        self.rows::<false>();
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(self) {
        self.rows::<true>();
    }

    /// The loop over the block's rows; `AVX2` picks [`Gathered::accept_avx2`].
    ///
    /// `rows::<true>` requires a CPU with AVX2: only [`run_avx2`](Self::run_avx2) calls it.
    #[inline(always)]
    fn rows<const AVX2: bool>(self) {
        let Self {
            block,
            grid,
            positions,
            rows,
            h2,
            cap,
        } = self;
        let sorted = grid.sorted();
        block.offsets.clear();
        block.indices.clear();
        block.capped = 0;
        block.offsets.push(0);
        if rows.is_empty() {
            return;
        }
        let mut gathered = Gathered::new();
        let mut row = [0u32; GATHER];
        let mut last_cell = grid.particle_cell(rows.start);
        let mut ranges = grid.cell_neighborhood(last_cell.0, last_cell.1);
        let mut candidates: usize = ranges.iter().map(|r| r.len()).sum();
        if candidates <= GATHER {
            gathered.fill(&ranges, sorted, positions);
        }
        for i in rows {
            let p = positions[i];
            let row_start = block.indices.len();
            // Particles are kept in cell order, so most share their cell (and its nine
            // candidate ranges) with the one before.
            let cell = grid.particle_cell(i);
            if cell != last_cell {
                last_cell = cell;
                ranges = grid.cell_neighborhood(cell.0, cell.1);
                candidates = ranges.iter().map(|r| r.len()).sum();
                if candidates <= GATHER {
                    gathered.fill(&ranges, sorted, positions);
                }
            }
            let (count, kept) = if candidates <= GATHER {
                let count = if AVX2 {
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: `rows::<true>` runs only inside `run_avx2`, which runs only
                    // where the CPU has AVX2.
                    unsafe {
                        gathered.accept_avx2(p, i as u32, h2, &mut row)
                    }
                    #[cfg(not(target_arch = "x86_64"))]
                    unreachable!()
                } else {
                    gathered.accept(p, i as u32, h2, &mut row)
                };
                let kept = count.min(cap);
                reserve(&mut block.indices, kept, cap);
                block.indices.extend_from_slice(&row[..kept]);
                (count, kept)
            } else {
                // A clump: filter straight from the hash, writing every candidate and
                // advancing only past accepted ones.
                reserve(&mut block.indices, candidates, cap);
                block.indices.resize(row_start + candidates, 0);
                let out = &mut block.indices[row_start..];
                let mut count = 0usize;
                for range in ranges.iter().cloned() {
                    for &j in &sorted[range] {
                        let d = positions[j as usize] - p;
                        out[count] = j;
                        count += (d.dot(d) < h2 && j as usize != i) as usize;
                    }
                }
                let kept = count.min(cap);
                block.indices.truncate(row_start + kept);
                (count, kept)
            };
            debug_assert_eq!(block.indices.len(), row_start + kept);
            block.capped += (count > cap) as usize;
            block.offsets.push(block.indices.len() as u32);
        }
    }
}

/// Makes room for `extra` more entries, growing by a quarter at a time (not Vec's
/// doubling) so the index array carries little slack: it is most of the memory per
/// particle.
#[inline(always)]
fn reserve(indices: &mut Vec<u32>, extra: usize, cap: usize) {
    if indices.capacity() - indices.len() < extra {
        let more = (indices.capacity() / 4).max(extra + 2 * cap);
        indices.reserve_exact(more);
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    /// The AVX2 candidate test accepts exactly the candidates of the scalar one, in the
    /// same order, for every length (tails included) and for distances at `h` exactly.
    #[test]
    fn avx2_accept_matches_scalar() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let (h, p, me) = (0.1f32, Vec2::new(0.31, -0.17), 7u32);
        let h2 = h * h;
        let mut seed = 0x2545_f491u32;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed
        };
        for m in (0..=GATHER)
            .step_by(13)
            .chain([1, 7, 8, 9, GATHER - 1, GATHER])
        {
            let mut g = Gathered::new();
            for k in 0..m {
                let angle = (next() % 6283) as f32 / 1000.0;
                let r = match next() % 5 {
                    0 => h,   // exactly h (rejected unless round-off says < h)
                    1 => 0.0, // coincident
                    _ => (next() % 1500) as f32 / 1000.0 * h,
                };
                let q = p + r * Vec2::new(angle.cos(), angle.sin());
                (g.x[k], g.y[k], g.j[k]) = (q.x, q.y, if k % 11 == 3 { me } else { k as u32 });
            }
            g.len = m;
            let (mut want, mut got) = ([0u32; GATHER], [0u32; GATHER]);
            let n_want = g.accept(p, me, h2, &mut want);
            // SAFETY: AVX2 is available (checked above).
            let n_got = unsafe { g.accept_avx2(p, me, h2, &mut got) };
            assert_eq!(n_got, n_want, "{m} candidates");
            assert_eq!(got[..n_got], want[..n_want], "{m} candidates");
            assert!(want[..n_want].iter().all(|&j| j != me));
        }
    }
}
