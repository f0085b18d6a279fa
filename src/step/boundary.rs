//! Boundary density: what a solid surface near a particle adds to its relaxation, for the
//! container walls ([`WallSamples`]) and for the bodies of an [`Obstacles`] hook
//! ([`Boundary`]).
//!
//! [`Obstacles`]: crate::Obstacles

use glam::Vec2;

use crate::container::Container;

/// What a solid surface near a particle adds to its relaxation (boundary density): the
/// kernel sums over virtual particles filling the solid beyond the surface, given by an
/// [`Obstacles`](crate::Obstacles) hook for [`relax_jacobi_with_boundary`](super::relax_jacobi_with_boundary).
///
/// Without it, a particle at a solid surface sees only half a neighbourhood, so its density
/// and pressure are too low and it transmits less than the liquid's pressure to the solid
/// (bodies float too low or too high, depending on the time step). Filling the solid with
/// virtual particles whose pressure mirrors the particle's own (Akinci et al. 2012, for
/// SPH; here for Clavet's relaxation) restores the full neighbourhood. The virtual
/// particles push the particle along `normal`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BoundarySample {
    /// `Σ(1−q)²` over the virtual particles (density).
    pub rho: f32,
    /// `Σ(1−q)³` (near-density).
    pub near: f32,
    /// `Σ(1−q)`, for the stability limiter.
    pub sum_a: f32,
    /// `Σ(1−q)⁴`, for the stability limiter.
    pub sum_a4: f32,
    /// Number of virtual particles within `h`.
    pub count: f32,
    /// `Σ(1−q)·cos θ`, with `θ` the angle between `−normal` and the direction to the
    /// virtual particle: the pressure push's magnitude per unit pressure.
    pub push: f32,
    /// `Σ(1−q)²·cos θ`: the near-pressure push per unit near-pressure.
    pub near_push: f32,
    /// Unit normal of the surface, pointing from the solid to the particle.
    pub normal: Vec2,
    /// Distance from the surface. Unit: m.
    pub distance: f32,
    /// The hook's own label for the solid (for example which body it belongs to).
    pub tag: u32,
}

/// The boundary samples of one substep, for the particles near a solid: stored sparsely
/// (a list plus a per-particle slot index), so a liquid with few particles at solids pays
/// for those only.
#[derive(Debug, Clone, Default)]
pub struct Boundary {
    pub(super) samples: Vec<(u32, BoundarySample)>,
    /// Per particle: its slot in `samples`, or `u32::MAX`.
    pub(super) slot: Vec<u32>,
    /// Per particle: how far the solids pushed it this substep (zero without a sample).
    pub(super) push: Vec<Vec2>,
    /// Per sample: the particle's position when the sample was taken (see
    /// [`follow`](Self::follow)).
    pub(super) origin: Vec<Vec2>,
    /// The virtual lattice's table for the liquid's `h` and rest spacing.
    pub(super) table: BoundaryTable,
}

impl Boundary {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the previous substep's samples and sizes for `n` particles.
    pub fn begin(&mut self, n: usize) {
        for &(i, _) in &self.samples {
            let i = i as usize;
            if i < self.slot.len() {
                self.slot[i] = u32::MAX;
                self.push[i] = Vec2::ZERO;
            }
        }
        self.samples.clear();
        self.origin.clear();
        self.slot.resize(n, u32::MAX);
        self.push.resize(n, Vec2::ZERO);
    }

    /// Sets particle `i`'s sample (replacing an earlier one this substep).
    ///
    /// # Panics
    /// If `i` is not a particle index.
    pub fn set(&mut self, i: usize, sample: BoundarySample) {
        match self.slot[i] {
            u32::MAX => {
                self.slot[i] = self.samples.len() as u32;
                self.samples.push((i as u32, sample));
            }
            k => self.samples[k as usize].1 = sample,
        }
    }

    /// Particle `i`'s sample, if it has one.
    #[inline]
    pub fn get(&self, i: usize) -> Option<&BoundarySample> {
        match self.slot.get(i) {
            Some(&k) if k != u32::MAX => Some(&self.samples[k as usize].1),
            _ => None,
        }
    }

    /// Every `(particle, sample)` of this substep.
    pub fn samples(&self) -> &[(u32, BoundarySample)] {
        &self.samples
    }

    /// How far the solids pushed particle `i` in this substep's relaxation. Unit: m.
    pub fn push(&self, i: usize) -> Vec2 {
        self.push.get(i).copied().unwrap_or(Vec2::ZERO)
    }

