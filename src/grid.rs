//! Spatial hash over square cells, rebuilt by counting sort. The step builds it with cells
//! of `h·(1 + skin)` whenever it rebuilds the neighbour lists (see
//! [`FluidParams::neighbor_skin`](crate::FluidParams::neighbor_skin)), and in every substep
//! when an [`Obstacles`](crate::Obstacles) hook queries it; emitters build their own with
//! cells of `h`.
//!
//! Cells are grouped in tiles of 8×8. Inside a tile, the 64 cells get consecutive buckets in
//! z-order (Morton order), so particles of neighbouring cells lie close together in memory;
//! tiles are spread over the table by Teschner et al.'s hash of the tile coordinates
//! (`x·73856093 xor y·19349663`). Coordinates are unbounded: cell indices wrap in `i32`
//! and the hash only ever produces candidates, which the neighbour search filters by
//! distance. Because the low six bits of a bucket are the cell's position within its tile,
//! the nine cells of any 3×3 neighbourhood always land in nine *different* buckets, so no
//! candidate is visited twice.
//!
//! The build is a stable counting sort (Ihmsen et al. 2011, "compact hashing"; in two
//! levels above 32k particles on more than one thread, see [`SpatialHash::build`]): bucket keys,
//! histogram, prefix sum, scatter. After warm-up it allocates nothing.

use std::ops::Range;

use glam::Vec2;

use crate::exec;

/// Cells per tile side is `1 << TILE_SHIFT`.
const TILE_SHIFT: u32 = 3;
/// Smallest table; guarantees the in-tile bits (6) are all kept.
const MIN_TABLE_BITS: u32 = 6;
/// The cell size is `h · (1 + CELL_SLACK)`. Two particles the neighbour test accepts are at
/// most `h` apart up to f32 round-off; the slack keeps their cell indices within one of each
/// other even when that round-off goes the wrong way, so no neighbour is ever missed.
const CELL_SLACK: f64 = 1e-5;

/// `x.floor() as i64` (saturating), without the libm call that `f64::floor` compiles to
/// on baseline x86_64: truncate, then step down where truncation rounded up.
#[inline]
fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// Interleaves the low 3 bits of `x` and `y` (x in the even bits).
#[inline]
fn morton3(x: u32, y: u32) -> u32 {
    let spread = |v: u32| (v & 1) | ((v & 2) << 1) | ((v & 4) << 2);
    spread(x) | (spread(y) << 1)
}

/// The bucket of cell `(cx, cy)` in a table of `mask + 1` buckets (see
/// [`SpatialHash::bucket_of_cell`]).
#[inline(always)]
fn bucket_in(mask: u32, cx: i32, cy: i32) -> u32 {
    let inner = morton3(cx as u32 & 7, cy as u32 & 7);
    let tx = (cx >> TILE_SHIFT) as u32;
    let ty = (cy >> TILE_SHIFT) as u32;
    let tile = tx.wrapping_mul(73_856_093) ^ ty.wrapping_mul(19_349_663);
    ((tile << 6) | inner) & mask
}

/// The stable counting sort of `members` (ascending particle indices, all with buckets
/// `bucket(i)` in `lo..lo + starts.len()`) into `sorted`, which begins at position `first`
/// of the whole order; `starts` (zeroed) receives each bucket's start in the whole order.
/// Histogram, inclusive prefix sum (each start is then its bucket's end), and a stable
/// scatter in reverse that moves each start down to its bucket's start: no third pass.
#[inline(always)]
fn counting_sort(
    bucket: impl Fn(u32) -> u32,
    members: impl DoubleEndedIterator<Item = u32> + Clone,
    lo: u32,
    first: usize,
    starts: &mut [u32],
    sorted: &mut [u32],
) {
    for i in members.clone() {
        starts[(bucket(i) - lo) as usize] += 1;
    }
    let mut sum = first as u32;
    for c in starts.iter_mut() {
        sum += *c;
        *c = sum;
    }
    for i in members.rev() {
        let slot = &mut starts[(bucket(i) - lo) as usize];
        *slot -= 1;
        sorted[*slot as usize - first] = i;
    }
}

