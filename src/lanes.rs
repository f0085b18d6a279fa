//! SIMD lanes for the pair loops: eight in one AVX2 register where the CPU has it, four in a
//! glam [`Vec4`] elsewhere.
//!
//! Both give bitwise the same results: every lane op is one IEEE operation (no fused
//! multiply-add, no approximate reciprocal or square root), `min`/`max`/`select` follow the
//! same operand rules, and sums are taken in the same order. The pair loops are written
//! once, generic over [`Lanes`], and [`exec`](crate::exec) picks the implementation at run
//! time.
//!
//! The Jacobi pair passes are [`GroupBody`]s: [`group_sums`] takes a group of eight
//! consecutive particles, one per lane, and walks their neighbour rows slot by slot (the
//! lists pad a group's rows to its longest, see [`Neighbors::group`]), so each lane sums
//! its own row in row order, and the particles' own set-up and results are lane
//! operations too, with no horizontal reduction. A lane past its row's length is masked and
//! adds an exact zero; every build runs all of the group's slots (the four-lane build as two
//! quads of particles), so both give the same sums bit for bit.
//!
//! The Gauss–Seidel sweep, which moves particles one at a time, reads one row at a time as
//! a [`PairBody`] ([`row_sums`]): a row of neighbours is read eight at a time
//! ([`octets`]); its last octet is padded with
//! the particle's own index and a lane mask, so a pair loop has no scalar remainder. The
//! pair loops give padded and outside-`h` lanes finite, zero contributions (their distance
//! is replaced by `h` and their kernel weight by zero), so padding never brings in a NaN as
//! long as the offsets between particles, divided by `h`, are finite (always so within
//! [`MAX_STATE_MAGNITUDE`](crate::MAX_STATE_MAGNITUDE)).
//!
//! The four-lane build takes each octet as two quads, summed into two sets of accumulators
//! (the low and high halves of the eight-lane ones), and skips a quad that is all padding.
//! That changes no bit: a padded lane adds or subtracts a zero (of either sign; a finite
//! zero, since a particle's pair terms with itself are finite within the validated
//! parameters and [`MAX_STATE_MAGNITUDE`](crate::MAX_STATE_MAGNITUDE)), and an accumulator
//! that starts at `+0` and is only added to or subtracted from is never `−0` (exact
//! cancellation rounds to `+0`), so a zero leaves it as it is. The rows' sums are
//! those of the eight-lane build (`row_sums_agree_on_both_builds_at_every_length`).
//!
//! The four-lane build compiles, and gives the same bits, with glam's `scalar-math` feature
//! on too (which a dependency can turn on: rapier2d's `enhanced-determinism` does): its mask
//! type is read off glam's own signatures ([`QuadMask`]), and no lane op leans on glam's SIMD
//! types or on an order of operations that differs between glam's backends ([`sum4`]).
//!
//! The neighbour build's candidate test is a lane operation too ([`Lanes::accept_near`]:
//! which candidates lie within a radius, packed in order to the front of a row), so that
//! this module is the crate's one SIMD site and [`exec`](crate::exec)'s dispatch its one
//! run-time pick. The AVX2 build tests eight candidates at a time and packs them with a
//! permutation looked up from the lane mask; on aarch64 the portable build does the same
//! in NEON, eight at a time as two quads (a byte shuffle looked up from the lane mask);
//! elsewhere it is a scalar test and compaction ([`accept_scalar`]). Every build accepts the same candidates
//! in the same order: each computes `(x − pₓ)·(x − pₓ) + (y − p_y)·(y − p_y) < h²` in those
//! IEEE operations (no fused multiply-add), and packing keeps candidate order.

use std::ops::{Add, BitAnd, Div, Mul, Sub};

use glam::{BVec4, BVec4A, Vec2, Vec4};

#[cfg(doc)]
use crate::neighbors::Neighbors;
use crate::neighbors::{Group, GROUP};

/// A register of f32 lanes (eight or four).
pub(crate) trait Floats:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// A mask of as many lanes.
    type M: Copy + BitAnd<Output = Self::M>;
    /// Correctly rounded square root per lane.
    fn sqrt(self) -> Self;
    /// `min` per lane, with the same rule for NaN as glam's [`Vec4::min`] on this target
    /// (on x86_64 SSE's, and glam's scalar `Vec4`'s: the second operand where either is
    /// NaN). No pair body uses it since the relaxation's limiter became per particle; kept,
    /// and tested op by op, for bodies that clamp per lane.
    #[allow(dead_code)]
    fn min(self, other: Self) -> Self;
    /// `max` per lane, with the same NaN rule as [`Vec4::max`] on this target.
    fn max(self, other: Self) -> Self;
    /// `self < other` per lane (false for NaN).
    fn lt(self, other: Self) -> Self::M;
    /// `self <= other` per lane.
    fn le(self, other: Self) -> Self::M;
    /// `self > other` per lane.
    fn gt(self, other: Self) -> Self::M;
    /// `if_true` where `mask` is set, else `if_false`.
    fn select(mask: Self::M, if_true: Self, if_false: Self) -> Self;
    /// Whether any lane of `mask` is set.
    fn any(mask: Self::M) -> bool;
    /// The lanes of `mask` as bits, lane `l` in bit `l`.
    fn bits(mask: Self::M) -> u32;
    /// Writes the lanes to `out[..WIDTH]` (one lane for the scalar `f32`).
    ///
    /// # Panics
    /// If `out` is shorter than the lanes.
    fn store(self, out: &mut [f32]);
    /// `Σ` of the lanes as [`sum4`] adds four; eight lanes are first folded to four as
    /// `lᵢ + lᵢ₊₄`, so both builds sum a row alike.
    fn sum(self) -> f32;
    /// The lanes, in order (for tests).
    #[cfg(test)]
    fn to_vec(self) -> Vec<f32>;
}

/// An implementation of lanes: a zero-sized token whose methods make lane values.
pub(crate) trait Lanes: Copy + 'static {
    /// Lanes per register: 8 or 4.
    const WIDTH: usize;
    /// A register of `WIDTH` lanes.
    type F: Floats;
    /// `x` in every lane.
    fn splat(self, x: f32) -> Self::F;
    /// The first `WIDTH` values of `v`, one per lane.
    ///
    /// # Panics
    /// If `v` is shorter than the lanes.
    fn load(self, v: &[f32]) -> Self::F;
    /// The mask of the lanes below `n` (`n ≤ WIDTH`).
    fn first(self, n: usize) -> <Self::F as Floats>::M;
    /// The four fields of `packed[j[l]]`, one lane per `l < WIDTH`.
    ///
    /// # Safety
    /// `j` must hold at least `WIDTH` indices, and each of the first `WIDTH` must be below
    /// `packed.len()`.
    unsafe fn packed(self, packed: &[[f32; 4]], j: &[u32]) -> [Self::F; 4];
    /// `pos[j[l]]` per lane, as x and y.
    ///
    /// # Safety
    /// As for [`packed`](Self::packed), with `pos`.
    unsafe fn positions(self, pos: &[Vec2], j: &[u32]) -> [Self::F; 2];
    /// `values[j[l]]` per lane.
    ///
    /// # Safety
    /// As for [`packed`](Self::packed), with `values`. No pair body gathers a lone scalar
    /// since the relaxation's limiter became per particle; kept, and tested op by op, for
    /// bodies that read per-particle scalars.
    #[allow(dead_code)]
    unsafe fn gather(self, values: &[f32], j: &[u32]) -> Self::F;
    /// The neighbour build's candidate test: writes `c.j[k]` for each candidate `k` below
    /// `c.len` (at most `N`) with `c.j[k] ≠ i` and
    /// `(c.x[k] − p.x)·(c.x[k] − p.x) + (c.y[k] − p.y)·(c.y[k] − p.y) < h2` to the front of
    /// `out`, in candidate order, and returns how many. The same entries on every build
    /// (see the module docs); the entries of `out` past the count are left unspecified.
    fn accept_near<const N: usize>(
        self,
        c: &mut Candidates<N>,
        p: Vec2,
        i: u32,
        h2: f32,
        out: &mut [u32; N],
    ) -> usize;
}

