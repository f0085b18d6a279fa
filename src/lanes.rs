//! Eight f32 lanes for the pair loops: one AVX2 register where the CPU has it, two glam
//! [`Vec4`]s elsewhere.
//!
//! Both give bitwise the same results: every lane op is one IEEE operation (no fused
//! multiply-add, no approximate reciprocal or square root), `min`/`max`/`select` follow the
//! same operand rules, and a register is reduced through its two [`Vec4`] halves in the same
//! order. The pair loops are written once, generic over [`Lanes`], and
//! [`exec`](crate::exec) picks the implementation at run time.
//!
//! A row of neighbours is read eight at a time ([`octets`]); its last octet is padded with
//! the particle's own index and a lane mask, so a pair loop has no scalar remainder. The
//! pair loops give padded and outside-`h` lanes finite, zero contributions (their distance
//! is replaced by `h` and their kernel weight by zero), so padding never brings in a NaN as
//! long as the offsets between particles, divided by `h`, are finite (always so within
//! [`MAX_STATE_MAGNITUDE`](crate::MAX_STATE_MAGNITUDE)).

use std::ops::{Add, BitAnd, Div, Mul, Sub};

use glam::{BVec4A, Vec2, Vec4};

/// Eight f32 lanes.
pub(crate) trait F8:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// A mask of eight lanes.
    type M: Copy + BitAnd<Output = Self::M>;
    /// Correctly rounded square root per lane.
    fn sqrt(self) -> Self;
    /// `min` per lane, with the same rule for NaN as glam's [`Vec4::min`] on this target
    /// (on x86_64 SSE's: the second operand where either is NaN).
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
    /// Lanes 0–3 and 4–7.
    fn halves(self) -> (Vec4, Vec4);

    /// `Σ` of the eight lanes as `((l₀+l₄) + (l₁+l₅)) + ((l₂+l₆) + (l₃+l₇))` in glam's
    /// order: the same on both builds.
    #[inline(always)]
    fn sum(self) -> f32 {
        let (lo, hi) = self.halves();
        (lo + hi).element_sum()
    }
}

/// An implementation of eight lanes: a zero-sized token whose methods make lane values.
pub(crate) trait Lanes: Copy + 'static {
    /// Eight f32 lanes.
    type F: F8;
    /// `x` in every lane.
    fn splat(self, x: f32) -> Self::F;
    /// The mask of the lanes below `n` (`n ≤ 8`).
    fn first(self, n: usize) -> <Self::F as F8>::M;
    /// `c` (fewer than eight indices, at least one) followed by copies of `pad`.
    fn tail(self, c: &[u32], pad: u32) -> [u32; 8];
    /// The four fields of `packed[j[l]]`, one lane per `l`.
    ///
    /// # Safety
    /// Every `j[l]` must be below `packed.len()`.
    unsafe fn packed(self, packed: &[[f32; 4]], j: &[u32; 8]) -> [Self::F; 4];
    /// `pos[j[l]]` per lane, as x and y.
    ///
    /// # Safety
    /// Every `j[l]` must be below `pos.len()`.
    unsafe fn positions(self, pos: &[Vec2], j: &[u32; 8]) -> [Self::F; 2];
    /// `values[j[l]]` per lane.
    ///
    /// # Safety
    /// Every `j[l]` must be below `values.len()`.
    unsafe fn gather(self, values: &[f32], j: &[u32; 8]) -> Self::F;
}

/// One octet of a neighbour row: eight indices, and how many of them are real (the rest
/// repeat the particle's own index).
pub(crate) struct Octet {
    pub j: [u32; 8],
    pub len: usize,
}

/// The row `row` of particle `i` in octets, the last padded with `i`.
#[inline(always)]
pub(crate) fn octets<L: Lanes>(l: L, row: &[u32], i: usize) -> impl Iterator<Item = Octet> + '_ {
    let pad = i as u32;
    row.chunks(8).map(move |c| match <[u32; 8]>::try_from(c) {
        Ok(j) => Octet { j, len: 8 },
        Err(_) => Octet {
            j: l.tail(c, pad),
            len: c.len(),
        },
    })
}

/// The portable build: two [`Vec4`]s.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Portable;

/// Eight lanes as two [`Vec4`]s.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Quad2 {
    lo: Vec4,
    hi: Vec4,
}

/// A mask of eight lanes as two [`BVec4A`]s.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Mask2 {
    lo: BVec4A,
    hi: BVec4A,
}

impl BitAnd for Mask2 {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        Mask2 {
            lo: self.lo & o.lo,
            hi: self.hi & o.hi,
        }
    }
}

impl Quad2 {
    /// `f` on each half of `self` and `o`.
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(Vec4, Vec4) -> Vec4) -> Self {
        Quad2 {
            lo: f(self.lo, o.lo),
            hi: f(self.hi, o.hi),
        }
    }

    /// The comparison `f` on each half of `self` and `o`.
    #[inline(always)]
    fn compare(self, o: Self, f: impl Fn(Vec4, Vec4) -> BVec4A) -> Mask2 {
        Mask2 {
            lo: f(self.lo, o.lo),
            hi: f(self.hi, o.hi),
        }
    }
}

