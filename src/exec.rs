//! Chunked execution shared by every stage.
//!
//! Every parallel stage is a *gather*: particle `i` computes its own output from read-only
//! inputs. The work is cut into fixed chunks of [`CHUNK`] particles; each chunk is processed
//! in index order. Because no value depends on which thread ran which chunk, results are
//! bitwise identical for any thread count and with the `parallel` feature off.

/// Particles per work item. Large enough to amortise rayon's scheduling (a few µs of work
/// per item), small enough that 1000 particles already split over several threads
/// (measured: 1k particles on 2 threads 1.85× faster than with 1024-particle items).
pub(crate) const CHUNK: usize = 256;

/// `out[i] = f(i)` for every `i`.
#[inline]
pub(crate) fn map_into<T, F>(out: &mut [T], f: F)
where
    T: Send,
    F: Fn(usize) -> T + Sync + Send,
{
    #[cfg(feature = "parallel")]
    if out.len() > CHUNK {
        use rayon::prelude::*;
        out.par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, chunk)| {
                let base = c * CHUNK;
                for (k, o) in chunk.iter_mut().enumerate() {
                    *o = f(base + k);
                }
            });
        return;
    }
    for (i, o) in out.iter_mut().enumerate() {
        *o = f(i);
    }
}

/// `(a[i], b[i], c[i], d[i]) = f(i)` for every `i`; the slices have the same length.
#[inline]
pub(crate) fn map_into4<A, B, C, D, F>(a: &mut [A], b: &mut [B], c: &mut [C], d: &mut [D], f: F)
where
    A: Send,
    B: Send,
    C: Send,
    D: Send,
    F: Fn(usize) -> (A, B, C, D) + Sync + Send,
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
            .for_each(|(n, (((ca, cb), cc), cd))| {
                let base = n * CHUNK;
                for (k, (((oa, ob), oc), od)) in ca
                    .iter_mut()
                    .zip(cb.iter_mut())
                    .zip(cc.iter_mut())
                    .zip(cd.iter_mut())
                    .enumerate()
                {
                    (*oa, *ob, *oc, *od) = f(base + k);
                }
            });
        return;
    }
    for (i, (((oa, ob), oc), od)) in a
        .iter_mut()
        .zip(b.iter_mut())
        .zip(c.iter_mut())
        .zip(d.iter_mut())
        .enumerate()
    {
        (*oa, *ob, *oc, *od) = f(i);
    }
}

/// `out[i] = f(i, &mut other[i])` for every `i`; the slices have the same length.
#[inline]
pub(crate) fn map_into_with<A, B, F>(out: &mut [A], other: &mut [B], f: F)
where
    A: Send,
    B: Send,
    F: Fn(usize, &mut B) -> A + Sync + Send,
{
    debug_assert!(out.len() == other.len());
    #[cfg(feature = "parallel")]
    if out.len() > CHUNK {
        use rayon::prelude::*;
        out.par_chunks_mut(CHUNK)
            .zip(other.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (ca, cb))| {
                let base = c * CHUNK;
                for (k, (oa, ob)) in ca.iter_mut().zip(cb.iter_mut()).enumerate() {
                    *oa = f(base + k, ob);
                }
            });
        return;
    }
    for (i, (oa, ob)) in out.iter_mut().zip(other.iter_mut()).enumerate() {
        *oa = f(i, ob);
    }
}

/// `f(i, &mut out[i])` for every `i`.
#[inline]
pub(crate) fn update<T, F>(out: &mut [T], f: F)
where
    T: Send,
    F: Fn(usize, &mut T) + Sync + Send,
{
    #[cfg(feature = "parallel")]
    if out.len() > CHUNK {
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
    for (i, o) in out.iter_mut().enumerate() {
        f(i, o);
    }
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

/// `max(0, max_i f(i, &items[i]))`, or NaN if any `f` is NaN (a NaN must not pass for
/// small). Exact for any thread count (a maximum does not depend on the order it is taken
/// in).
pub(crate) fn max_map<T, F>(items: &[T], f: F) -> f32
where
    T: Sync,
    F: Fn(usize, &T) -> f32 + Sync + Send,
{
    // `f32::max` would drop a NaN; this keeps it once seen.
    let keep = |m: f32, d: f32| if d > m || d.is_nan() { d } else { m };
    let chunk_max = |base: usize, items: &[T]| {
        items
            .iter()
            .enumerate()
            .fold(0.0f32, |m, (k, x)| keep(m, f(base + k, x)))
    };
    #[cfg(feature = "parallel")]
    if items.len() > 16 * CHUNK {
        use rayon::prelude::*;
        return items
            .par_chunks(16 * CHUNK)
            .enumerate()
            .map(|(c, items)| chunk_max(c * 16 * CHUNK, items))
            .reduce(|| 0.0, keep);
    }
    chunk_max(0, items)
}