    /// Whether no particle has a sample.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Records where each sampled particle is now (the positions the samples were taken
    /// at), so that the relaxation can follow it: in each iteration a sample is re-read
    /// from the [`BoundaryTable`] for `h` and `spacing` at the particle's current distance
    /// along the sample's `normal` (a flat surface). Only samples that are that table's row
    /// at their distance (what `BoundaryTable::sample` gives, as the rapier coupling uses)
    /// are followed; a hook's own sums are used as given. [`FluidWorld`] calls this after
    /// every [`Obstacles::boundary`]. A sample taken once per substep lags behind the
    /// particle over several iterations, and the stiff incompressibility pressure at a
    /// body then makes the liquid and the body jitter.
    ///
    /// [`FluidWorld`]: crate::FluidWorld
    /// [`Obstacles::boundary`]: crate::Obstacles::boundary
    pub fn follow(&mut self, positions: &[Vec2], h: f32, spacing: f32) {
        if !self.table.is_for(h, spacing) {
            self.table = BoundaryTable::new(h, spacing);
        }
        self.origin.clear();
        let table = &self.table;
        // Only a sample that is the table's own row at its distance is followed; a hook's
        // own sums (or a position that is not finite) are kept as given (a NaN origin).
        self.origin.extend(self.samples.iter().map(|&(i, b)| {
            let t = table.sample(b.distance);
            let tabled = (t.rho - b.rho).abs() <= 1e-4 * t.rho.max(1e-6)
                && (t.push - b.push).abs() <= 1e-4 * t.push.abs().max(1e-6);
            match positions.get(i as usize) {
                Some(&x) if tabled && x.is_finite() => x,
                _ => Vec2::NAN,
            }
        }));
    }

    /// Sample `k` for its particle at `x` (see [`follow`](Self::follow)).
    #[inline]
    pub(super) fn at(&self, k: usize, x: Vec2) -> BoundarySample {
        let b = self.samples[k].1;
        let moved = match self.origin.get(k) {
            Some(o) => (x - *o).dot(b.normal),
            None => return b,
        };
        if moved == 0.0 || !moved.is_finite() || self.table.rows.is_empty() {
            return b;
        }
        let d = b.distance + moved;
        BoundarySample {
            normal: b.normal,
            tag: b.tag,
            ..self.table.sample(d)
        }
    }

    /// Heap bytes held (capacities).
    pub fn heap_bytes(&self) -> usize {
        self.samples.capacity() * std::mem::size_of::<(u32, BoundarySample)>()
            + self.slot.capacity() * 4
            + (self.push.capacity() + self.origin.capacity()) * std::mem::size_of::<Vec2>()
            + self.table.rows.capacity() * std::mem::size_of::<BoundarySample>()
    }
}

/// Rows of virtual particles per side of the tabulated range.
const TABLE_SIZE: usize = 64;
/// Horizontal offsets of the virtual lattice averaged over.
const TABLE_OFFSETS: usize = 8;

/// The kernel sums of a solid's virtual particles as a function of the distance `d` from
/// the surface, tabulated over `[0, h]` for [`BoundarySample`].
///
/// The solid is filled with a square lattice at the rest spacing `s`, its first row `s/2`
/// beyond the surface: a particle `s/2` off the surface then sees the neighbourhood it
/// would have inside the liquid, so it rests there, and a body displaces exactly its own
/// area. Sums are averaged over the lattice's offset along the surface.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BoundaryTable {
    h: f32,
    spacing: f32,
    rows: Vec<BoundarySample>,
}

impl BoundaryTable {
    /// The table for interaction radius `h` and lattice spacing `spacing` (both > 0).
    pub fn new(h: f32, spacing: f32) -> Self {
        // A radius or spacing that is not finite and > 0, or a lattice of more than a
        // thousand rows within `h`, has no table: every sample is zero.
        if !(h.is_finite() && spacing.is_finite() && h > 0.0 && spacing > 0.0)
            || h / spacing > 1000.0
        {
            return Self {
                h,
                spacing,
                rows: Vec::new(),
            };
        }
        let mut rows = Vec::with_capacity(TABLE_SIZE + 1);
        let reach = (h / spacing).ceil() as i32 + 1;
        for t in 0..=TABLE_SIZE {
            let d = h * t as f32 / TABLE_SIZE as f32;
            let mut s = BoundarySample::default();
            for o in 0..TABLE_OFFSETS {
                let u = o as f32 / TABLE_OFFSETS as f32;
                for row in 0..reach {
                    let y = d + spacing * (0.5 + row as f32);
                    for col in -reach..=reach {
                        let x = spacing * (col as f32 + u);
                        let r = (x * x + y * y).sqrt();
                        if r >= h {
                            continue;
                        }
                        let a = 1.0 - r / h;
                        let cos = y / r;
                        s.rho += a * a;
                        s.near += a * a * a;
                        s.sum_a += a;
                        s.sum_a4 += a * a * a * a;
                        s.count += 1.0;
                        s.push += a * cos;
                        s.near_push += a * a * cos;
                    }
                }
            }
            let w = 1.0 / TABLE_OFFSETS as f32;
            for v in [
                &mut s.rho,
                &mut s.near,
                &mut s.sum_a,
                &mut s.sum_a4,
                &mut s.count,
                &mut s.push,
                &mut s.near_push,
            ] {
                *v *= w;
            }
            rows.push(s);
        }
        Self { h, spacing, rows }
    }

