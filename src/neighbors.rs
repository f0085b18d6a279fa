//! Neighbour pairs within a radius, a row per particle. [`FluidWorld`](crate::FluidWorld)
//! builds them with a skin beyond `h` and keeps them over substeps while they stay valid
//! (Verlet lists, see [`FluidParams::neighbor_skin`](crate::FluidParams::neighbor_skin)).
//!
//! The rows of each group of eight consecutive particles are padded to the group's
//! longest (with each particle's own index) and stored slot by slot (entry `t` of the
//! eight rows side by side), the layout the pair passes read with one particle per SIMD
//! lane ([`group_sums`](crate::lanes::group_sums)); [`Neighbors::of`] gives one row as a
//! strided [`Row`]. At the default radius about 7% of a group's slots are padding in a
//! flow (20.8 slots for 19.3 entries per particle in the 16k dam break).
//!
//! The rows are cut into blocks of [`exec::CHUNK`] particles, each block with its own
//! group offsets and indices, so that blocks are built in parallel straight into their
//! final storage (no second pass to count). Buffers are reused: after warm-up a rebuild
//! allocates nothing.

use glam::Vec2;

use std::ops::Range;

use crate::error::Error;
use crate::exec::{self, CHUNK};
use crate::grid::SpatialHash;
use crate::lanes::{Candidates, Lanes};

/// Most neighbours within `h` kept per particle. A settled liquid has 15–25; only
/// pathological clumps (thousands of particles spawned at one point) reach this. Lists
/// built with a skin (see [`FluidParams::neighbor_skin`](crate::FluidParams::neighbor_skin))
/// keep up to `MAX_NEIGHBORS·(1 + skin)²` entries per row. Capping keeps memory
/// and time linear in the particle count there; the relaxation then separates the clump
/// over a few steps. Capped particles are counted in [`Neighbors::capped`].
pub const MAX_NEIGHBORS: usize = 128;

/// Rows per group: the pair passes take a group's particles one per lane (see
/// [`Neighbors::group`]).
pub(crate) const GROUP: usize = 8;
const _: () = assert!(CHUNK.is_multiple_of(GROUP));

#[derive(Debug, Clone, Default)]
struct Block {
    /// `groups[g]..groups[g + 1]` holds the rows of the block's group `g` of [`GROUP`]
    /// particles, slot by slot: entry `t` of the group's row `m` is at
    /// `groups[g] + t·GROUP + m`. Every row of a group has the group's stride of slots (its
    /// longest row's length), so `groups[g + 1] − groups[g]` is `GROUP·stride`.
    groups: Vec<u32>,
    /// Row `k`'s real entries: its first `lens[k]` slots; the rest of its slots repeat the
    /// particle's own index (and the slots of lanes past a short last group, the group's
    /// first particle's).
    lens: Vec<u32>,
    indices: Vec<u32>,
    capped: usize,
    /// Real entries (directed pairs) in the block.
    pairs: usize,
    /// The rows of clumps (more candidates than [`GATHER`]) of the group being built.
    spill: Vec<u32>,
}

/// The rows of a group of up to [`GROUP`] consecutive particles, as a pair pass reads them:
/// slot `t` of every row is `indices[t·GROUP..(t + 1)·GROUP]` (lane `m` is row `m`), of
/// which row `m`'s first `lens[m]` are real and the rest the particle's own index.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Group<'a> {
    pub indices: &'a [u32],
    pub stride: usize,
    pub lens: &'a [u32],
}

/// The neighbours of one particle (a row of [`Neighbors`], see [`Neighbors::of`]), in list
/// order: a strided view into the lists' storage.
#[derive(Clone, Copy)]
pub struct Row<'a> {
    /// The row's entries are every [`GROUP`]-th element, from the first.
    entries: &'a [u32],
}

impl<'a> Row<'a> {
    /// Number of neighbours.
    #[inline]
    pub fn len(&self) -> usize {
        self.entries.len().div_ceil(GROUP)
    }

