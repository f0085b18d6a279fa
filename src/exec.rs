//! Chunked execution shared by every stage.
//!
//! Every parallel stage is a *gather*: particle `i` computes its own output from read-only
//! inputs. The work is cut into fixed chunks of [`CHUNK`] particles; each chunk is processed
//! in index order. Because no value depends on which thread ran which chunk, results are
//! bitwise identical for any thread count and with the `parallel` feature off.

use crate::lanes::{Lanes, Portable};
use crate::neighbors::GROUP;

/// Particles per work item. Large enough to amortise rayon's scheduling (a few µs of work
/// per item), small enough that the pair loops of 1000 particles already split over several
/// threads (measured: 1k particles on 2 threads 1.85× faster than with 1024-particle items).
/// Loops of a few operations per particle stay serial longer (`CHEAP_SERIAL_MAX`).
pub(crate) const CHUNK: usize = 256;

/// `out[i] = f(i)` for every `i`.
#[inline]
pub(crate) fn map_into<T, F>(out: &mut [T], f: F)
where
    T: Send,
    F: Fn(usize) -> T + Sync + Send,
{
    update_over(out, CHUNK, |i, o| *o = f(i))
}

/// Loops whose work per particle is a few operations (no neighbours) run on one thread up
/// to this many particles: splitting them would cost more in synchronisation (a few µs per
/// parallel loop) than it saves, and fewer parallel loops per substep make small scenes
/// scale better on two threads.
pub(crate) const CHEAP_SERIAL_MAX: usize = 8 * CHUNK;

/// [`map_into`] for a loop of a few operations per particle (see `CHEAP_SERIAL_MAX`).
#[inline]
pub(crate) fn map_cheap<T, F>(out: &mut [T], f: F)
where
    T: Send,
    F: Fn(usize) -> T + Sync + Send,
{
    update_over(out, CHEAP_SERIAL_MAX, |i, o| *o = f(i))
}

/// [`update`] for a loop of a few operations per particle (see `CHEAP_SERIAL_MAX`).
#[inline]
pub(crate) fn update_cheap<T, F>(out: &mut [T], f: F)
where
    T: Send,
    F: Fn(usize, &mut T) + Sync + Send,
{
    update_over(out, CHEAP_SERIAL_MAX, f)
}

/// `f(i, &mut out[i])` for every `i`.
#[inline]
pub(crate) fn update<T, F>(out: &mut [T], f: F)
where
    T: Send,
    F: Fn(usize, &mut T) + Sync + Send,
{
    update_over(out, CHUNK, f)
}

/// `f(i, &mut out[i])`, in parallel chunks when there are more than `serial_max` items.
#[inline]
fn update_over<T, F>(out: &mut [T], serial_max: usize, f: F)
where
    T: Send,
    F: Fn(usize, &mut T) + Sync + Send,
{
    #[cfg(feature = "parallel")]
    if out.len() > serial_max {
        use rayon::prelude::*;
        out.par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, chunk)| {
                let base = c * CHUNK;
                for (k, o) in chunk.iter_mut().enumerate() {
                    f(base + k, o);
                }
            });
        return;
    }
    #[cfg(not(feature = "parallel"))]
    let _ = serial_max;
    for (i, o) in out.iter_mut().enumerate() {
        f(i, o);
    }
}

/// Runs `f` on a thread of rayon's current pool (the global one, from outside any pool), so
/// that the parallel loops inside it start from a worker and do not each hand their work
/// over from the calling thread and wait to be woken. With at most one chunk of `n`
/// particles, or without `parallel`, `f` just runs here.
#[inline]
pub(crate) fn in_pool<R: Send>(n: usize, f: impl FnOnce() -> R + Send) -> R {
    #[cfg(feature = "parallel")]
    if n > CHUNK && rayon::current_thread_index().is_none() {
        return rayon::scope(|_| f());
    }
    #[cfg(not(feature = "parallel"))]
    let _ = n;
    f()
}

/// `f(c, &mut items[c])` for every item, in parallel when there is more than one.
#[inline]
pub(crate) fn for_each_item<T, F>(items: &mut [T], f: F)
where
    T: Send,
    F: Fn(usize, &mut T) + Sync + Send,
{
    #[cfg(feature = "parallel")]
    if items.len() > 1 {
        use rayon::prelude::*;
        items
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, item)| f(c, item));
        return;
    }
    for (c, item) in items.iter_mut().enumerate() {
        f(c, item);
    }
}

