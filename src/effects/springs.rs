//! Elastic and plastic springs between neighbours (Clavet et al. 2005, §5.1–5.2,
//! Algorithms 3 and 4).

use glam::Vec2;

use crate::error::{check_range, range, Error};
use crate::kernel::pair_separation;
use crate::step::PairContext;
use crate::step::MAX_DISPLACEMENT;

/// Most springs one particle takes part in. An undisturbed lattice gives each particle
/// 16–20; a jelly crushed far past its rest shape would otherwise keep adding springs at
/// every new contact (each remembering the crushed shape), growing memory and time without
/// bound. New springs of a particle at the cap are not formed.
pub const MAX_SPRINGS_PER_PARTICLE: u16 = 24;

/// Rest length a new spring starts with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SpringRest {
    /// The pair's distance when the spring forms: the material keeps the shape it had.
    /// A known stability variant; the default, because a purely elastic material
    /// (`plasticity = 0`) needs it to hold any shape.
    #[default]
    CurrentDistance,
    /// The interaction radius `h`, as the paper's Algorithm 4. Such a spring pulls only
    /// after plasticity has shortened it (`plasticity > 0`).
    InteractionRadius,
}

/// Springs between neighbouring particles: elasticity (Algorithm 3) and plasticity
/// (Algorithm 4).
///
/// A spring forms between two particles when they come within `h` and is removed when its
/// rest length exceeds `h`. Each substep its rest length `L` moves toward the pair's
/// distance `r` by `Δt·α·(r − L ∓ γL)` when the deformation exceeds the yield `γL`, and it
/// pushes the pair by `D = Δt²·k·(1 − L/h)·(L − r)·r̂`, half to each.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Springs {
    /// Spring stiffness `k_spring`. Unit: 1/s². Default `20000` (a 0.4 m jelly cube sags
    /// by 10% under gravity at the default step). Range `[0, 1e9]`. Each
    /// spring's correction is capped at half its length error per substep, so very stiff
    /// springs stay stable (they act like rigid links).
    pub stiffness: f32,
    /// Yield ratio `γ` in `[0, 1)`: how much a spring stretches or compresses, relative to
    /// its rest length, before its rest length starts to follow. Default `0.1`.
    pub yield_ratio: f32,
    /// Plasticity rate `α`: how fast the rest length follows a deformation beyond the
    /// yield. `0` is purely elastic (a jelly), larger values make dough. Unit: 1/s.
    /// Default `0`. Range `[0, 1e4]`.
    pub plasticity: f32,
    /// Rest length of new springs. Default [`SpringRest::CurrentDistance`].
    pub rest: SpringRest,
    /// Shortest rest length, as a fraction of `h` in `[0, 1)`: plastic compression stops
    /// there (a known stability variant: very short springs are very stiff). Default `0.1`.
    pub min_rest_length: f32,
    /// Only between two particles of this liquid kind; `None` between all. Default `None`.
    pub kind: Option<u8>,
}

impl Default for Springs {
    fn default() -> Self {
        Self {
            stiffness: 20000.0,
            yield_ratio: 0.1,
            plasticity: 0.0,
            rest: SpringRest::CurrentDistance,
            min_rest_length: 0.1,
            kind: None,
        }
    }
}

impl Springs {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field.
    pub fn validate(&self) -> Result<(), Error> {
        range!("a spring stiffness" in closed(0, 1e9), "1/s²")
            .check("springs.stiffness", self.stiffness)?;
        check_range(
            "springs.yield_ratio",
            self.yield_ratio,
            0.0,
            true,
            0.999_999,
            "a yield ratio γ in [0, 1)",
        )?;
        range!("a plasticity rate" in closed(0, 1e4), "1/s")
            .check("springs.plasticity", self.plasticity)?;
        check_range(
            "springs.min_rest_length",
            self.min_rest_length,
            0.0,
            true,
            0.999_999,
            "a fraction of h in [0, 1)",
        )?;
        if self.rest == SpringRest::InteractionRadius && self.plasticity == 0.0 {
            // Springs born at length h exert nothing ((1 − L/h) = 0) until plasticity
            // shortens them; without it they would only fill memory.
            return Err(Error::InvalidParameter {
                name: "springs.plasticity",
                value: 0.0,
                expected: "plasticity > 0 with SpringRest::InteractionRadius (or SpringRest::CurrentDistance)",
            });
        }
        Ok(())
    }
}