    /// Whether there are none.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The neighbours' indices, in order.
    #[inline]
    pub fn iter(&self) -> RowIter<'a> {
        RowIter(self.entries.iter().step_by(GROUP))
    }

    /// The `k`-th neighbour's index.
    #[inline]
    pub fn get(&self, k: usize) -> Option<u32> {
        if k < self.len() {
            Some(self.entries[k * GROUP])
        } else {
            None
        }
    }

    /// Whether `j` is a neighbour.
    pub fn contains(&self, j: &u32) -> bool {
        self.iter().any(|k| k == j)
    }

    /// The neighbours' indices, in order, in a new `Vec`.
    pub fn to_vec(&self) -> Vec<u32> {
        self.iter().copied().collect()
    }
}

/// The neighbours' indices, as a list.
impl std::fmt::Debug for Row<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

impl<'a> IntoIterator for Row<'a> {
    type Item = &'a u32;
    type IntoIter = RowIter<'a>;

    #[inline]
    fn into_iter(self) -> RowIter<'a> {
        self.iter()
    }
}

/// The iterator of a [`Row`]'s neighbour indices.
#[derive(Debug, Clone)]
pub struct RowIter<'a>(std::iter::StepBy<std::slice::Iter<'a, u32>>);

impl<'a> Iterator for RowIter<'a> {
    type Item = &'a u32;

    #[inline]
    fn next(&mut self) -> Option<&'a u32> {
        self.0.next()
    }

    #[inline]
    fn size_hint(&self) -> (usize, Option<usize>) {
        self.0.size_hint()
    }
}

impl ExactSizeIterator for RowIter<'_> {}

/// Neighbour lists (in blocks of groups of eight rows). Row `i` lists every `j ≠ i` with
/// `|xⱼ − xᵢ|² < r²` for the build radius `r`, in a deterministic order (bucket order of
/// the 3×3 cells, then index). In storage, the rows of each group of eight consecutive
/// particles are padded to the group's longest (with the particle's own index) and
/// interleaved slot by slot, so that a pair pass can take the group's eight particles one
/// per SIMD lane and read one slot of all eight rows as one contiguous run; a row is
/// therefore a strided [`Row`]. Every index in every row is below [`len`](Self::len) (each
/// was read from the positions the lists were built for): the pair passes rely on this to
/// gather without bounds checks from arrays at least `len` long.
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
            exec::dispatch(BuildBlock {
                block,
                grid,
                positions,
                rows: start..(start + CHUNK).min(n),
                h2,
                cap,
            })
        });
        self.len = n;
    }

    /// Neighbours of particle `i`.
    ///
    /// # Panics
    /// If `i` is not below [`len`](Self::len), as slice indexing does.
    #[inline]
    pub fn of(&self, i: usize) -> Row<'_> {
        let block = &self.blocks[i / CHUNK];
        let k = i % CHUNK;
        let len = block.lens[k] as usize;
        if len == 0 {
            // (A group whose rows are all empty has no slots at all.)
            return Row { entries: &[] };
        }
        let start = block.groups[k / GROUP] as usize + k % GROUP;
        Row {
            entries: &block.indices[start..start + (len - 1) * GROUP + 1],
        }
    }

    /// The padded rows of the group of particles `first..first + GROUP` (fewer at the end
    /// of the lists): see [`Group`].
    ///
    /// # Panics
    /// If `first` is not a multiple of [`GROUP`] below [`len`](Self::len).
    #[inline(always)]
    pub(crate) fn group(&self, first: usize) -> Group<'_> {
        assert!(first.is_multiple_of(GROUP) && first < self.len);
        let block = &self.blocks[first / CHUNK];
        let k = first % CHUNK;
        let count = (block.lens.len() - k).min(GROUP);
        let g = k / GROUP;
        let (start, end) = (block.groups[g] as usize, block.groups[g + 1] as usize);
        Group {
            indices: &block.indices[start..end],
            stride: (end - start) / GROUP,
            lens: &block.lens[k..k + count],
        }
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
        self.blocks.iter().map(|b| b.pairs).sum()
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
            .map(|b| {
                (b.groups.capacity()
                    + b.lens.capacity()
                    + b.indices.capacity()
                    + b.spill.capacity())
                    * 4
            })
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
/// (`sorted[k]`, then `positions[j]`) per candidate. The test is a lane operation,
/// [`Lanes::accept_near`].
type Gathered = Candidates<GATHER>;