/// `f(base, a, b, c, d)` for the chunks of [`CHUNK`] items of four slices of the same
/// length, `base` being the index of the chunk's first item; in parallel where the
/// `parallel` feature is on. For chunk jobs whose outputs do not depend on the chunking.
pub(crate) fn for_each_chunk4<A, B, C, D, F>(
    a: &mut [A],
    b: &mut [B],
    c: &mut [C],
    d: &mut [D],
    f: F,
) where
    A: Send,
    B: Send,
    C: Send,
    D: Send,
    F: Fn(usize, &mut [A], &mut [B], &mut [C], &mut [D]) + Sync + Send,
{
    debug_assert!(a.len() == b.len() && b.len() == c.len() && c.len() == d.len());
    #[cfg(feature = "parallel")]
    if a.len() > CHUNK {
        use rayon::prelude::*;
        a.par_chunks_mut(CHUNK)
            .zip(b.par_chunks_mut(CHUNK))
            .zip(c.par_chunks_mut(CHUNK))
            .zip(d.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(n, (((a, b), c), d))| f(n * CHUNK, a, b, c, d));
        return;
    }
    let chunks = a.chunks_mut(CHUNK).zip(b.chunks_mut(CHUNK));
    let chunks = chunks.zip(c.chunks_mut(CHUNK)).zip(d.chunks_mut(CHUNK));
    for (n, (((a, b), c), d)) in chunks.enumerate() {
        f(n * CHUNK, a, b, c, d);
    }
}

/// Loops of the spatial hash's rebuild (its sort and the reorder's gathers: a few memory
/// operations per particle, several loops one after the other) run on one thread up to this
/// many particles. Measured on the 2-vCPU VM, 2 threads: at 4k and 16k particles the
/// parallel loops cost as much as they saved (the stage 11–16 ns per particle either way),
/// at 64k they saved 3–5 ns of 14–16.
pub(crate) const HASH_SERIAL_MAX: usize = 128 * CHUNK;

/// `f(base, a, b)` for the chunks of [`CHUNK`] items of two slices of the same length,
/// `base` being the index of the chunk's first item, for a loop of a few operations per
/// item: in parallel (with the `parallel` feature) above `serial_max` items, as one chunk
/// below. For jobs whose outputs do not depend on the chunking.
pub(crate) fn for_each_chunk2<A, B, F>(a: &mut [A], b: &mut [B], serial_max: usize, f: F)
where
    A: Send,
    B: Send,
    F: Fn(usize, &mut [A], &mut [B]) + Sync + Send,
{
    debug_assert_eq!(a.len(), b.len());
    #[cfg(feature = "parallel")]
    if a.len() > serial_max {
        use rayon::prelude::*;
        a.par_chunks_mut(CHUNK)
            .zip(b.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(n, (a, b))| f(n * CHUNK, a, b));
        return;
    }
    #[cfg(not(feature = "parallel"))]
    let _ = serial_max;
    f(0, a, b)
}

/// [`for_each_chunk2`] for three slices of the same length.
pub(crate) fn for_each_chunk3<A, B, C, F>(
    a: &mut [A],
    b: &mut [B],
    c: &mut [C],
    serial_max: usize,
    f: F,
) where
    A: Send,
    B: Send,
    C: Send,
    F: Fn(usize, &mut [A], &mut [B], &mut [C]) + Sync + Send,
{
    debug_assert!(a.len() == b.len() && b.len() == c.len());
    #[cfg(feature = "parallel")]
    if a.len() > serial_max {
        use rayon::prelude::*;
        a.par_chunks_mut(CHUNK)
            .zip(b.par_chunks_mut(CHUNK))
            .zip(c.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(n, ((a, b), c))| f(n * CHUNK, a, b, c));
        return;
    }
    #[cfg(not(feature = "parallel"))]
    let _ = serial_max;
    f(0, a, b, c)
}

/// Whether a loop over `n` items whose serial limit is `serial_max` runs on more than one
/// thread: for stages that pick between a serial and a parallel algorithm with the same
/// result.
#[inline]
pub(crate) fn splits(n: usize, serial_max: usize) -> bool {
    #[cfg(feature = "parallel")]
    if n > serial_max {
        return rayon::current_num_threads() > 1;
    }
    let _ = (n, serial_max);
    false
}