macro_rules! quad2_op {
    ($tr:ident, $f:ident) => {
        impl $tr for Quad2 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                self.zip(o, $tr::$f)
            }
        }
    };
}
quad2_op!(Add, add);
quad2_op!(Sub, sub);
quad2_op!(Mul, mul);
quad2_op!(Div, div);

impl F8 for Quad2 {
    type M = Mask2;
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.zip(self, |a, _| a.sqrt())
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.zip(o, Vec4::min)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.zip(o, Vec4::max)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Mask2 {
        self.compare(o, Vec4::cmplt)
    }
    #[inline(always)]
    fn le(self, o: Self) -> Mask2 {
        self.compare(o, Vec4::cmple)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Mask2 {
        self.compare(o, Vec4::cmpgt)
    }
    #[inline(always)]
    fn select(m: Mask2, a: Self, b: Self) -> Self {
        Quad2 {
            lo: Vec4::select(m.lo, a.lo, b.lo),
            hi: Vec4::select(m.hi, a.hi, b.hi),
        }
    }
    #[inline(always)]
    fn any(m: Mask2) -> bool {
        (m.lo | m.hi).any()
    }
    #[inline(always)]
    fn halves(self) -> (Vec4, Vec4) {
        (self.lo, self.hi)
    }
}

impl Lanes for Portable {
    type F = Quad2;

    #[inline(always)]
    fn splat(self, x: f32) -> Quad2 {
        Quad2 {
            lo: Vec4::splat(x),
            hi: Vec4::splat(x),
        }
    }
    #[inline(always)]
    fn first(self, n: usize) -> Mask2 {
        // Lane numbers compared with n (cheaper than building masks from eight bools).
        const LO: Vec4 = Vec4::new(0.0, 1.0, 2.0, 3.0);
        const HI: Vec4 = Vec4::new(4.0, 5.0, 6.0, 7.0);
        let n = Vec4::splat(n as f32);
        Mask2 {
            lo: LO.cmplt(n),
            hi: HI.cmplt(n),
        }
    }
    #[inline(always)]
    fn tail(self, c: &[u32], pad: u32) -> [u32; 8] {
        let last = c.len().max(1) - 1;
        // Branch-free: the tail's length varies from row to row.
        std::array::from_fn(|k| if k <= last { c[k.min(last)] } else { pad })
    }
    #[inline(always)]
    unsafe fn packed(self, packed: &[[f32; 4]], j: &[u32; 8]) -> [Quad2; 4] {
        // SAFETY: the caller guarantees every index is in bounds.
        let at = |l: usize| unsafe { *packed.get_unchecked(j[l] as usize) };
        let quad = |k: usize| {
            let r = [at(k), at(k + 1), at(k + 2), at(k + 3)];
            let t = glam::Mat4::from_cols_array_2d(&r).transpose();
            [t.x_axis, t.y_axis, t.z_axis, t.w_axis]
        };
        let (lo, hi) = (quad(0), quad(4));
        std::array::from_fn(|f| Quad2 {
            lo: lo[f],
            hi: hi[f],
        })
    }
    #[inline(always)]
    unsafe fn positions(self, pos: &[Vec2], j: &[u32; 8]) -> [Quad2; 2] {
        // SAFETY: the caller guarantees every index is in bounds.
        let p: [Vec2; 8] = std::array::from_fn(|l| unsafe { *pos.get_unchecked(j[l] as usize) });
        [
            Quad2 {
                lo: Vec4::new(p[0].x, p[1].x, p[2].x, p[3].x),
                hi: Vec4::new(p[4].x, p[5].x, p[6].x, p[7].x),
            },
            Quad2 {
                lo: Vec4::new(p[0].y, p[1].y, p[2].y, p[3].y),
                hi: Vec4::new(p[4].y, p[5].y, p[6].y, p[7].y),
            },
        ]
    }
    #[inline(always)]
    unsafe fn gather(self, values: &[f32], j: &[u32; 8]) -> Quad2 {
        // SAFETY: the caller guarantees every index is in bounds.
        let v: [f32; 8] = std::array::from_fn(|l| unsafe { *values.get_unchecked(j[l] as usize) });
        Quad2 {
            lo: Vec4::new(v[0], v[1], v[2], v[3]),
            hi: Vec4::new(v[4], v[5], v[6], v[7]),
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use avx2::Avx2;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;
    use std::ops::{Add, BitAnd, Div, Mul, Sub};

    use glam::{Vec2, Vec4};

    use super::{Lanes, F8};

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

    impl F8 for Avx8 {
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
        fn any(m: AvxMask) -> bool {
            unsafe { _mm256_movemask_ps(m.0) != 0 }
        }
        #[inline(always)]
        fn halves(self) -> (Vec4, Vec4) {
            unsafe {
                (
                    Vec4::from(_mm256_castps256_ps128(self.0)),
                    Vec4::from(_mm256_extractf128_ps::<1>(self.0)),
                )
            }
        }
    }

    /// Lanes 0–3 from `lo`, 4–7 from `hi`.
    #[inline(always)]
    fn join(lo: __m128, hi: __m128) -> __m256 {
        // SAFETY: called only from `Avx2` methods (AVX2 present).
        unsafe { _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo), hi) }
    }