/// The springs, stored compactly: one sorted list of pairs `(i, j)` with `i < j` and their
/// rest lengths (no per-particle allocation).
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct SpringSet {
    pairs: Vec<[u32; 2]>,
    rest: Vec<f32>,
    /// Scratch for the merge.
    next_pairs: Vec<[u32; 2]>,
    next_rest: Vec<f32>,
    row: Vec<u32>,
    /// Springs per particle, for [`MAX_SPRINGS_PER_PARTICLE`].
    count: Vec<u16>,
}

impl SpringSet {
    /// The pairs and their rest lengths, for saving.
    #[cfg(feature = "serde")]
    pub(crate) fn to_parts(&self) -> (Vec<[u32; 2]>, Vec<f32>) {
        (self.pairs.clone(), self.rest.clone())
    }

    /// A set of `pairs` (`i < j`, ascending, each once: the caller checked) with rest
    /// lengths `rest`, for loading.
    #[cfg(feature = "serde")]
    pub(crate) fn from_parts(pairs: Vec<[u32; 2]>, rest: Vec<f32>) -> Self {
        Self {
            pairs,
            rest,
            ..Self::default()
        }
    }

    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    pub fn clear(&mut self) {
        self.pairs.clear();
        self.rest.clear();
    }

    pub fn heap_bytes(&self) -> usize {
        (self.pairs.capacity() + self.next_pairs.capacity()) * 8
            + (self.rest.capacity() + self.next_rest.capacity() + self.row.capacity()) * 4
            + self.count.capacity() * 2
    }

    /// Follows a reorder: particle `order[k]` moved to `k`.
    pub fn permute(&mut self, order: &[u32]) {
        let mut inverse = vec![0u32; order.len()];
        for (k, &i) in order.iter().enumerate() {
            inverse[i as usize] = k as u32;
        }
        let mut items: Vec<([u32; 2], f32)> = self
            .pairs
            .iter()
            .zip(&self.rest)
            .map(|(&[i, j], &l)| {
                let (a, b) = (inverse[i as usize], inverse[j as usize]);
                ([a.min(b), a.max(b)], l)
            })
            .collect();
        items.sort_unstable_by_key(|(p, _)| *p);
        self.pairs = items.iter().map(|(p, _)| *p).collect();
        self.rest = items.iter().map(|(_, l)| *l).collect();
    }

    /// Follows a removal of `len` particles keeping those with `keep(i)`: springs of
    /// removed particles go, the others are renumbered (order is kept).
    pub fn retain_particles(&mut self, len: usize, keep: &impl Fn(usize) -> bool) {
        let mut map = vec![u32::MAX; len];
        let mut next = 0u32;
        for (i, m) in map.iter_mut().enumerate() {
            if keep(i) {
                *m = next;
                next += 1;
            }
        }
        let mut w = 0;
        for r in 0..self.pairs.len() {
            let [i, j] = self.pairs[r];
            let (a, b) = (map[i as usize], map[j as usize]);
            if a != u32::MAX && b != u32::MAX {
                self.pairs[w] = [a, b];
                self.rest[w] = self.rest[r];
                w += 1;
            }
        }
        self.pairs.truncate(w);
        self.rest.truncate(w);
    }
}

