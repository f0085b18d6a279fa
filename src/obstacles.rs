//! Collision geometry beyond the [`Container`](crate::Container): the hook through which
//! moving bodies (for example rapier colliders, feature `rapier`) take part in every
//! substep, and the boundary samples ([`Boundary`]) through which their surfaces count in
//! the liquid's density.

use glam::Vec2;

use crate::grid::SpatialHash;
use crate::params::FluidParams;
use crate::step::BoundaryTable;

/// What an [`Obstacles`] hook sees of one substep, after the relaxation moved the
/// particles to their predicted positions and before the container walls are applied.
///
/// A particle moved this substep along the segment `previous[i] → positions[i]`; the hook
/// moves `positions[i]` (and nothing else) to resolve collisions, and the step derives the
/// velocity from the result (`v = (x − xᵖʳᵉᵛ)/Δt`), so moving a particle by `Δx` changes its
/// momentum by `m·Δx/Δt`.
pub struct SubstepView<'a> {
    /// Predicted positions, to correct. Unit: m.
    pub positions: &'a mut [Vec2],
    /// Positions at the start of the substep. Unit: m.
    pub previous: &'a [Vec2],
    /// The spatial hash of `previous` (cell size `h·(1 + skin)`, see
    /// [`FluidParams::neighbor_skin`]), for finding particles near a shape with
    /// [`SpatialHash::for_each_in_rect`].
    pub grid: &'a SpatialHash,
    /// The fluid's parameters.
    pub params: &'a FluidParams,
    /// Substep length. Unit: s.
    pub dt: f32,
    /// Index of this substep within the frame, `0..count`.
    pub index: u32,
    /// Substeps in this frame.
    pub count: u32,
    /// This substep's boundary samples and how far they pushed each particle away from the
    /// solids ([`Boundary::push`]); `None` without boundary density this substep.
    pub boundary: Option<&'a Boundary>,
}

/// What an [`Obstacles`] hook sees before the relaxation of a substep, to report the solid
/// surfaces near each particle (boundary density, see
/// [`BoundarySample`]).
pub struct BoundaryView<'a> {
    /// Predicted positions (the relaxation starts from these). Unit: m.
    pub positions: &'a [Vec2],
    /// Positions at the start of the substep. Unit: m.
    pub previous: &'a [Vec2],
    /// The spatial hash of `previous`.
    pub grid: &'a SpatialHash,
    /// The fluid's parameters.
    pub params: &'a FluidParams,
    /// Index of this substep within the frame, `0..count`.
    pub index: u32,
    /// Substeps in this frame.
    pub count: u32,
    /// Empty on entry: [`set`](Boundary::set) a
    /// [`BoundarySample`] for each particle within
    /// `h` of a solid.
    pub boundary: &'a mut Boundary,
}

/// Collision geometry resolved in every substep of [`FluidWorld::step_with`]
/// (Clavet et al. 2005, §6 and Algorithm 6: particle–body collisions after the
/// relaxation).
///
/// [`FluidWorld::step_with`]: crate::FluidWorld::step_with
pub trait Obstacles {
    /// Whether [`boundary`](Self::boundary) should be called this substep (default
    /// `false`: no boundary samples are allocated or filled).
    fn wants_boundary(&self) -> bool {
        false
    }

    /// Before the relaxation, when [`wants_boundary`](Self::wants_boundary): sets the
    /// boundary samples of the particles near solid surfaces. Used with
    /// [`Relaxation::Jacobi`](crate::Relaxation::Jacobi) only.
    fn boundary(&mut self, view: BoundaryView<'_>) {
        let _ = view;
    }

    /// Resolves collisions of the particles with this geometry for one substep.
    fn collide(&mut self, substep: SubstepView<'_>);
}

/// What a solid surface near a particle adds to its relaxation (boundary density): the
/// kernel sums over virtual particles filling the solid beyond the surface, given by an
/// [`Obstacles`] hook for [`relax_jacobi_with_boundary`](crate::step::relax_jacobi_with_boundary).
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
    pub(crate) samples: Vec<(u32, BoundarySample)>,
    /// Per particle: its slot in `samples`, or `u32::MAX`.
    pub(crate) slot: Vec<u32>,
    /// Per particle: how far the solids pushed it this substep (zero without a sample).
    pub(crate) push: Vec<Vec2>,
    /// Per sample: the particle's position when the sample was taken (see
    /// [`follow`](Self::follow)).
    pub(crate) origin: Vec<Vec2>,
    /// The virtual lattice's table for the liquid's `h` and rest spacing.
    pub(crate) table: BoundaryTable,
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
    pub(crate) fn at(&self, k: usize, x: Vec2) -> BoundarySample {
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