/// The spatial hash: for each bucket, the range of particles (in sorted order) whose cell
/// maps to it.
#[derive(Debug, Clone, Default)]
pub struct SpatialHash {
    inv_cell: f64,
    mask: u32,
    /// `cell_start[b]..cell_start[b + 1]` is bucket `b`'s range in `sorted`.
    cell_start: Vec<u32>,
    /// Cell of each particle, by particle index.
    cell: Vec<(i32, i32)>,
    /// Particle indices ordered by bucket (stable: ascending index within a bucket).
    sorted: Vec<u32>,
    /// Bucket of each particle, by particle index ([`build`](Self::build)'s scratch; not
    /// renumbered).
    key: Vec<u32>,
    /// Particle indices ordered by coarse bin (the two-level [`build`](Self::build)'s
    /// scratch).
    by_bin: Vec<u32>,
}

/// The coarse bins of [`SpatialHash::build`]'s first level are `1 << BIN_BITS` runs of
/// consecutive buckets (the table has at least as many buckets: `MIN_TABLE_BITS`).
const BIN_BITS: u32 = 6;
const BINS: usize = 1 << BIN_BITS;
const _: () = assert!(BIN_BITS <= MIN_TABLE_BITS);

/// One coarse bin of [`SpatialHash::build`]'s second level: its buckets' part of the
/// starts, its particles' part of the sorted order, and where that part begins.
#[derive(Default)]
struct BinJob<'a> {
    first: u32,
    starts: &'a mut [u32],
    sorted: &'a mut [u32],
}

impl SpatialHash {
    /// An empty hash; [`build`](Self::build) sizes it.
    pub fn new() -> Self {
        Self::default()
    }

    /// The integer cell containing `p`, wrapping in `i32` for coordinates beyond ±2³¹ cells
    /// (far-away particles then share buckets with near ones and are filtered by distance).
    #[inline]
    pub fn cell_of(&self, p: Vec2) -> (i32, i32) {
        // f64 keeps the division exact enough at 1e6·h and beyond; `as i64` saturates.
        (
            floor_i64(p.x as f64 * self.inv_cell) as i32,
            floor_i64(p.y as f64 * self.inv_cell) as i32,
        )
    }

    /// The bucket of cell `(cx, cy)`.
    #[inline]
    pub fn bucket_of_cell(&self, cx: i32, cy: i32) -> u32 {
        bucket_in(self.mask, cx, cy)
    }

    /// Number of particles of the last [`build`](Self::build).
    pub fn len(&self) -> usize {
        self.cell.len()
    }

    /// Whether the last [`build`](Self::build) had no particles.
    pub fn is_empty(&self) -> bool {
        self.cell.is_empty()
    }

    /// Number of buckets.
    pub fn table_len(&self) -> usize {
        self.mask as usize + 1
    }

    /// Rebuilds the hash for `positions` with cell size `h` (plus a tiny slack, see
    /// `CELL_SLACK`). The table has the next power of two ≥ 2·N buckets (at least 64).
    ///
    /// A stable counting sort of the particles by bucket, after every particle's cell and
    /// bucket are computed (in parallel). On one thread, or for up to 32k particles
    /// (`exec::HASH_SERIAL_MAX`), one sort over the whole table. Beyond that on more
    /// threads, two levels: the particles into 64 coarse bins of consecutive buckets (two
    /// serial passes of a few operations each, a histogram and a scatter), then each bin's
    /// counting sort over its own
    /// buckets, the bins in parallel (measured on 2 threads, ns per particle: 3.6–3.8
    /// against 5.3–5.8 for one level, with the loops' start-up not counted; on one thread
    /// the two levels would cost 0.3–0.6 more than one). A stable sort has one result, so
    /// the hash is bitwise the same either way, for any thread count.
    pub fn build(&mut self, positions: &[Vec2], h: f32) {
        let two_level = exec::splits(positions.len(), exec::HASH_SERIAL_MAX);
        self.build_sorted(positions, h, two_level);
    }