    impl Lanes for Avx2 {
        type F = Avx8;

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
        fn tail(self, c: &[u32], pad: u32) -> [u32; 8] {
            super::Portable.tail(c, pad)
        }
        #[inline(always)]
        unsafe fn packed(self, packed: &[[f32; 4]], j: &[u32; 8]) -> [Avx8; 4] {
            let row = |l: usize| {
                // SAFETY: the caller guarantees the index is in bounds, so the 16 bytes are
                // readable; AVX2 present.
                unsafe { _mm_loadu_ps(packed.get_unchecked(j[l] as usize).as_ptr()) }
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
        unsafe fn positions(self, pos: &[Vec2], j: &[u32; 8]) -> [Avx8; 2] {
            let p = |l: usize| {
                // SAFETY: the caller guarantees the index is in bounds; AVX2 present.
                // (x, y, 0, 0) as one 8-byte load.
                unsafe {
                    let q: *const Vec2 = pos.get_unchecked(j[l] as usize);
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
        unsafe fn gather(self, values: &[f32], j: &[u32; 8]) -> Avx8 {
            // Scalar loads: faster here than `vgatherdps` (measured 30% slower on the step).
            // SAFETY: the caller guarantees every index is in bounds.
            let v: [f32; 8] =
                std::array::from_fn(|l| unsafe { *values.get_unchecked(j[l] as usize) });
            // SAFETY: AVX2 present; `v` is 32 readable bytes.
            Avx8(unsafe { _mm256_loadu_ps(v.as_ptr()) })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lanes<L: Lanes>(x: L::F) -> [f32; 8] {
        let (lo, hi) = x.halves();
        let mut out = [0.0; 8];
        out[..4].copy_from_slice(&lo.to_array());
        out[4..].copy_from_slice(&hi.to_array());
        out
    }

    /// Every op on a set of awkward values (zeros of both signs, NaN, ∞, denormals), and the
    /// gathers; returns the bits of every lane.
    fn exercise<L: Lanes>(l: L) -> Vec<u32> {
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
        let j = [3u32, 0, 7, 7, 1, 6, 2, 5];
        let mut out = Vec::new();
        // SAFETY: every index is below 8, the length of each array.
        let [a, b, c, d] = unsafe { l.packed(&packed, &j) };
        let [px, py] = unsafe { l.positions(&pos, &j) };
        let g = unsafe { l.gather(&vals, &j) };
        for n in 1..8 {
            out.extend(l.tail(&j[..n], 99));
        }
        let mut push = |x: L::F| out.extend(lanes::<L>(x).map(f32::to_bits));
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
            push(L::F::select(l.first(5), x, y));
            push(l.splat(x.sum()));
            push(l.splat(f32::from(L::F::any(x.gt(y)) as u8)));
        }
        out
    }

    #[test]
    fn builds_agree_bit_for_bit() {
        let portable = exercise(Portable);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 checked just above.
            let avx = unsafe { exercise(Avx2::new_unchecked()) };
            assert_eq!(portable, avx);
        }
        // The portable build against scalar arithmetic, lane by lane, for the plain ops.
        let vals = [0.5f32, -2.0, 3.0, 1e-3, -0.0, 7.0, 9.5, -4.25];
        let x = Quad2 {
            lo: Vec4::from_slice(&vals[..4]),
            hi: Vec4::from_slice(&vals[4..]),
        };
        let y = Portable.splat(0.75);
        let got = lanes::<Portable>(x / y - x * y);
        for (l, v) in vals.iter().enumerate() {
            assert_eq!(got[l].to_bits(), (v / 0.75 - v * 0.75).to_bits());
        }
    }

    fn first_lanes<L: Lanes>(l: L, n: usize) -> [f32; 8] {
        lanes::<L>(L::F::select(l.first(n), l.splat(1.0), l.splat(0.0)))
    }

    #[test]
    fn first_sets_the_lanes_below_n() {
        for n in 0..=8 {
            let want: [f32; 8] = std::array::from_fn(|l| if l < n { 1.0 } else { 0.0 });
            assert_eq!(first_lanes(Portable, n), want, "n = {n}");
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
        let o: Vec<Octet> = octets(Portable, &row, 3).collect();
        assert_eq!(o.len(), 3);
        assert_eq!(o[2].len, 3);
        assert_eq!(o[2].j, [26, 27, 28, 3, 3, 3, 3, 3]);
        assert_eq!(o[0].j, [10, 11, 12, 13, 14, 15, 16, 17]);
        assert_eq!(octets(Portable, &[], 0).count(), 0);
    }
}