/// One octet of a neighbour row: eight indices, and how many of them are real (the rest
/// repeat the particle's own index).
pub(crate) struct Octet {
    pub j: [u32; 8],
    pub len: usize,
}

/// `c` (fewer than eight indices, at least one) followed by copies of `pad`.
#[inline(always)]
fn tail(c: &[u32], pad: u32) -> [u32; 8] {
    let last = c.len().max(1) - 1;
    // Branch-free: the tail's length varies from row to row.
    std::array::from_fn(|k| if k <= last { c[k.min(last)] } else { pad })
}

/// The row `row` of particle `i` in octets, the last padded with `i`.
#[inline(always)]
pub(crate) fn octets(row: &[u32], i: usize) -> impl Iterator<Item = Octet> + '_ {
    let pad = i as u32;
    row.chunks(8).map(move |c| match <[u32; 8]>::try_from(c) {
        Ok(j) => Octet { j, len: 8 },
        Err(_) => Octet {
            j: tail(c, pad),
            len: c.len(),
        },
    })
}

/// The arithmetic of a pair loop on one register of neighbours, summed into `K` lane
/// accumulators; [`row_sums`] runs it over a row. A body holds its particle's values
/// already splatted into lanes of `L` (made once per row, not once per octet).
///
/// For the two builds to agree bit for bit (see the module docs), a body must only add to
/// or subtract from its accumulators, give each lane at or beyond `len` an exact (finite)
/// zero, and decide to decline from the first `len` lanes only.
pub(crate) trait PairBody<L: Lanes, const K: usize> {
    /// Adds the pair terms of the neighbours `j[..L::WIDTH]`, of which the first `len` are
    /// real (the rest are the particle itself), to `acc`; `None` where these lanes need the
    /// scalar path instead (a coincident pair).
    ///
    /// # Safety
    /// `j` must hold at least `L::WIDTH` indices, and each of the first `L::WIDTH` must be
    /// below the length of the arrays the body gathers from.
    unsafe fn lanes(&self, l: L, j: &[u32], len: usize, acc: [L::F; K]) -> Option<[L::F; K]>;
}

/// The `K` sums of `body` over the neighbour row `row` of particle `i`, in octets: the
/// same, bit for bit, on either build. An octet the body declines is passed entry by entry
/// (its real ones) to `scalar` instead.
///
/// # Safety
/// Every index in `row`, and `i`, must be below the length of the arrays `body` gathers
/// from.
#[inline(always)]
pub(crate) unsafe fn row_sums<L: Lanes, B: PairBody<L, K>, const K: usize>(
    l: L,
    row: &[u32],
    i: usize,
    body: &B,
    mut scalar: impl FnMut(u32),
) -> [f32; K] {
    let zero = l.splat(0.0);
    if L::WIDTH == 8 {
        let mut acc = [zero; K];
        for o in octets(row, i) {
            // SAFETY: the octet holds row indices and `i` (the caller's guarantee).
            match unsafe { body.lanes(l, &o.j, o.len, acc) } {
                Some(a) => acc = a,
                None => cold_scalar(&o.j[..o.len], &mut scalar),
            }
        }
        let mut out = [0.0; K];
        for (o, a) in out.iter_mut().zip(acc) {
            *o = a.sum();
        }
        return out;
    }
    // Four lanes: each octet as two quads, into the low and high accumulators.
    assert_eq!(L::WIDTH, 4, "lanes are eight or four wide");
    let (mut lo, mut hi) = ([zero; K], [zero; K]);
    for o in octets(row, i) {
        // SAFETY: as above; each quad is four indices of the octet.
        let sums = unsafe {
            body.lanes(l, &o.j[..4], o.len.min(4), lo).and_then(|a| {
                if o.len <= 4 {
                    Some((a, hi))
                } else {
                    body.lanes(l, &o.j[4..], o.len - 4, hi).map(|b| (a, b))
                }
            })
        };
        match sums {
            Some(s) => (lo, hi) = s,
            None => cold_scalar(&o.j[..o.len], &mut scalar),
        }
    }
    // The eight-lane sum folds lane l + 4 onto lane l first: the same here.
    let mut out = [0.0; K];
    for ((o, a), b) in out.iter_mut().zip(lo).zip(hi) {
        *o = (a + b).sum();
    }
    out
}

/// The arithmetic of a pair pass over a [`Group`] of particles, one particle per lane
/// ([`group_sums`] runs it): for each lane, the pair of its particle and one neighbour.
///
/// For every build to agree bit for bit, a body must only add to or subtract from its
/// accumulators, give each lane outside `valid` (and each lane it declines) an exact finite
/// zero, and decline by a rule on the lane's own pair alone.
pub(crate) trait GroupBody<L: Lanes, const K: usize> {
    /// The particles' own values, in lanes.
    type Own: Copy;

    /// The own values of the particles `i[..L::WIDTH]`.
    ///
    /// # Safety
    /// Each of the first `L::WIDTH` indices must be below the length of the arrays the body
    /// gathers from.
    unsafe fn own(&self, l: L, i: &[u32]) -> Self::Own;

    /// Adds the pair terms of each lane in `valid` (its particle, `own`, and its neighbour
    /// `j[lane]`) to `acc`; returns the sums and the lanes of `valid` it declined for the
    /// scalar path instead (coincident pairs, for their safe direction).
    ///
    /// # Safety
    /// As for [`own`](Self::own), with `j`.
    unsafe fn pairs(
        &self,
        l: L,
        own: &Self::Own,
        j: &[u32],
        valid: <L::F as Floats>::M,
        acc: [L::F; K],
    ) -> ([L::F; K], <L::F as Floats>::M);
}