/// `max(0, max_i f(i, &items[i]))`, or NaN if any `f` is NaN (a NaN must not pass for
/// small). Exact for any thread count (a maximum does not depend on the order it is taken
/// in).
pub(crate) fn max_map<T, F>(items: &[T], f: F) -> f32
where
    T: Sync,
    F: Fn(usize, &T) -> f32 + Sync + Send,
{
    // `f32::max` would drop a NaN: the maximum and a NaN flag are kept apart, so that
    // both folds vectorise (a fold that keeps the first NaN it meets does not).
    let chunk_max = |base: usize, items: &[T]| {
        let (mut m, mut nan) = (0.0f32, false);
        for (k, x) in items.iter().enumerate() {
            let d = f(base + k, x);
            m = if d > m { d } else { m };
            nan |= d.is_nan();
        }
        if nan {
            f32::NAN
        } else {
            m
        }
    };
    #[cfg(feature = "parallel")]
    if items.len() > 16 * CHUNK {
        use rayon::prelude::*;
        let keep = |m: f32, d: f32| if d > m || d.is_nan() { d } else { m };
        return items
            .par_chunks(16 * CHUNK)
            .enumerate()
            .map(|(c, items)| chunk_max(c * 16 * CHUNK, items))
            .reduce(|| 0.0, keep);
    }
    chunk_max(0, items)
}

/// A per-particle computation done a group of [`GROUP`] particles at a time (their pair
/// sums one particle per lane, see [`group_sums`](crate::lanes::group_sums)), whose loop
/// over a chunk may be compiled twice: for the baseline instruction set with [`Portable`]
/// lanes and, on x86_64 CPUs that have it, for AVX2 with [`Avx2`](crate::lanes::Avx2)
/// lanes (picked at run time). Both compile the same IEEE operations in the same order,
/// with no fused multiply-adds, so they give bitwise the same results (see
/// [`lanes`](crate::lanes)); the AVX2 build is faster through its wider registers and its
/// three-operand and blend instructions. Implementations mark `run` `#[inline(always)]`,
/// so that it is compiled into each chunk loop.
pub(crate) trait GroupKernel: Sync {
    type Out: Send + Copy + Default;
    /// The outputs of particles `first..first + out.len()` (at most [`GROUP`]; `first` a
    /// multiple of it).
    fn run<L: Lanes>(&self, lanes: L, first: usize, out: &mut [Self::Out]);
}

/// `out[i]` from `kernel` for every `i`, like [`map_into`].
pub(crate) fn map_groups<K: GroupKernel>(out: &mut [K::Out], kernel: &K) {
    #[cfg(feature = "parallel")]
    if out.len() > CHUNK {
        use rayon::prelude::*;
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, out)| {
            dispatch(AssignGroups {
                kernel,
                base: c * CHUNK,
                out,
            })
        });
        return;
    }
    dispatch(AssignGroups {
        kernel,
        base: 0,
        out,
    });
}

/// `(a[i], x)` from `kernel` and `b[i] += x` for every `i`; the slices have the same length.
pub(crate) fn map_groups_add<A, P, K>(a: &mut [A], b: &mut [P], kernel: &K)
where
    A: Send + Copy + Default,
    P: Send + Copy + Default + std::ops::AddAssign,
    K: GroupKernel<Out = (A, P)>,
{
    debug_assert_eq!(a.len(), b.len());
    #[cfg(feature = "parallel")]
    if a.len() > CHUNK {
        use rayon::prelude::*;
        a.par_chunks_mut(CHUNK)
            .zip(b.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(n, (a, b))| {
                dispatch(AssignGroupsAdd {
                    kernel,
                    base: n * CHUNK,
                    a,
                    b,
                })
            });
        return;
    }
    dispatch(AssignGroupsAdd {
        kernel,
        base: 0,
        a,
        b,
    });
}

struct AssignGroups<'a, K: GroupKernel> {
    kernel: &'a K,
    base: usize,
    out: &'a mut [K::Out],
}

impl<K: GroupKernel> ChunkJob for AssignGroups<'_, K> {
    #[inline(always)]
    fn run<L: Lanes>(self, lanes: L) {
        for (g, out) in self.out.chunks_mut(GROUP).enumerate() {
            self.kernel.run(lanes, self.base + g * GROUP, out);
        }
    }
}

struct AssignGroupsAdd<'a, A, P, K> {
    kernel: &'a K,
    base: usize,
    a: &'a mut [A],
    b: &'a mut [P],
}