    /// [`build`](Self::build) with the sort's levels chosen by the caller (the result is
    /// the same).
    fn build_sorted(&mut self, positions: &[Vec2], h: f32, two_level: bool) {
        let n = positions.len();
        self.inv_cell = 1.0 / (h as f64 * (1.0 + CELL_SLACK));
        let bits = (2 * n.max(1))
            .next_power_of_two()
            .trailing_zeros()
            .max(MIN_TABLE_BITS);
        self.mask = ((1u64 << bits) - 1) as u32;
        let table = self.table_len();

        self.cell.resize(n, (0, 0));
        self.key.resize(n, 0);
        let (mut cell, mut key) = (
            std::mem::take(&mut self.cell),
            std::mem::take(&mut self.key),
        );
        {
            let this = &*self;
            exec::for_each_chunk2(
                &mut cell,
                &mut key,
                exec::CHEAP_SERIAL_MAX,
                |base, cell, key| {
                    for (k, (c, b)) in cell.iter_mut().zip(key.iter_mut()).enumerate() {
                        *c = this.cell_of(positions[base + k]);
                        *b = this.bucket_of_cell(c.0, c.1);
                    }
                },
            );
        }
        self.cell = cell;
        self.key = key;
        let (key, starts, sorted) = (&self.key, &mut self.cell_start, &mut self.sorted);
        let bucket = |i: u32| key[i as usize];
        starts.clear();
        starts.resize(table + 1, 0);
        starts[table] = n as u32;
        sorted.resize(n, 0);
        if !two_level {
            // One level (on one thread, or up to `exec::HASH_SERIAL_MAX` particles).
            counting_sort(bucket, 0..n as u32, 0, 0, &mut starts[..table], sorted);
            return;
        }

        // First level: the particles in bin order, ascending index within a bin.
        let shift = bits - BIN_BITS;
        // The bins cover the table exactly (so `bucket >> shift` < BINS for every
        // particle): tables of up to 2³² buckets, i.e. fewer than 2³¹ particles.
        debug_assert_eq!(BINS << shift, table);
        let bin = |i: u32| (bucket(i) >> shift) as usize & (BINS - 1);
        let mut bin_start = [0u32; BINS + 1];
        for i in 0..n as u32 {
            bin_start[bin(i) + 1] += 1;
        }
        for k in 0..BINS {
            bin_start[k + 1] += bin_start[k];
        }
        let mut next = bin_start;
        self.by_bin.resize(n, 0);
        let by_bin = &mut self.by_bin[..];
        for i in 0..n as u32 {
            let slot = &mut next[bin(i)];
            by_bin[*slot as usize] = i;
            *slot += 1;
        }

        // Second level: each bin's counting sort over its `1 << shift` buckets, straight
        // into its parts of `cell_start` and `sorted`.
        let mut jobs: [BinJob<'_>; BINS] = std::array::from_fn(|_| BinJob::default());
        {
            let (mut starts, mut out) = (&mut starts[..table], &mut sorted[..]);
            for (b, job) in jobs.iter_mut().enumerate() {
                let (s, rest) = starts.split_at_mut(1 << shift);
                let len = (bin_start[b + 1] - bin_start[b]) as usize;
                let (o, rest_out) = out.split_at_mut(len);
                *job = BinJob {
                    first: bin_start[b],
                    starts: s,
                    sorted: o,
                };
                starts = rest;
                out = rest_out;
            }
        }
        let by_bin = &*by_bin;
        exec::for_each_item(&mut jobs, |b, job| {
            let first = job.first as usize;
            let members = by_bin[first..first + job.sorted.len()].iter().copied();
            counting_sort(
                bucket,
                members,
                (b << shift) as u32,
                first,
                job.starts,
                job.sorted,
            );
        });
    }

    /// Updates the hash for particles that were just renumbered into its
    /// [`sorted`](Self::sorted) order (particle `sorted[k]` moved to index `k`), with
    /// unchanged positions, `positions` being the renumbered ones: exactly what
    /// [`build`](Self::build) would produce for them (the buckets keep their ranges, and
    /// within each the new indices ascend, as the stable sort gives), at the cost of the
    /// cells computed again instead of a sort.
    pub(crate) fn renumber_to_sorted(&mut self, positions: &[Vec2]) {
        debug_assert_eq!(positions.len(), self.cell.len());
        // The cells from the renumbered positions (the same as cell[sorted[k]], with no
        // second column of cells to gather into), then sorted[k] = k; both in parallel.
        let mut cell = std::mem::take(&mut self.cell);
        {
            let this = &*self;
            exec::map_cheap(&mut cell, |k| this.cell_of(positions[k]));
        }
        self.cell = cell;
        exec::map_cheap(&mut self.sorted, |k| k as u32);
    }

    /// The range in [`sorted`](Self::sorted) of bucket `b`: empty for a bucket beyond
    /// [`table_len`](Self::table_len) or before the first [`build`](Self::build).
    #[inline]
    pub fn bucket_range(&self, b: u32) -> Range<usize> {
        match (
            self.cell_start.get(b as usize),
            self.cell_start.get(b as usize + 1),
        ) {
            (Some(&start), Some(&end)) => start as usize..end as usize,
            _ => 0..0,
        }
    }

    /// Particle indices in bucket order.
    pub fn sorted(&self) -> &[u32] {
        &self.sorted
    }

    /// The cell of particle `i` as computed by the last [`build`](Self::build).
    ///
    /// # Panics
    /// If `i` is not below [`len`](Self::len), as slice indexing does.
    #[inline]
    pub fn particle_cell(&self, i: usize) -> (i32, i32) {
        self.cell[i]
    }

    /// The nine ranges of [`sorted`](Self::sorted) holding the particles of the 3×3 cells
    /// around cell `(cx, cy)`: a superset of the particles within `h` of any point in that
    /// cell, each exactly once.
    #[inline(always)]
    pub fn cell_neighborhood(&self, cx: i32, cy: i32) -> [Range<usize>; 9] {
        // A loop, not `array::from_fn`, whose closure was not inlined into the list build.
        let mut out: [Range<usize>; 9] = Default::default();
        for (k, range) in out.iter_mut().enumerate() {
            let (dx, dy) = ((k % 3) as i32 - 1, (k / 3) as i32 - 1);
            *range =
                self.bucket_range(self.bucket_of_cell(cx.wrapping_add(dx), cy.wrapping_add(dy)));
        }
        out
    }

    /// Calls `f(i)` once for every particle `i` whose cell (from the last
    /// [`build`](Self::build)) overlaps the rectangle `min..=max`, in a deterministic order.
    /// Every particle whose build position lies in the rectangle is visited; some just
    /// outside it may be too (callers test the exact shape).
    ///
    /// Cost: the cells of the rectangle, or one pass over all particles when the rectangle
    /// spans more cells than there are particles. A non-finite or empty rectangle visits
    /// nothing.
    pub fn for_each_in_rect(&self, min: Vec2, max: Vec2, mut f: impl FnMut(usize)) {
        if !(min.is_finite() && max.is_finite()) || min.x > max.x || min.y > max.y {
            return;
        }
        let (x0, y0) = self.cell_of(min);
        let (x1, y1) = self.cell_of(max);
        // Cell indices wrap in i32: a rectangle 2³¹ cells wide or more, or one whose ends
        // wrapped past each other, cannot be told by cells. Every particle is a candidate
        // then (the callers test the exact shape).
        let span = |lo: f32, hi: f32| (hi as f64 - lo as f64) * self.inv_cell;
        let limit = i32::MAX as f64;
        let wraps =
            x1 < x0 || y1 < y0 || !(span(min.x, max.x) < limit && span(min.y, max.y) < limit);
        if wraps {
            (0..self.cell.len()).for_each(f);
            return;
        }
        let in_rect = |(cx, cy): (i32, i32)| cx >= x0 && cx <= x1 && cy >= y0 && cy <= y1;
        // Each span is in 1..=2³¹ now, so the product fits in u64.
        let cells = (x1 as i64 - x0 as i64 + 1) as u64 * (y1 as i64 - y0 as i64 + 1) as u64;
        if cells > self.cell.len() as u64 {
            // Large (or wrapped) rectangles: one pass over the particles is cheaper.
            for (i, &(cx, cy)) in self.cell.iter().enumerate() {
                if in_rect((cx, cy)) {
                    f(i);
                }
            }
            return;
        }
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                for k in self.bucket_range(self.bucket_of_cell(cx, cy)) {
                    let i = self.sorted[k] as usize;
                    // Buckets are shared by cells that hash alike: keep only this cell's
                    // particles, so each particle is visited once.
                    if self.cell[i] == (cx, cy) {
                        f(i);
                    }
                }
            }
        }
    }

    /// Heap bytes held (capacities), for memory reports.
    pub fn heap_bytes(&self) -> usize {
        let words = self.cell_start.capacity()
            + self.sorted.capacity()
            + self.key.capacity()
            + self.by_bin.capacity();
        words * 4 + self.cell.capacity() * 8
    }
}