/// The `K` sums of `body` over the rows of the group of particles `first..`, one particle
/// per lane, as `out[k][m]` for particle `first + m` (zero past the group's count). Each
/// lane adds its row's entries in row order, and every build runs the group's `stride`
/// slots, so the sums are the same bit for bit on either build. A pair the body declines
/// is passed as `scalar(m, j)` instead: in slot order for each lane, but the builds
/// interleave the lanes differently (the four-lane build passes lanes 0–3 over all slots,
/// then lanes 4–7), so `scalar` must keep each lane's results apart.
///
/// # Safety
/// Every index in `g`, and `first + m` for each row `m` of `g`, must be below the length of
/// the arrays `body` gathers from.
#[inline(always)]
pub(crate) unsafe fn group_sums<L: Lanes, B: GroupBody<L, K>, const K: usize>(
    l: L,
    g: Group<'_>,
    first: usize,
    body: &B,
    mut scalar: impl FnMut(usize, u32),
) -> [[f32; GROUP]; K] {
    let count = g.lens.len();
    debug_assert!((1..=GROUP).contains(&count));
    debug_assert!(GROUP.is_multiple_of(L::WIDTH));
    debug_assert_eq!(g.indices.len(), g.stride * GROUP);
    // Slot numbers and row lengths are compared as floats: exact below 2²⁴.
    debug_assert!(g.stride < 1 << 24);
    let mut out = [[0.0f32; GROUP]; K];
    // Lanes past the count are never valid (their slots hold the group's first particle).
    let mut lens = [0.0f32; GROUP];
    let mut own = [first as u32; GROUP];
    if let Ok(whole) = <&[u32; GROUP]>::try_from(g.lens) {
        // A whole group converts in one vector (lengths are below 2²⁴, so through `i32`
        // is exact), which the loop's vector load then reads back whole.
        for m in 0..GROUP {
            lens[m] = whole[m] as i32 as f32;
            own[m] = (first + m) as u32;
        }
    } else {
        for m in 0..count {
            lens[m] = g.lens[m] as f32;
            own[m] = (first + m) as u32;
        }
    }
    for half in (0..GROUP).step_by(L::WIDTH) {
        // SAFETY: the caller's guarantee.
        let mine = unsafe { body.own(l, &own[half..]) };
        let lens = l.load(&lens[half..]);
        let mut acc = [l.splat(0.0); K];
        let mut slot = l.splat(0.0);
        for j in g.indices.chunks_exact(GROUP) {
            let j = &j[half..];
            let valid = slot.lt(lens);
            // SAFETY: the caller's guarantee.
            let (a, declined) = unsafe { body.pairs(l, &mine, j, valid, acc) };
            acc = a;
            let bits = L::F::bits(declined);
            if bits != 0 {
                cold_lanes(bits, j, half, &mut scalar);
            }
            slot = slot + l.splat(1.0);
        }
        for (o, a) in out.iter_mut().zip(acc) {
            a.store(&mut o[half..]);
        }
    }
    out
}

/// `scalar(half + m, j[m])` for each lane `m` set in `bits`: the rare path of
/// [`group_sums`].
#[cold]
#[inline(never)]
fn cold_lanes(bits: u32, j: &[u32], half: usize, scalar: &mut impl FnMut(usize, u32)) {
    for (m, &j) in j.iter().enumerate().take(32) {
        if bits & (1 << m) != 0 {
            scalar(half + m, j);
        }
    }
}

/// `scalar(j)` for each of `j`: the rare path of [`row_sums`], kept out of line (inlined,
/// it made the AVX2 viscosity loop keep its accumulators in memory: 3% more instructions).
#[cold]
#[inline(never)]
fn cold_scalar(j: &[u32], scalar: &mut impl FnMut(u32)) {
    j.iter().for_each(|&j| scalar(j));
}

/// Up to `N` candidates of the neighbour build's test ([`Lanes::accept_near`]), as arrays of
/// x, y and index: the first [`len`](Self::len) are real, the rest are stale or zero and
/// never accepted. `N` is a power of two, at least eight (checked at compile time): the SIMD
/// builds read whole registers with no remainder, and the scalar one masks its stores.
pub(crate) struct Candidates<const N: usize> {
    pub x: [f32; N],
    pub y: [f32; N],
    pub j: [u32; N],
    /// How many candidates are real (taken as at most `N`).
    pub len: usize,
    /// Scratch for [`accept_scalar`]'s first pass.
    #[cfg_attr(
        all(target_arch = "aarch64", target_feature = "neon"),
        allow(dead_code)
    )]
    keep: [u8; N],
}

impl<const N: usize> Candidates<N> {
    /// `N` zero candidates, none of them real.
    pub(crate) fn new() -> Self {
        const { assert!(N.is_power_of_two() && N >= 8, "whole octets of candidates") };
        Self {
            x: [0.0; N],
            y: [0.0; N],
            j: [0; N],
            len: 0,
            keep: [0; N],
        }
    }
}

/// The number of set lanes of each mask of eight, for NEON's candidate test: one load, where
/// a popcount moves to the vector unit and back.
#[cfg(all(target_arch = "aarch64", target_feature = "neon"))]
static COUNT8: [u8; 256] = {
    let mut table = [0u8; 256];
    let mut mask = 0;
    while mask < 256 {
        table[mask] = (mask as u8).count_ones() as u8;
        mask += 1;
    }
    table
};

/// [`Lanes::accept_near`] in scalar code: the portable build's where there is no vector
/// compaction (everywhere but aarch64), and the reference the SIMD builds are tested
/// against.
#[cfg_attr(
    all(target_arch = "aarch64", target_feature = "neon"),
    allow(dead_code)
)]
#[inline(always)]
pub(crate) fn accept_scalar<const N: usize>(
    c: &mut Candidates<N>,
    p: Vec2,
    i: u32,
    h2: f32,
    out: &mut [u32; N],
) -> usize {
    // (Slicing checks `len ≤ N` here; the `min` of the SIMD builds made this loop's code
    // worse.)
    let m = c.len;
    let (xs, ys, js) = (&c.x[..m], &c.y[..m], &c.j[..m]);
    // Two passes: a test that vectorises, then a branch-free compaction (about a third
    // of the candidates are neighbours, in no pattern a branch predictor could learn).
    for (((keep, &x), &y), &j) in c.keep[..m].iter_mut().zip(xs).zip(ys).zip(js) {
        let (dx, dy) = (x - p.x, y - p.y);
        *keep = ((dx * dx + dy * dy < h2) & (j != i)) as u8;
    }
    let mut count = 0usize;
    for (&j, &keep) in js.iter().zip(&c.keep[..m]) {
        // count ≤ candidates seen so far < m ≤ N: the mask only drops the bounds check.
        out[count & (N - 1)] = j;
        count += keep as usize;
    }
    count
}

/// The portable build: four lanes in a [`Vec4`].
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Portable;

/// The mask that glam's [`Vec4`] comparisons return and [`Vec4::select`] takes: [`BVec4A`]
/// normally, but [`BVec4`] where glam's `scalar-math` feature is on anywhere in the build
/// (glam's scalar `Vec4` imports `BVec4` under the name `BVec4A`). This crate cannot see
/// glam's features, so the type is read off [`Vec4::cmplt`]'s own signature, by its size:
/// every backend's `BVec4A` (SSE2, NEON, SIMD128, core-simd, scalar) is 16 bytes, `BVec4`
/// (four `bool`s) is 4. The pick is made at compile time and costs nothing at run time (on
/// the SIMD builds this is `BVec4A`, as before); a wrong pick could not compile, since the
/// [`Quad`] methods pass glam's own masks through this type, both ways.
pub(crate) type QuadMask = <MaskOfSize<{ return_size(&Vec4::cmplt) }> as GlamMask>::M;