impl<A: Copy + Default, P: Copy + Default + std::ops::AddAssign, K: GroupKernel<Out = (A, P)>>
    ChunkJob for AssignGroupsAdd<'_, A, P, K>
{
    #[inline(always)]
    fn run<L: Lanes>(self, lanes: L) {
        let groups = self.a.chunks_mut(GROUP).zip(self.b.chunks_mut(GROUP));
        for (g, (a, b)) in groups.enumerate() {
            let mut out = [(A::default(), P::default()); GROUP];
            let out = &mut out[..a.len()];
            self.kernel.run(lanes, self.base + g * GROUP, out);
            for ((a, b), &(x, y)) in a.iter_mut().zip(b.iter_mut()).zip(out.iter()) {
                *a = x;
                *b += y;
            }
        }
    }
}

/// One chunk of work with SIMD lanes (a chunk of a [`GroupKernel`] pass, or a block of the
/// neighbour-list build): the loop that [`dispatch`] compiles twice. Implementations mark
/// `run` `#[inline(always)]`, so that it is compiled into each of [`dispatch`]'s builds.
pub(crate) trait ChunkJob {
    fn run<L: Lanes>(self, lanes: L);
}

#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
static BASELINE_ONLY: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Makes [`GroupKernel`]s and the neighbour-list build use their baseline code even where AVX2
/// is available (for tests that compare the two). Not part of the public API.
#[doc(hidden)]
pub fn force_baseline_kernels(on: bool) {
    BASELINE_ONLY.store(on, std::sync::atomic::Ordering::Relaxed);
}

/// Whether code paths built for AVX2 may run: the CPU has it (with the bit-manipulation
/// sets that come with it, see [`dispatch_avx2`]) and [`force_baseline_kernels`] is off.
#[cfg(target_arch = "x86_64")]
#[inline]
fn avx2() -> bool {
    use std::arch::is_x86_feature_detected as has;
    !BASELINE_ONLY.load(std::sync::atomic::Ordering::Relaxed)
        && has!("avx2")
        && has!("bmi1")
        && has!("bmi2")
        && has!("popcnt")
        && has!("lzcnt")
}

/// Runs `job` compiled for AVX2 where the CPU has it, else for the baseline: the crate's
/// one run-time pick of an instruction set.
#[inline]
pub(crate) fn dispatch<J: ChunkJob>(job: J) {
    #[cfg(target_arch = "x86_64")]
    if avx2() {
        // SAFETY: the CPU has AVX2 and the rest (checked just above).
        unsafe { dispatch_avx2(job) };
        return;
    }
    job.run(Portable);
}

/// `job` compiled for AVX2, with BMI1, BMI2, POPCNT and LZCNT, which every CPU with AVX2
/// has (Intel since Haswell, AMD since Excavator; a CPU without one of them takes the
/// baseline): the list build counts and packs its accepted candidates with them (its stage
/// is 6–10% cheaper for them in a flowing 16k dam break on a Zen 4).
///
/// # Safety
/// The CPU must have AVX2, BMI1, BMI2, POPCNT and LZCNT.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,bmi1,bmi2,popcnt,lzcnt")]
unsafe fn dispatch_avx2<J: ChunkJob>(job: J) {
    // SAFETY: the caller checked AVX2 (and the rest).
    job.run(unsafe { crate::lanes::Avx2::new_unchecked() });
}

#[cfg(test)]
mod tests {
    use super::{max_map, CHUNK};

    #[test]
    fn max_map_keeps_nan_and_the_maximum() {
        for n in [0, 1, 7, 16 * CHUNK + 3, 40 * CHUNK] {
            let values: Vec<f32> = (0..n).map(|k| ((k * 37) % 101) as f32 - 50.0).collect();
            let want = values.iter().fold(0.0f32, |m, &v| m.max(v));
            assert_eq!(max_map(&values, |_, &v| v), want, "n = {n}");
            for at in [0, n / 2, n.saturating_sub(1)] {
                if n == 0 {
                    continue;
                }
                let mut v = values.clone();
                v[at] = f32::NAN;
                assert!(max_map(&v, |_, &x| x).is_nan(), "n = {n}, NaN at {at}");
            }
        }
        let neg = [-1.0f32, -2.0];
        assert_eq!(max_map(&neg, |_, &x| x), 0.0);
    }
}