    /// Whether this is the table for `h` and `spacing`.
    pub fn is_for(&self, h: f32, spacing: f32) -> bool {
        self.h == h && self.spacing == spacing
    }

    /// The sums at distance `d` (linear interpolation; zero at and beyond `h`; a negative
    /// `d`, a particle not yet pushed back out of the solid, reads the row at 0).
    pub fn sample(&self, d: f32) -> BoundarySample {
        if self.rows.len() < TABLE_SIZE + 1 {
            return BoundarySample {
                distance: d,
                ..BoundarySample::default()
            };
        }
        let t = (d / self.h).clamp(0.0, 1.0) * TABLE_SIZE as f32;
        let k = (t as usize).min(TABLE_SIZE - 1);
        let f = t - k as f32;
        let (a, b) = (&self.rows[k], &self.rows[k + 1]);
        let mix = |x: f32, y: f32| x + (y - x) * f;
        BoundarySample {
            distance: d,
            tag: 0,
            rho: mix(a.rho, b.rho),
            near: mix(a.near, b.near),
            sum_a: mix(a.sum_a, b.sum_a),
            sum_a4: mix(a.sum_a4, b.sum_a4),
            count: mix(a.count, b.count),
            push: mix(a.push, b.push),
            near_push: mix(a.near_push, b.near_push),
            normal: Vec2::ZERO,
        }
    }
}

/// What the container walls near one particle add to its relaxation: the kernel sums of
/// the virtual particles beyond every wall within `h` (each from the [`BoundaryTable`] at
/// the particle's distance), and the directions they push it in.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WallSample {
    /// `Σ(1−q)²` over the virtual particles (density).
    pub rho: f32,
    /// `Σ(1−q)³` (near-density).
    pub near: f32,
    /// `Σ(1−q)`, for the stability limiter.
    pub sum_a: f32,
    /// `Σ(1−q)⁴`, for the stability limiter.
    pub sum_a4: f32,
    /// Number of virtual particles within `h`.
    pub count: f32,
    /// `Σ_walls push·normal`: the pressure push per unit pressure, as a vector.
    pub push: Vec2,
    /// `Σ_walls near_push·normal`: the near-pressure push per unit near-pressure.
    pub near_push: Vec2,
}

/// The container walls as the relaxation sees them in one substep: the particles within
/// reach of a wall (a sparse list, so a pool far from its walls pays for one distance test
/// per particle and wall), and each one's [`WallSample`] at its current position, taken
/// anew in every relaxation iteration (a sample taken once per substep lags behind the
/// particle's motion over several iterations and makes the liquid at the walls jitter).
///
/// The walls of a [`Container`] take part in the density of the particles next to them as a
/// solid does (Akinci et al. 2012, as for [`BoundarySample`]): each wall is backed by a
/// square lattice of virtual particles at the rest spacing, its first row half a spacing
/// beyond the wall, whose pressure mirrors the particle's own. A particle half a spacing
/// from a wall then sees the neighbourhood it would see inside the liquid, so a liquid at
/// rest touches its walls and presses on them with its full pressure, instead of being
/// pulled away by the tension of a half-empty neighbourhood. Where two walls meet, the
/// quadrant beyond both is counted once per wall, so a particle in the corner sees a
/// little more density than in the bulk and rests a little further out.
#[derive(Debug, Clone, Default)]
pub struct WallSamples {
    /// The particles within reach of a wall, in index order.
    near: Vec<u32>,
    /// Per particle: whether it is in `near`.
    flag: Vec<bool>,
    planes: Vec<crate::container::HalfPlane>,
    h: f32,
    /// The container's friction coefficient.
    friction: f32,
    /// Against gravity (unit, or zero without gravity), for the friction's load.
    up: Vec2,
    /// The lattice table, rebuilt when `h` or the spacing changes.
    table: BoundaryTable,
}