/// Copies the candidates of `ranges` (at most [`GATHER`] in all), in order, into `g`.
#[inline(always)]
fn fill(g: &mut Gathered, ranges: &[Range<usize>; 9], sorted: &[u32], positions: &[Vec2]) {
    let mut m = 0;
    for range in ranges.iter().cloned() {
        for &j in &sorted[range] {
            let q = positions[j as usize];
            let slot = m & (GATHER - 1);
            (g.x[slot], g.y[slot], g.j[slot]) = (q.x, q.y, j);
            m += 1;
        }
    }
    debug_assert!(m <= GATHER, "callers gather at most GATHER candidates");
    g.len = m;
}

/// Builds the rows of one block.
struct BuildBlock<'a> {
    block: &'a mut Block,
    grid: &'a SpatialHash,
    positions: &'a [Vec2],
    rows: Range<usize>,
    h2: f32,
    cap: usize,
}

/// The block's rows are built as a chunk job: [`exec::dispatch`] compiles the loop once per
/// lane build and picks one at run time, as for the pair passes (the same rows on every
/// build: see [`Lanes::accept_near`]).
impl exec::ChunkJob for BuildBlock<'_> {
    #[inline(always)]
    fn run<L: Lanes>(self, l: L) {
        self.rows(l);
    }
}

impl BuildBlock<'_> {
    /// The loop over the block's rows, with the candidate test of `l`: each group's rows
    /// are found first (into `pending`, or the block's spill for a clump), then written
    /// padded to the group's longest.
    #[inline(always)]
    fn rows<L: Lanes>(self, l: L) {
        let Self {
            block,
            grid,
            positions,
            rows,
            h2,
            cap,
        } = self;
        let sorted = grid.sorted();
        block.groups.clear();
        block.lens.clear();
        block.indices.clear();
        block.capped = 0;
        block.pairs = 0;
        block.groups.push(0);
        if rows.is_empty() {
            return;
        }
        let mut gathered = Gathered::new();
        let mut pending = [[0u32; GATHER]; GROUP];
        let mut last_cell = grid.particle_cell(rows.start);
        let mut ranges = grid.cell_neighborhood(last_cell.0, last_cell.1);
        let mut candidates: usize = ranges.iter().map(|r| r.len()).sum();
        if candidates <= GATHER {
            fill(&mut gathered, &ranges, sorted, positions);
        }
        let mut group_start = rows.start;
        while group_start < rows.end {
            let group = group_start..(group_start + GROUP).min(rows.end);
            block.spill.clear();
            // Where each pending row is: `None` in `pending`, else its range in the spill.
            let mut spilled: [Option<Range<usize>>; GROUP] = Default::default();
            let mut lens = [0usize; GROUP];
            for (m, i) in group.clone().enumerate() {
                let p = positions[i];
                // Particles are kept in cell order, so most share their cell (and its
                // nine candidate ranges) with the one before.
                let cell = grid.particle_cell(i);
                if cell != last_cell {
                    last_cell = cell;
                    ranges = grid.cell_neighborhood(cell.0, cell.1);
                    candidates = ranges.iter().map(|r| r.len()).sum();
                    if candidates <= GATHER {
                        fill(&mut gathered, &ranges, sorted, positions);
                    }
                }
                let count = if candidates <= GATHER {
                    spilled[m] = None;
                    l.accept_near(&mut gathered, p, i as u32, h2, &mut pending[m])
                } else {
                    // A clump: filter straight from the hash into the spill, writing every
                    // candidate and advancing only past accepted ones.
                    let from = block.spill.len();
                    block.spill.resize(from + candidates, 0);
                    let out = &mut block.spill[from..];
                    let mut count = 0usize;
                    for range in ranges.iter().cloned() {
                        for &j in &sorted[range] {
                            let d = positions[j as usize] - p;
                            out[count] = j;
                            count += (d.dot(d) < h2 && j as usize != i) as usize;
                        }
                    }
                    block.spill.truncate(from + count.min(cap));
                    spilled[m] = Some(from..from + count.min(cap));
                    count
                };
                lens[m] = count.min(cap);
                block.capped += (count > cap) as usize;
            }
            // The group's rows, padded to its longest with each particle's own index (the
            // lanes past a short last group repeat its first particle), slot by slot.
            let stride = lens.iter().copied().max().unwrap_or(0);
            let count = group.len();
            reserve(&mut block.indices, stride * GROUP, cap);
            if stride <= GATHER && spilled.iter().all(Option::is_none) {
                for (m, row) in pending.iter_mut().enumerate() {
                    let (len, own) = if m < count {
                        (lens[m], (group.start + m) as u32)
                    } else {
                        (0, group.start as u32)
                    };
                    row[len..stride].fill(own);
                }
                // A transpose: slot `t` of the eight rows. (Element by element: the
                // closures of `array::from_fn` are compiled without the build's target
                // features and were not inlined.)
                #[allow(clippy::needless_range_loop)]
                for t in 0..stride {
                    let mut slot = [0u32; GROUP];
                    for m in 0..GROUP {
                        slot[m] = pending[m][t];
                    }
                    block.indices.extend_from_slice(&slot);
                }
            } else {
                #[allow(clippy::needless_range_loop)]
                for t in 0..stride {
                    for (m, spill) in spilled.iter().enumerate() {
                        let j = match (m < count, spill) {
                            (false, _) => group.start as u32,
                            _ if t >= lens[m] => (group.start + m) as u32,
                            (true, None) => pending[m][t],
                            (true, Some(r)) => block.spill[r.start + t],
                        };
                        block.indices.push(j);
                    }
                }
            }
            for &len in &lens[..count] {
                block.pairs += len;
                block.lens.push(len as u32);
            }
            block.groups.push(block.indices.len() as u32);
            group_start = group.end;
        }
    }
}