/// Algorithm 4 (spring adjustment): adds a spring for every neighbour pair within `h`
/// that has none (filtered by `config.kind`), moves rest lengths toward deformations
/// beyond the yield, and removes springs whose rest length exceeds `h`. Sequential, in pair
/// order: deterministic on any thread count.
pub(crate) fn adjust_springs(
    ctx: &PairContext<'_>,
    set: &mut SpringSet,
    pos: &[Vec2],
    kinds: Option<&[u8]>,
    config: &Springs,
) {
    let PairContext { neighbors, h, dt } = *ctx;
    let n = pos.len();
    let h2 = h * h;
    let min_rest = config.min_rest_length * h;
    let wanted = |i: usize| match (config.kind, kinds) {
        (Some(k), Some(kinds)) => kinds[i] == k,
        (Some(k), None) => k == 0,
        (None, _) => true,
    };
    let SpringSet {
        pairs,
        rest,
        next_pairs,
        next_rest,
        row,
        count,
    } = set;
    next_pairs.clear();
    next_rest.clear();
    count.clear();
    count.resize(n, 0);
    for &[i, j] in pairs.iter() {
        count[i as usize] = count[i as usize].saturating_add(1);
        count[j as usize] = count[j as usize].saturating_add(1);
    }
    // A new spring forms only while both ends are under the cap.
    let mut room = |i: usize, j: usize| {
        if count[i] < MAX_SPRINGS_PER_PARTICLE && count[j] < MAX_SPRINGS_PER_PARTICLE {
            count[i] += 1;
            count[j] += 1;
            true
        } else {
            false
        }
    };
    let mut cursor = 0;
    for i in 0..n {
        // New candidates of row i: neighbours j > i within h, sorted.
        row.clear();
        if wanted(i) {
            let xi = pos[i];
            for &j in neighbors.of(i) {
                if j as usize > i
                    && wanted(j as usize)
                    && (pos[j as usize] - xi).length_squared() < h2
                {
                    row.push(j);
                }
            }
            row.sort_unstable();
        }
        // Merge with the existing springs of i (sorted by j).
        let mut k = 0;
        while cursor < pairs.len() && pairs[cursor][0] as usize == i {
            let j = pairs[cursor][1];
            while k < row.len() && row[k] < j {
                if room(i, row[k] as usize) {
                    next_pairs.push([i as u32, row[k]]);
                    next_rest.push(new_rest(pos, i, row[k] as usize, config, h));
                }
                k += 1;
            }
            if k < row.len() && row[k] == j {
                k += 1;
            }
            next_pairs.push(pairs[cursor]);
            next_rest.push(rest[cursor]);
            cursor += 1;
        }
        for &j in &row[k..] {
            if room(i, j as usize) {
                next_pairs.push([i as u32, j]);
                next_rest.push(new_rest(pos, i, j as usize, config, h));
            }
        }
    }
    std::mem::swap(pairs, next_pairs);
    std::mem::swap(rest, next_rest);
    // Plasticity, then removal of springs longer than h.
    let (alpha, gamma) = (config.plasticity, config.yield_ratio);
    let mut w = 0;
    for r in 0..pairs.len() {
        let [i, j] = pairs[r];
        let mut l = rest[r];
        if alpha > 0.0 {
            let dist = (pos[j as usize] - pos[i as usize]).length();
            let tolerable = gamma * l;
            if dist > l + tolerable {
                l += dt * alpha * (dist - l - tolerable);
            } else if dist < l - tolerable {
                l -= dt * alpha * (l - tolerable - dist);
            }
            l = l.max(min_rest);
        }
        if l <= h {
            pairs[w] = [i, j];
            rest[w] = l;
            w += 1;
        }
    }
    pairs.truncate(w);
    rest.truncate(w);
}

fn new_rest(pos: &[Vec2], i: usize, j: usize, config: &Springs, h: f32) -> f32 {
    match config.rest {
        SpringRest::InteractionRadius => h,
        SpringRest::CurrentDistance => (pos[j] - pos[i]).length().max(config.min_rest_length * h),
    }
}

/// Algorithm 3 (spring displacements): each spring pushes its pair by
/// `D = Δt²·k·(1 − L/h)·(L − r)·r̂`, `−D/2` to `i` and `+D/2` to `j`, in pair order. The
/// factor `Δt²·k·(1 − L/h)` is capped at `½` (a spring never more than closes its own
/// length error) and `|D|` at [`MAX_DISPLACEMENT`]`·h`; a coincident pair gets the core's
/// deterministic direction.
pub(crate) fn apply_springs(set: &SpringSet, pos: &mut [Vec2], config: &Springs, h: f32, dt: f32) {
    let kdt2 = config.stiffness * dt * dt;
    let max_d = MAX_DISPLACEMENT * h;
    for (&[i, j], &l) in set.pairs.iter().zip(&set.rest) {
        let (i, j) = (i as usize, j as usize);
        let d = pos[j] - pos[i];
        let r2 = d.length_squared();
        let (r, rhat) = pair_separation(d, r2, h * h, i, j);
        let gain = (kdt2 * (1.0 - l / h)).min(0.5);
        let disp = (gain * (l - r) * rhat).clamp_length_max(max_d);
        pos[i] -= 0.5 * disp;
        pos[j] += 0.5 * disp;
    }
}