#[cfg(test)]
mod tests {
    use super::{floor_i64, SpatialHash};
    use glam::Vec2;

    #[test]
    fn renumbering_equals_a_rebuild_of_the_reordered_particles() {
        let mut rng = crate::test_rng(0x9e37_79b9);
        let mut next = move || (rng() % 10_000) as f32 / 10_000.0;
        for n in [0, 1, 2, 5, 300, 4000, 40_000] {
            // A clump too, so some buckets hold many particles.
            let pos: Vec<Vec2> = (0..n)
                .map(|k| match k % 7 {
                    0 => Vec2::new(0.5, 0.5),
                    _ => Vec2::new(4.0 * next() - 2.0, 3.0 * next() - 1.0),
                })
                .collect();
            let mut grid = SpatialHash::new();
            grid.build(&pos, 0.1);
            let reordered: Vec<Vec2> = grid.sorted().iter().map(|&i| pos[i as usize]).collect();
            grid.renumber_to_sorted(&reordered);
            let mut rebuilt = SpatialHash::new();
            rebuilt.build(&reordered, 0.1);
            assert_eq!(grid.sorted, rebuilt.sorted, "n = {n}");
            assert_eq!(grid.cell, rebuilt.cell, "n = {n}");
            assert_eq!(grid.cell_start, rebuilt.cell_start, "n = {n}");
        }
    }