/// Makes room for `extra` more entries, growing by a quarter at a time (not Vec's
/// doubling) so the index array carries little slack: it is most of the memory per
/// particle.
#[inline(always)]
fn reserve(indices: &mut Vec<u32>, extra: usize, cap: usize) {
    if indices.capacity() - indices.len() < extra {
        // (The slack is bounded: a cap far above any row asks for no more.)
        let slack = 2 * cap.min(GATHER);
        let more = (indices.capacity() / 4).max(extra.saturating_add(slack));
        indices.reserve_exact(more);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::{accept_scalar, Portable};

    /// Every candidate test on this host (the portable build's, NEON on aarch64; the scalar
    /// one; AVX2 where the CPU has it) accepts exactly the candidates of a plain filter, in
    /// the same order, for every length (tails included), for distances at `h` exactly,
    /// coincident candidates and the particle itself.
    #[test]
    fn every_accept_matches_a_plain_filter() {
        let (h, p, me) = (0.1f32, Vec2::new(0.31, -0.17), 7u32);
        let h2 = h * h;
        let mut next = crate::test_rng(0x2545_f491);
        let mut g = Gathered::new();
        for m in (0..=GATHER)
            .step_by(13)
            .chain([1, 2, 3, 4, 5, 7, 8, 9, GATHER - 1, GATHER])
        {
            // Stale candidates past `m` (some of them near) must not be accepted.
            for k in 0..GATHER {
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
            let want: Vec<u32> = (0..m)
                .filter(|&k| {
                    let (dx, dy) = (g.x[k] - p.x, g.y[k] - p.y);
                    dx * dx + dy * dy < h2 && g.j[k] != me
                })
                .map(|k| g.j[k])
                .collect();
            assert!(!want.contains(&me));
            let mut check =
                |name: &str, accept: &mut dyn FnMut(&mut Gathered, &mut [u32; GATHER]) -> usize| {
                    let mut got = [u32::MAX; GATHER];
                    let n = accept(&mut g, &mut got);
                    assert_eq!(got[..n], want[..], "{name}, {m} candidates");
                };
            check("portable", &mut |g, out| {
                Portable.accept_near(g, p, me, h2, out)
            });
            check("scalar", &mut |g, out| accept_scalar(g, p, me, h2, out));
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 checked just above.
                let avx = unsafe { crate::lanes::Avx2::new_unchecked() };
                check("avx2", &mut |g, out| avx.accept_near(g, p, me, h2, out));
            }
        }
    }
}