/// The size of what `f` returns (it is not called).
const fn return_size<F: Fn(Vec4, Vec4) -> R, R>(_: &F) -> usize {
    std::mem::size_of::<R>()
}

/// The glam mask type of `N` bytes, as [`GlamMask::M`] (for [`QuadMask`]).
pub(crate) struct MaskOfSize<const N: usize>;

/// A glam mask type, picked by its size (see [`QuadMask`]).
pub(crate) trait GlamMask {
    /// The mask type.
    type M;
}

impl GlamMask for MaskOfSize<{ std::mem::size_of::<BVec4A>() }> {
    type M = BVec4A;
}

impl GlamMask for MaskOfSize<{ std::mem::size_of::<BVec4>() }> {
    type M = BVec4;
}

/// `(l₀ + l₁) + (l₂ + l₃)`: the order of glam's SSE2, NEON and SIMD128
/// `Vec4::element_sum` (glam's scalar one adds left to right instead), written out so that
/// every build of glam, and the AVX2 build's reduction, sum four lanes alike.
#[inline(always)]
fn sum4(v: Vec4) -> f32 {
    let [a, b, c, d] = v.to_array();
    (a + b) + (c + d)
}

/// Four lanes in a [`Vec4`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Quad(Vec4);

macro_rules! quad_op {
    ($tr:ident, $f:ident) => {
        impl $tr for Quad {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                Quad($tr::$f(self.0, o.0))
            }
        }
    };
}
quad_op!(Add, add);
quad_op!(Sub, sub);
quad_op!(Mul, mul);
quad_op!(Div, div);