impl WallSamples {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Finds the particles at `positions` within `h + reach` of a wall of `container`, for
    /// a liquid with interaction radius `h` and rest spacing `spacing`; `reach` is how far
    /// the relaxation may still move a particle this substep. A container whose boundary
    /// density is off ([`Container::with_boundary_density`]) gives none.
    pub fn build(
        &mut self,
        positions: &[Vec2],
        container: &Container,
        h: f32,
        spacing: f32,
        reach: f32,
        gravity: Vec2,
    ) {
        for &i in &self.near {
            if let Some(f) = self.flag.get_mut(i as usize) {
                *f = false;
            }
        }
        self.near.clear();
        self.flag.resize(positions.len(), false);
        self.planes.clear();
        if container.planes().is_empty() || !container.boundary_density() {
            return;
        }
        self.planes.extend_from_slice(container.planes());
        self.h = h;
        self.friction = container.friction();
        self.up = -gravity.normalize_or_zero();
        if !self.table.is_for(h, spacing) {
            self.table = BoundaryTable::new(h, spacing);
        }
        let limit = h + reach;
        for (i, x) in positions.iter().enumerate() {
            // `<` is false for NaN: a non-finite position is never near.
            if self.planes.iter().any(|w| w.distance(*x) < limit) {
                self.flag[i] = true;
                self.near.push(i as u32);
            }
        }
    }

    /// Whether particle `i` was within reach of a wall when the set was built.
    #[inline]
    pub fn is_near(&self, i: usize) -> bool {
        self.flag.get(i).copied().unwrap_or(false)
    }

    /// The walls' sample at position `x`: every wall within `h` adds its
    /// [`BoundaryTable`] row at the distance of `x` (a position beyond the wall reads the
    /// row at 0). `None` if no wall is within `h`.
    #[inline]
    pub fn sample(&self, x: Vec2) -> Option<WallSample> {
        let mut sample = WallSample::default();
        let mut any = false;
        for wall in &self.planes {
            let d = wall.distance(x);
            if d < self.h {
                any = true;
                let t = self.table.sample(d.max(0.0));
                sample.rho += t.rho;
                sample.near += t.near;
                sample.sum_a += t.sum_a;
                sample.sum_a4 += t.sum_a4;
                sample.count += t.count;
                sample.push += t.push * wall.normal;
                sample.near_push += t.near_push * wall.normal;
            }
        }
        any.then_some(sample)
    }

    /// The walls' friction on a particle that the walls' virtual particles push by `push`
    /// in one relaxation iteration, while it has moved by `slide` since the substep began:
    /// Coulomb's law, the tangential part of `slide` removed up to `μ` times the load (the
    /// container's [`friction`](Container::friction) `μ`), so a liquid resting on or
    /// sliding over a floor feels a friction of `μ` times its weight whatever the substep
    /// (the floor's push balances that weight over a substep). The load is the part of the
    /// push that holds the particle up against gravity: the push of a wall that the liquid
    /// only leans on also balances the liquid's own cohesion, and counting it made drops
    /// splashed onto a vertical wall cling there (sliding down at 4 cm/s). Zero when the
    /// push pulls the particle towards the wall (tension) or the container is
    /// frictionless. Unit: m.
    #[inline]
    pub fn friction(&self, push: Vec2, along: Vec2, slide: Vec2) -> Vec2 {
        let length = push.length();
        let load = push.dot(self.up);
        if self.friction <= 0.0 || push.dot(along) <= 0.0 || load <= 0.0 {
            return Vec2::ZERO;
        }
        let n = push / length;
        let tangential = slide - slide.dot(n) * n;
        -tangential.clamp_length_max(self.friction * load)
    }

    /// The particles within reach of a wall, in index order.
    pub fn near(&self) -> &[u32] {
        &self.near
    }

    /// Whether no particle is within reach of a wall.
    pub fn is_empty(&self) -> bool {
        self.near.is_empty()
    }

    /// Heap bytes held (capacities).
    pub fn heap_bytes(&self) -> usize {
        self.near.capacity() * 4
            + self.flag.capacity()
            + self.planes.capacity() * std::mem::size_of::<crate::container::HalfPlane>()
            + self.table.rows.capacity() * std::mem::size_of::<BoundarySample>()
    }
}