    /// Both levels of the sort against a plain stable sort of the particles by bucket, for
    /// any size: tables of 64 buckets (one bucket per bin), clumps (a seventh of the
    /// particles in one bucket), every particle at one point (one bin), far-apart and
    /// non-finite positions; one hash reused as the count grows and shrinks; and `build`
    /// itself on 1 and 3 threads (two levels on 3 above `exec::HASH_SERIAL_MAX`).
    #[test]
    fn build_is_a_stable_sort_by_bucket() {
        let mut rng = crate::test_rng(0x51ed_270b);
        let mut next = move || (rng() % 100_000) as f32 / 100_000.0;
        let sizes = [0, 1, 3, 31, 32, 33, 500, 2049, 9000, 40_000];
        let mut scenes: Vec<Vec<Vec2>> = sizes
            .iter()
            .map(|&n| {
                (0..n)
                    .map(|k| match k % 7 {
                        0 => Vec2::new(0.25, -0.5),
                        1 if k % 5 == 0 => Vec2::new(1e9 * next(), -3e8),
                        2 if k % 11 == 0 => Vec2::new(f32::NAN, 1.0),
                        _ => Vec2::new(8.0 * next() - 4.0, 6.0 * next()),
                    })
                    .collect()
            })
            .collect();
        scenes.push(vec![Vec2::new(-1.5, 2.0); 700]);
        let check = |grid: &SpatialHash, pos: &[Vec2], what: &str| {
            let n = pos.len();
            let key: Vec<u32> = pos
                .iter()
                .map(|&p| {
                    let (cx, cy) = grid.cell_of(p);
                    grid.bucket_of_cell(cx, cy)
                })
                .collect();
            let mut order: Vec<u32> = (0..n as u32).collect();
            order.sort_by_key(|&i| key[i as usize]);
            assert_eq!(grid.sorted, order, "n = {n}, {what}");
            let mut below = vec![0u32; grid.table_len() + 1];
            for &k in &key {
                below[k as usize + 1] += 1;
            }
            for b in 0..grid.table_len() {
                below[b + 1] += below[b];
            }
            assert_eq!(grid.cell_start, below, "n = {n}, {what}");
            for (i, &p) in pos.iter().enumerate() {
                assert_eq!(grid.particle_cell(i), grid.cell_of(p), "n = {n}, {what}");
            }
        };
        // One hash for each level, reused over the sizes up and then down.
        let mut reused = [SpatialHash::new(), SpatialHash::new()];
        let there_and_back = (0..scenes.len()).chain((0..scenes.len()).rev());
        for s in there_and_back {
            let pos = &scenes[s];
            for (two_level, grid) in [false, true].into_iter().zip(&mut reused) {
                grid.build_sorted(pos, 0.07, two_level);
                check(
                    grid,
                    pos,
                    if two_level { "two levels" } else { "one level" },
                );
            }
        }
        for pos in &scenes {
            for threads in [1, 3] {
                let mut grid = SpatialHash::new();
                #[cfg(feature = "parallel")]
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(|| grid.build(pos, 0.07));
                #[cfg(not(feature = "parallel"))]
                {
                    let _ = threads;
                    grid.build(pos, 0.07);
                }
                check(&grid, pos, "build");
            }
        }
    }

    #[test]
    fn floor_matches_f64_floor() {
        let edge = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999_999,
            -2.999_999,
            1e15 + 0.5,
            -1e15 - 0.5,
            9.3e18,
            -9.3e18,
            1e300,
            -1e300,
            f64::MAX,
            f64::MIN,
        ];
        for x in edge {
            assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
        }
        let mut v = 0.123_456_789f64;
        for _ in 0..10_000 {
            v = (v * 7919.0 + 0.1).sin() * 1e6;
            assert_eq!(floor_i64(v), v.floor() as i64, "{v}");
        }
    }
}