impl Floats for Quad {
    type M = QuadMask;
    #[inline(always)]
    fn sqrt(self) -> Self {
        Quad(self.0.sqrt())
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Quad(self.0.min(o.0))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Quad(self.0.max(o.0))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> QuadMask {
        self.0.cmplt(o.0)
    }
    #[inline(always)]
    fn le(self, o: Self) -> QuadMask {
        self.0.cmple(o.0)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> QuadMask {
        self.0.cmpgt(o.0)
    }
    #[inline(always)]
    fn select(m: QuadMask, a: Self, b: Self) -> Self {
        Quad(Vec4::select(m, a.0, b.0))
    }
    #[inline(always)]
    fn store(self, out: &mut [f32]) {
        self.0.write_to_slice(&mut out[..4]);
    }
    #[inline(always)]
    fn any(m: QuadMask) -> bool {
        m.any()
    }
    #[inline(always)]
    fn bits(m: QuadMask) -> u32 {
        m.bitmask()
    }
    #[inline(always)]
    fn sum(self) -> f32 {
        sum4(self.0)
    }
    #[cfg(test)]
    fn to_vec(self) -> Vec<f32> {
        self.0.to_array().to_vec()
    }
}

impl Lanes for Portable {
    const WIDTH: usize = 4;
    type F = Quad;

    #[inline(always)]
    fn load(self, v: &[f32]) -> Quad {
        Quad(Vec4::from_slice(&v[..4]))
    }
    #[inline(always)]
    fn splat(self, x: f32) -> Quad {
        Quad(Vec4::splat(x))
    }
    #[inline(always)]
    fn first(self, n: usize) -> QuadMask {
        // Lane numbers compared with n (cheaper than building a mask from four bools).
        const LANE: Vec4 = Vec4::new(0.0, 1.0, 2.0, 3.0);
        LANE.cmplt(Vec4::splat(n as f32))
    }
    #[inline(always)]
    unsafe fn packed(self, packed: &[[f32; 4]], j: &[u32]) -> [Quad; 4] {
        // SAFETY: the caller guarantees four indices, each in bounds.
        let at = |l: usize| unsafe { *packed.get_unchecked(*j.get_unchecked(l) as usize) };
        let t = glam::Mat4::from_cols_array_2d(&[at(0), at(1), at(2), at(3)]).transpose();
        [
            Quad(t.x_axis),
            Quad(t.y_axis),
            Quad(t.z_axis),
            Quad(t.w_axis),
        ]
    }
    #[inline(always)]
    unsafe fn positions(self, pos: &[Vec2], j: &[u32]) -> [Quad; 2] {
        // SAFETY: the caller guarantees four indices, each in bounds.
        let p: [Vec2; 4] =
            std::array::from_fn(|l| unsafe { *pos.get_unchecked(*j.get_unchecked(l) as usize) });
        [
            Quad(Vec4::new(p[0].x, p[1].x, p[2].x, p[3].x)),
            Quad(Vec4::new(p[0].y, p[1].y, p[2].y, p[3].y)),
        ]
    }
    #[inline(always)]
    unsafe fn gather(self, values: &[f32], j: &[u32]) -> Quad {
        // SAFETY: the caller guarantees four indices, each in bounds.
        let v: [f32; 4] =
            std::array::from_fn(|l| unsafe { *values.get_unchecked(*j.get_unchecked(l) as usize) });
        Quad(Vec4::from_array(v))
    }
    #[inline(always)]
    fn accept_near<const N: usize>(
        self,
        c: &mut Candidates<N>,
        p: Vec2,
        i: u32,
        h2: f32,
        out: &mut [u32; N],
    ) -> usize {
        // SAFETY: NEON is on for the whole build (the cfg).
        #[cfg(all(target_arch = "aarch64", target_feature = "neon"))]
        return unsafe { neon::accept_near(c, p, i, h2, out) };
        #[cfg(not(all(target_arch = "aarch64", target_feature = "neon")))]
        accept_scalar(c, p, i, h2, out)
    }
}

/// The portable build's candidate test on aarch64, in NEON (every aarch64 CPU has it; the
/// test's lanes need no glam type, so this holds with glam's `scalar-math` on too).
#[cfg(all(target_arch = "aarch64", target_feature = "neon"))]
mod neon {
    use std::arch::aarch64::*;

    use glam::Vec2;

    use super::{Candidates, COUNT8};

    /// For each mask of eight lanes, the bytes of its set lanes' `u32`s in ascending lane
    /// order, then `0xff` (a zero byte from `tbl`): the byte shuffle that packs those lanes
    /// of a pair of registers to the front.
    static PACK8: [[u8; 32]; 256] = {
        let mut table = [[0xffu8; 32]; 256];
        let mut mask = 0;
        while mask < 256 {
            let (mut n, mut lane) = (0, 0);
            while lane < 8 {
                if (mask >> lane) & 1 == 1 {
                    let mut b = 0;
                    while b < 4 {
                        table[mask][4 * n + b] = (4 * lane + b) as u8;
                        b += 1;
                    }
                    n += 1;
                }
                lane += 1;
            }
            mask += 1;
        }
        table
    };

    /// [`Lanes::accept_near`](super::Lanes::accept_near) eight candidates at a time, as two
    /// quads. (Safe to call where NEON is on; `#[target_feature]` makes its intrinsics safe
    /// here, and it is inlined into its caller, built with NEON too.)
    #[inline]
    #[target_feature(enable = "neon")]
    pub(super) fn accept_near<const N: usize>(
        c: &Candidates<N>,
        p: Vec2,
        i: u32,
        h2: f32,
        out: &mut [u32; N],
    ) -> usize {
        const { assert!(N.is_power_of_two() && N >= 8, "whole octets of candidates") };
        let m = c.len.min(N);
        let (px, py, h2v, iv) = (
            vdupq_n_f32(p.x),
            vdupq_n_f32(p.y),
            vdupq_n_f32(h2),
            vdupq_n_u32(i),
        );
        // Lane l's bit, 1 << l, in eight u16 lanes.
        let lane_bit = vcombine_u16(
            vcreate_u16(0x0008_0004_0002_0001),
            vcreate_u16(0x0080_0040_0020_0010),
        );
        let mut count = 0usize;
        // The octet at k, its lanes at or past m masked off by `mask`.
        let mut octet = |k: usize, mask: usize| {
            // SAFETY: k is a multiple of 8 below m ≤ N (a multiple of 8), so the lanes
            // k..k + 8 lie inside the arrays (those at or past m hold stale values and are
            // masked off).
            let (x, y, j) = unsafe {
                (
                    vld1q_f32_x2(c.x.as_ptr().add(k)),
                    vld1q_f32_x2(c.y.as_ptr().add(k)),
                    vld1q_u32_x2(c.j.as_ptr().add(k)),
                )
            };
            let keep = |x, y, j| {
                let (dx, dy) = (vsubq_f32(x, px), vsubq_f32(y, py));
                let r2 = vaddq_f32(vmulq_f32(dx, dx), vmulq_f32(dy, dy));
                // `<` is false for NaN, as the scalar test's.
                vreinterpretq_u16_u32(vbicq_u32(vcltq_f32(r2, h2v), vceqq_u32(j, iv)))
            };
            // The two quads' masks as eight u16 lanes, then as eight bits.
            let keep = vuzp1q_u16(keep(x.0, y.0, j.0), keep(x.1, y.1, j.1));
            let bits = vaddvq_u16(vandq_u16(keep, lane_bit)) as usize & mask;
            let order = &PACK8[bits];
            let j = uint8x16x2_t(vreinterpretq_u8_u32(j.0), vreinterpretq_u8_u32(j.1));
            // SAFETY: `order` is 32 readable bytes; count ≤ k, so the 32-byte store at count
            // lies inside `out`.
            unsafe {
                let order = vld1q_u8_x2(order.as_ptr());
                let packed = uint8x16x2_t(vqtbl2q_u8(j, order.0), vqtbl2q_u8(j, order.1));
                vst1q_u8_x2(out.as_mut_ptr().add(count).cast(), packed);
            }
            count += COUNT8[bits] as usize;
        };
        let whole = m & !7;
        let mut k = 0usize;
        while k < whole {
            octet(k, 0xff);
            k += 8;
        }
        if whole < m {
            octet(whole, (1 << (m - whole)) - 1);
        }
        count
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use avx2::Avx2;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;
    use std::ops::{Add, BitAnd, Div, Mul, Sub};

    use glam::Vec2;

    use super::{Candidates, Floats, Lanes};

    /// For each 8-lane mask, the indices of its set lanes in ascending order, one per byte
    /// from the lowest (the rest 0): the permutation that packs those lanes to the front.
    /// (A `const`, not a `static`: its one use takes the address directly, not through the
    /// global offset table.)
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

    /// The AVX2 build. A value of this type exists only where the CPU has AVX2 (its only
    /// constructor is `unsafe` and says so), and so does every [`Avx8`], which only it
    /// makes: that is what makes their safe methods sound.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct Avx2(());

    impl Avx2 {
        /// # Safety
        /// The CPU must have AVX2.
        #[inline(always)]
        pub(crate) unsafe fn new_unchecked() -> Self {
            Avx2(())
        }
    }

    /// Eight lanes in one AVX register (made only by [`Avx2`]).
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct Avx8(__m256);

    /// A mask of eight lanes (all bits set or clear per lane).
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct AvxMask(__m256);

    // SAFETY (every `unsafe` block below): an `Avx8` or `AvxMask` exists only where the CPU
    // has AVX2 (see `Avx2`); the intrinsics need at most AVX2.
    impl BitAnd for AvxMask {
        type Output = Self;
        #[inline(always)]
        fn bitand(self, o: Self) -> Self {
            AvxMask(unsafe { _mm256_and_ps(self.0, o.0) })
        }
    }

    macro_rules! avx_op {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl $tr for Avx8 {
                type Output = Self;
                #[inline(always)]
                fn $f(self, o: Self) -> Self {
                    Avx8(unsafe { $intr(self.0, o.0) })
                }
            }
        };
    }
    avx_op!(Add, add, _mm256_add_ps);
    avx_op!(Sub, sub, _mm256_sub_ps);
    avx_op!(Mul, mul, _mm256_mul_ps);
    avx_op!(Div, div, _mm256_div_ps);

    impl Floats for Avx8 {
        type M = AvxMask;
        #[inline(always)]
        fn sqrt(self) -> Self {
            Avx8(unsafe { _mm256_sqrt_ps(self.0) })
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            Avx8(unsafe { _mm256_min_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            Avx8(unsafe { _mm256_max_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn lt(self, o: Self) -> AvxMask {
            AvxMask(unsafe { _mm256_cmp_ps::<_CMP_LT_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn le(self, o: Self) -> AvxMask {
            AvxMask(unsafe { _mm256_cmp_ps::<_CMP_LE_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn gt(self, o: Self) -> AvxMask {
            AvxMask(unsafe { _mm256_cmp_ps::<_CMP_GT_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn select(m: AvxMask, a: Self, b: Self) -> Self {
            Avx8(unsafe { _mm256_blendv_ps(b.0, a.0, m.0) })
        }
        #[inline(always)]
        fn store(self, out: &mut [f32]) {
            let out = &mut out[..8];
            // SAFETY: AVX2 present (as for every `Avx8` method); `out` is 32 writable bytes.
            unsafe { _mm256_storeu_ps(out.as_mut_ptr(), self.0) };
        }
        #[inline(always)]
        fn any(m: AvxMask) -> bool {
            unsafe { _mm256_movemask_ps(m.0) != 0 }
        }
        #[inline(always)]
        fn bits(m: AvxMask) -> u32 {
            unsafe { _mm256_movemask_ps(m.0) as u32 }
        }
        #[inline(always)]
        fn sum(self) -> f32 {
            // SAFETY: as above.
            unsafe {
                // lᵢ + lᵢ₊₄, then [`sum4`]'s order in SSE: lane 0 becomes (l₀ + l₁) + (l₂ + l₃).
                // (The instructions of glam's SSE2 `element_sum`, written here because
                // glam's `Vec4` is no `__m128` with its `scalar-math` feature on.)
                let v = _mm_add_ps(
                    _mm256_castps256_ps128(self.0),
                    _mm256_extractf128_ps::<1>(self.0),
                );
                let v = _mm_add_ps(v, _mm_shuffle_ps::<0b00_11_00_01>(v, v));
                let v = _mm_add_ps(v, _mm_shuffle_ps::<0b00_00_00_10>(v, v));
                _mm_cvtss_f32(v)
            }
        }
        #[cfg(test)]
        fn to_vec(self) -> Vec<f32> {
            let mut out = [0.0f32; 8];
            // SAFETY: as above; `out` is 32 writable bytes.
            unsafe { _mm256_storeu_ps(out.as_mut_ptr(), self.0) };
            out.to_vec()
        }
    }

    /// Lanes 0–3 from `lo`, 4–7 from `hi`.
    #[inline(always)]
    fn join(lo: __m128, hi: __m128) -> __m256 {
        // SAFETY: called only from `Avx2` methods (AVX2 present).
        unsafe { _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo), hi) }
    }

    impl Lanes for Avx2 {
        const WIDTH: usize = 8;
        type F = Avx8;

        #[inline(always)]
        fn load(self, v: &[f32]) -> Avx8 {
            let v = &v[..8];
            // SAFETY: AVX2 present; `v` is 32 readable bytes.
            Avx8(unsafe { _mm256_loadu_ps(v.as_ptr()) })
        }
        #[inline(always)]
        fn splat(self, x: f32) -> Avx8 {
            Avx8(unsafe { _mm256_set1_ps(x) })
        }
        #[inline(always)]
        fn first(self, n: usize) -> AvxMask {
            // One load from a table (cheaper than comparing lane numbers with n).
            static FIRST: [[i32; 8]; 9] = {
                let mut t = [[0i32; 8]; 9];
                let mut n = 0;
                while n <= 8 {
                    let mut l = 0;
                    while l < n {
                        t[n][l] = -1;
                        l += 1;
                    }
                    n += 1;
                }
                t
            };
            // SAFETY: AVX2 present; the row is 32 readable bytes.
            unsafe { AvxMask(_mm256_loadu_ps(FIRST[n.min(8)].as_ptr().cast())) }
        }
        #[inline(always)]
        unsafe fn packed(self, packed: &[[f32; 4]], j: &[u32]) -> [Avx8; 4] {
            let row = |l: usize| {
                // SAFETY: the caller guarantees the index is in bounds, so the 16 bytes are
                // readable; AVX2 present.
                unsafe { _mm_loadu_ps(packed.get_unchecked(*j.get_unchecked(l) as usize).as_ptr()) }
            };
            unsafe {
                // Rows (l, l + 4) side by side, then a 4×4 transpose within each half.
                let a = join(row(0), row(4));
                let b = join(row(1), row(5));
                let c = join(row(2), row(6));
                let d = join(row(3), row(7));
                let ab_lo = _mm256_unpacklo_ps(a, b); // x0 x1 y0 y1
                let ab_hi = _mm256_unpackhi_ps(a, b); // z0 z1 w0 w1
                let cd_lo = _mm256_unpacklo_ps(c, d);
                let cd_hi = _mm256_unpackhi_ps(c, d);
                let x = _mm256_castpd_ps(_mm256_unpacklo_pd(
                    _mm256_castps_pd(ab_lo),
                    _mm256_castps_pd(cd_lo),
                ));
                let y = _mm256_castpd_ps(_mm256_unpackhi_pd(
                    _mm256_castps_pd(ab_lo),
                    _mm256_castps_pd(cd_lo),
                ));
                let z = _mm256_castpd_ps(_mm256_unpacklo_pd(
                    _mm256_castps_pd(ab_hi),
                    _mm256_castps_pd(cd_hi),
                ));
                let w = _mm256_castpd_ps(_mm256_unpackhi_pd(
                    _mm256_castps_pd(ab_hi),
                    _mm256_castps_pd(cd_hi),
                ));
                [Avx8(x), Avx8(y), Avx8(z), Avx8(w)]
            }
        }
        #[inline(always)]
        unsafe fn positions(self, pos: &[Vec2], j: &[u32]) -> [Avx8; 2] {
            let p = |l: usize| {
                // SAFETY: the caller guarantees the index is in bounds; AVX2 present.
                // (x, y, 0, 0) as one 8-byte load.
                unsafe {
                    let q: *const Vec2 = pos.get_unchecked(*j.get_unchecked(l) as usize);
                    // An unaligned 8-byte load (`Vec2` is only 4-byte aligned).
                    _mm_castsi128_ps(_mm_loadl_epi64(q.cast()))
                }
            };
            unsafe {
                // (x0 y0 x1 y1 | x4 y4 x5 y5) and (x2 y2 x3 y3 | x6 y6 x7 y7).
                let a = join(_mm_movelh_ps(p(0), p(1)), _mm_movelh_ps(p(4), p(5)));
                let b = join(_mm_movelh_ps(p(2), p(3)), _mm_movelh_ps(p(6), p(7)));
                let x = _mm256_shuffle_ps::<0b10_00_10_00>(a, b);
                let y = _mm256_shuffle_ps::<0b11_01_11_01>(a, b);
                [Avx8(x), Avx8(y)]
            }
        }
        #[inline(always)]
        unsafe fn gather(self, values: &[f32], j: &[u32]) -> Avx8 {
            // Scalar loads: faster here than `vgatherdps` (measured 30% slower on the step).
            // SAFETY: the caller guarantees every index is in bounds.
            let v: [f32; 8] = std::array::from_fn(|l| unsafe {
                *values.get_unchecked(*j.get_unchecked(l) as usize)
            });
            // SAFETY: AVX2 present; `v` is 32 readable bytes.
            Avx8(unsafe { _mm256_loadu_ps(v.as_ptr()) })
        }
        /// Eight candidates at a time: the test in AVX2 lanes, then the accepted lanes packed
        /// to the front with a permutation looked up from the lane mask ([`PACK`]).
        #[inline(always)]
        fn accept_near<const N: usize>(
            self,
            c: &mut Candidates<N>,
            p: Vec2,
            i: u32,
            h2: f32,
            out: &mut [u32; N],
        ) -> usize {
            const { assert!(N.is_power_of_two() && N >= 8, "whole octets of candidates") };
            let m = c.len.min(N);
            // SAFETY: AVX2 present.
            let (px, py, h2v, iv) = unsafe {
                (
                    _mm256_set1_ps(p.x),
                    _mm256_set1_ps(p.y),
                    _mm256_set1_ps(h2),
                    _mm256_set1_epi32(i as i32),
                )
            };
            let mut count = 0usize;
            let mut k = 0usize;
            while k < m {
                // SAFETY: AVX2 present. k is a multiple of 8 below m ≤ N (a multiple of 8),
                // so the lanes k..k + 8 lie inside the arrays (those at or past m hold stale
                // values and are masked off); count ≤ k, so the 8-lane store at count lies
                // inside `out`.
                unsafe {
                    let x = _mm256_loadu_ps(c.x.as_ptr().add(k));
                    let y = _mm256_loadu_ps(c.y.as_ptr().add(k));
                    let j = _mm256_loadu_si256(c.j.as_ptr().add(k).cast());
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
                    _mm256_storeu_si256(out.as_mut_ptr().add(count).cast(), packed);
                    // (A table lookup instead, as NEON's, measured 5% slower here.)
                    count += bits.count_ones() as usize;
                }
                k += 8;
            }
            count
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every op on a set of awkward values (zeros of both signs, NaN, ∞, denormals), and the
    /// gathers, for the `L::WIDTH` lanes of `j`: the bits of every lane of every result, and
    /// the `any` flags (one per register).
    fn exercise<L: Lanes>(l: L, j: &[u32]) -> (Vec<Vec<u32>>, Vec<bool>) {
        let vals = [
            0.0f32,
            -0.0,
            1.0,
            -1.5,
            f32::NAN,
            f32::INFINITY,
            1e-40,
            3.25e7,
        ];
        let packed: Vec<[f32; 4]> = (0..8)
            .map(|k| std::array::from_fn(|f| vals[(k + f) % 8] * (f as f32 + 0.5)))
            .collect();
        let pos: Vec<Vec2> = (0..8).map(|k| Vec2::new(vals[k], vals[7 - k])).collect();
        let (mut out, mut flags) = (Vec::new(), Vec::new());
        // SAFETY: every index is below 8, the length of each array, and `j` has WIDTH.
        let [a, b, c, d] = unsafe { l.packed(&packed, j) };
        let [px, py] = unsafe { l.positions(&pos, j) };
        let g = unsafe { l.gather(&vals, j) };
        let mut push = |x: L::F| out.push(x.to_vec().into_iter().map(f32::to_bits).collect());
        for x in [a, b, c, d, px, py, g] {
            push(x);
        }
        for (x, y) in [(a, b), (b, c), (px, g), (g, d)] {
            push(x + y);
            push(x - y);
            push(x * y);
            push(x / y);
            push(x.sqrt());
            push(x.min(y));
            push(x.max(y));
            let one = l.splat(1.0);
            let zero = l.splat(0.0);
            push(L::F::select(x.lt(y), one, zero));
            push(L::F::select(x.le(y) & y.gt(x), x, y));
            flags.push(L::F::any(x.gt(y)));
            flags.push(L::F::any(x.lt(y) & y.lt(x)));
        }
        (out, flags)
    }

    #[test]
    // The halves are compared with the eight-lane build, which only x86_64 has.
    #[cfg_attr(not(target_arch = "x86_64"), allow(unused_variables))]
    fn builds_agree_bit_for_bit() {
        let j = [3u32, 0, 7, 7, 1, 6, 2, 5];
        // The portable build on each half, lane by lane beside the eight-lane build.
        let (lo, lo_any) = exercise(Portable, &j[..4]);
        let (hi, hi_any) = exercise(Portable, &j[4..]);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 checked just above.
            let (avx, avx_any) = unsafe { exercise(Avx2::new_unchecked(), &j) };
            assert_eq!(avx.len(), lo.len());
            for (k, v) in avx.iter().enumerate() {
                let halves: Vec<u32> = lo[k].iter().chain(&hi[k]).copied().collect();
                assert_eq!(*v, halves, "op {k}");
            }
            // One flag per register: the eight-lane one is the halves' flags or-ed.
            let either: Vec<bool> = lo_any.iter().zip(&hi_any).map(|(a, b)| a | b).collect();
            assert_eq!(avx_any, either);
            assert!(either.contains(&true) && either.contains(&false));
        }
        // The portable build against scalar arithmetic, lane by lane, for the plain ops.
        let vals = [0.5f32, -2.0, 3.0, 1e-3];
        let x = Quad(Vec4::from_array(vals));
        let y = Portable.splat(0.75);
        let got = (x / y - x * y).to_vec();
        for (l, v) in vals.iter().enumerate() {
            assert_eq!(got[l].to_bits(), (v / 0.75 - v * 0.75).to_bits());
        }
    }

    #[test]
    fn sums_agree_on_awkward_values() {
        let awkward = [0.0f32, -0.0, 1e-40, -1e-40, 3.0e38, -3.0e38, 1.0, f32::NAN];
        let idx: Vec<u32> = (0..8).collect();
        let mut rng = 0x2545_f491u32;
        for _ in 0..500 {
            let v: Vec<f32> = (0..8)
                .map(|_| {
                    rng ^= rng << 13;
                    rng ^= rng >> 17;
                    rng ^= rng << 5;
                    // Mostly the awkward set (NaN rarely), ∞ now and then, sometimes an
                    // ordinary number.
                    match rng % 11 {
                        9 => f32::INFINITY,
                        10 => (rng >> 8) as f32 * 1e-3,
                        k => awkward[k as usize % 7 + usize::from(rng.is_multiple_of(97))],
                    }
                })
                .collect();
            // SAFETY: the indices are below 8.
            let (lo, hi) = unsafe {
                (
                    Portable.gather(&v, &idx[..4]),
                    Portable.gather(&v, &idx[4..]),
                )
            };
            // What `row_sums` gives on the portable build.
            let portable = (lo + hi).sum();
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 checked just above; the indices are below 8.
                let avx = unsafe { Avx2::new_unchecked().gather(&v, &idx).sum() };
                assert_eq!(avx.to_bits(), portable.to_bits(), "{v:?}");
            }
            let _ = portable;
        }
    }

    fn first_lanes<L: Lanes>(l: L, n: usize) -> Vec<f32> {
        L::F::select(l.first(n), l.splat(1.0), l.splat(0.0)).to_vec()
    }

    #[test]
    fn first_sets_the_lanes_below_n() {
        for n in 0..=8 {
            let want: Vec<f32> = (0..8).map(|l| if l < n { 1.0 } else { 0.0 }).collect();
            if n <= 4 {
                assert_eq!(first_lanes(Portable, n), want[..4], "n = {n}");
            }
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 checked just above.
                let avx = unsafe { Avx2::new_unchecked() };
                assert_eq!(first_lanes(avx, n), want, "n = {n}");
            }
        }
    }

    #[test]
    fn octets_pad_the_last_with_the_particle() {
        let row: Vec<u32> = (10..29).collect();
        let o: Vec<Octet> = octets(&row, 3).collect();
        assert_eq!(o.len(), 3);
        assert_eq!(o[2].len, 3);
        assert_eq!(o[2].j, [26, 27, 28, 3, 3, 3, 3, 3]);
        assert_eq!(o[0].j, [10, 11, 12, 13, 14, 15, 16, 17]);
        assert_eq!(octets(&[], 0).count(), 0);
    }

    /// A pair loop shaped like the real ones: a kernel weight that is zero outside a radius
    /// and on the padding, accumulated with a signed direction, and the scalar path for
    /// lanes where a value is below a threshold.
    struct Test<'a, F> {
        values: &'a [f32],
        me: F,
    }

    impl<L: Lanes> PairBody<L, 2> for Test<'_, L::F> {
        unsafe fn lanes(&self, l: L, j: &[u32], len: usize, acc: [L::F; 2]) -> Option<[L::F; 2]> {
            // SAFETY: the caller's guarantee.
            let v = unsafe { l.gather(self.values, j) };
            let d = v - self.me;
            let inside = d.lt(l.splat(1.0)) & d.gt(l.splat(-1.0)) & l.first(len);
            if L::F::any(v.lt(l.splat(-5.0)) & l.first(len)) {
                return None;
            }
            let w = L::F::select(inside, l.splat(1.0) - d * d, l.splat(0.0));
            Some([acc[0] - w * d, acc[1] + w])
        }
    }

    fn sums<L: Lanes>(l: L, values: &[f32], row: &[u32], i: usize) -> ([u32; 2], Vec<u32>) {
        let body = Test {
            values,
            me: l.splat(values[i]),
        };
        let mut scalar = Vec::new();
        // SAFETY: every index in `row`, and `i`, is below `values.len()`.
        let s = unsafe { row_sums(l, row, i, &body, |j| scalar.push(j)) };
        (s.map(f32::to_bits), scalar)
    }

    /// 64 per-particle values for the sum tests: some −0, some −9 (which the test bodies
    /// decline), the rest of both signs.
    fn test_values() -> Vec<f32> {
        (0..64)
            .map(|k| match k % 13 {
                0 => -0.0,
                5 => -9.0,
                _ => ((k * 37 % 29) as f32 - 14.0) * 0.07,
            })
            .collect()
    }

    #[test]
    fn row_sums_agree_on_both_builds_at_every_length() {
        let values = test_values();
        let i = 1;
        for len in 0..=26 {
            // Rows with and without a value that takes the scalar path.
            for start in [2, 6] {
                let row: Vec<u32> = (start..start + len as u32).collect();
                let portable = sums(Portable, &values, &row, i);
                // The padding lanes are exact no-ops: the eight-lane sums without skipping
                // a quad, written out.
                let mut want = [Vec4::ZERO; 4];
                let mut scalar = Vec::new();
                for o in octets(&row, i) {
                    let mut acc = want;
                    let mut ok = true;
                    for h in 0..2 {
                        let body = Test {
                            values: &values,
                            me: Portable.splat(values[i]),
                        };
                        let n = o.len.saturating_sub(4 * h).min(4);
                        let a = [Quad(acc[2 * h]), Quad(acc[2 * h + 1])];
                        // SAFETY: the row's indices and `i` are below 64.
                        match unsafe { body.lanes(Portable, &o.j[4 * h..], n, a) } {
                            Some([x, y]) => (acc[2 * h], acc[2 * h + 1]) = (x.0, y.0),
                            None => ok = false,
                        }
                    }
                    if ok {
                        want = acc;
                    } else {
                        scalar.extend_from_slice(&o.j[..o.len]);
                    }
                }
                let want = [
                    Quad(want[0] + want[2]).sum().to_bits(),
                    Quad(want[1] + want[3]).sum().to_bits(),
                ];
                assert_eq!(portable, (want, scalar.clone()), "len {len}, start {start}");
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: AVX2 checked just above.
                    let avx = sums(unsafe { Avx2::new_unchecked() }, &values, &row, i);
                    assert_eq!(avx, portable, "len {len}, start {start}");
                }
            }
        }
    }

    /// A test group body: lane `m` adds `values[j]·values[i]` for its neighbour `j` and
    /// declines `j` where `values[j]` is −9 (as the pair passes decline coincident pairs).
    struct GroupTest<'a> {
        values: &'a [f32],
    }

    impl<L: Lanes> GroupBody<L, 2> for GroupTest<'_> {
        type Own = L::F;

        unsafe fn own(&self, l: L, i: &[u32]) -> L::F {
            // SAFETY: the caller's guarantee.
            unsafe { l.gather(self.values, i) }
        }

        unsafe fn pairs(
            &self,
            l: L,
            own: &L::F,
            j: &[u32],
            valid: <L::F as Floats>::M,
            acc: [L::F; 2],
        ) -> ([L::F; 2], <L::F as Floats>::M) {
            // SAFETY: the caller's guarantee.
            let v = unsafe { l.gather(self.values, j) };
            let zero = l.splat(0.0);
            let declined = v.le(l.splat(-9.0)) & valid;
            let keep = valid & v.gt(l.splat(-9.0));
            let term = L::F::select(keep, v * *own, zero);
            ([acc[0] + term, acc[1] - term], declined)
        }
    }

    /// Each lane's sums of [`group_sums`] on a group of padded rows (1 to 8 rows of 0 to 26
    /// entries), on the portable and AVX2 builds: the row's terms added in row order, bit for
    /// bit, and the declined entries passed on in slot order.
    #[test]
    fn group_sums_are_each_rows_sums_in_order_on_both_builds() {
        let values = test_values();
        let mut next = crate::test_rng(0x9e37_79b9);
        for case in 0..200 {
            let count = 1 + case % GROUP;
            let first = 8 * (case % 4);
            let lens: Vec<u32> = (0..count).map(|_| next() % 27).collect();
            let stride = lens.iter().copied().max().unwrap() as usize;
            // Slot by slot, as the lists store a group (lanes past the count hold `first`).
            let mut rows = vec![vec![first as u32; stride]; GROUP];
            for (m, &len) in lens.iter().enumerate() {
                for (k, j) in rows[m].iter_mut().enumerate() {
                    *j = if k < len as usize {
                        next() % 64
                    } else {
                        (first + m) as u32
                    };
                }
            }
            let indices: Vec<u32> = (0..stride)
                .flat_map(|k| rows.iter().map(move |r| r[k]))
                .collect();
            let g = Group {
                indices: &indices,
                stride,
                lens: &lens,
            };
            let body = GroupTest { values: &values };
            type Run<'a> = &'a dyn Fn(&mut Vec<(usize, u32)>) -> [[f32; GROUP]; 2];
            let run = |l: Run<'_>| {
                let mut declined = Vec::new();
                let s = l(&mut declined);
                (s.map(|r| r.map(f32::to_bits)), declined)
            };
            // SAFETY: every index is below 64, as are `first + m`.
            let portable =
                run(&|d| unsafe { group_sums(Portable, g, first, &body, |m, j| d.push((m, j))) });
            let mut want = [[0.0f32; GROUP]; 2];
            let mut declined = Vec::new();
            for m in 0..count {
                let mine = values[first + m];
                for &j in &rows[m][..lens[m] as usize] {
                    let v = values[j as usize];
                    if v <= -9.0 {
                        declined.push((m, j));
                    } else {
                        want[0][m] += v * mine;
                        want[1][m] -= v * mine;
                    }
                }
            }
            // Each lane's declined pairs in slot order (the builds interleave lanes
            // differently, see `group_sums`).
            let by_lane = |d: &[(usize, u32)]| {
                let mut d = d.to_vec();
                d.sort_by_key(|&(m, _)| m);
                d
            };
            let got_declined = by_lane(&portable.1);
            assert_eq!(got_declined, declined, "case {case}");
            assert_eq!(portable.0, want.map(|r| r.map(f32::to_bits)), "case {case}");
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 checked just above; indices as above.
                let avx = run(&|d| unsafe {
                    let l = Avx2::new_unchecked();
                    group_sums(l, g, first, &body, |m, j| d.push((m, j)))
                });
                assert_eq!(avx.0, portable.0, "case {case}");
                assert_eq!(by_lane(&avx.1), declined, "case {case}");
            }
        }
    }
}
