use glam::Vec2;

use super::{pair_terms, PairLanes};
use crate::exec;
use crate::lanes::{row_sums, Floats, Lanes, PairBody, Portable};
use crate::neighbors::Neighbors;
use crate::params::FluidParams;
use crate::particles::Particles;

/// Largest displacement, as a fraction of `h`, that one relaxation iteration may give a
/// particle (Jacobi) or a pair (Gauss–Seidel). The pressure displacement grows with `Δt²·k`;
/// at time steps far above the stable range it would throw particles many radii per step
/// and the liquid would explode. A fifth of a radius per iteration still resolves any
/// overlap within a few substeps, and caps the speed a relaxation can give a particle at
/// `0.2·h/Δt` per substep (5 m/s at the defaults), which keeps even a clump of hundreds of
/// particles spawned at one point from bursting into fast spray.
pub const MAX_DISPLACEMENT: f32 = 0.2;

/// Largest eigenvalue the limiter lets a Jacobi iteration have. The iteration is stable
/// below 2 (at 2 the stiffest mode flips sign every iteration without decaying); at 1.5 it
/// still decays by half per iteration.
const LIMITER_TARGET: f32 = 1.5;

/// What a solid surface near a particle adds to its relaxation (boundary density): the
/// kernel sums over virtual particles filling the solid beyond the surface, given by an
/// [`Obstacles`](crate::Obstacles) hook for [`relax_jacobi_with_boundary`].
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
    samples: Vec<(u32, BoundarySample)>,
    /// Per particle: its slot in `samples`, or `u32::MAX`.
    slot: Vec<u32>,
    /// Per particle: how far the solids pushed it this substep (zero without a sample).
    push: Vec<Vec2>,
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

    /// Heap bytes held (capacities).
    pub fn heap_bytes(&self) -> usize {
        self.samples.capacity() * std::mem::size_of::<(u32, BoundarySample)>()
            + self.slot.capacity() * 4
            + self.push.capacity() * std::mem::size_of::<Vec2>()
    }
}

/// Per-particle scratch of the pair passes, reused between calls (it allocates only when the
/// particle count grows): the Jacobi relaxation's coefficients, and the packed positions and
/// velocities of [`apply_viscosity`](crate::step::apply_viscosity), which share one buffer
/// (the passes run one after the other). 20 bytes per particle with the Jacobi relaxation,
/// 16 with Gauss–Seidel (only the viscosity pass uses it then).
#[derive(Debug, Clone, Default)]
pub struct RelaxCoeffs {
    /// `[x, y, P, Pⁿ]` of each particle in the relaxation, `[x, y, vx, vy]` in the
    /// viscosity pass: what a neighbour reads of it, in one 16-byte load.
    packed: Vec<[f32; 4]>,
    /// The stability limiter's `1/max(1, λ/1.5)` of each particle.
    limit: Vec<f32>,
}

impl RelaxCoeffs {
    /// Empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Heap bytes held (capacities).
    pub fn heap_bytes(&self) -> usize {
        self.packed.capacity() * 16 + self.limit.capacity() * 4
    }

    /// The packed buffer, `n` long (contents unspecified).
    pub(crate) fn packed_for(&mut self, n: usize) -> &mut [[f32; 4]] {
        self.packed.resize(n, [0.0; 4]);
        &mut self.packed
    }
}

/// Kernel sums of particle `i` over its neighbours within `h`, with `a = 1 − q`.
#[derive(Default)]
struct KernelSums {
    /// Density `Σa²` (Algorithm 2).
    rho: f32,
    /// Near-density `Σa³`.
    near: f32,
    /// `Σa`, for the limiter.
    sum_a: f32,
    /// `Σa⁴`, for the limiter.
    sum_a4: f32,
    /// Neighbours within `h`.
    count: f32,
}

/// Kernel sums of particle `i`: eight (or four) neighbours at a time in SIMD lanes (the
/// last octet padded, see [`octets`](crate::lanes::octets)). The lane order is fixed by the
/// row, so results stay identical on any thread count.
#[inline(always)]
fn kernel_sums<L: Lanes>(
    l: L,
    pos: &[Vec2],
    neighbors: &Neighbors,
    i: usize,
    h2: f32,
    inv_h: f32,
) -> KernelSums {
    debug_assert_eq!(neighbors.len(), pos.len());
    let xi = pos[i];
    let body = DensityLanes {
        pos,
        k: PairLanes::new(l, h2, inv_h),
        xi: [l.splat(xi.x), l.splat(xi.y)],
    };
    // SAFETY: row indices are below `neighbors.len()`, as is `i`; both callers check that
    // `pos` is at least that long.
    let [rho, near, sum_a, sum_a4, count] = unsafe {
        row_sums(l, neighbors.of(i), i, &body, |_| {
            unreachable!("the density body never declines an octet")
        })
    };
    KernelSums {
        rho,
        near,
        sum_a,
        sum_a4,
        count,
    }
}

/// The terms of [`KernelSums`] in SIMD lanes, as `[ρ, ρⁿ, Σa, Σa⁴, count]`.
struct DensityLanes<'a, F> {
    pos: &'a [Vec2],
    k: PairLanes<F>,
    /// Particle `i`'s position.
    xi: [F; 2],
}

impl<L: Lanes> PairBody<L, 5> for DensityLanes<'_, L::F> {
    #[inline(always)]
    unsafe fn lanes(&self, l: L, j: &[u32], len: usize, acc: [L::F; 5]) -> Option<[L::F; 5]> {
        let Self {
            pos,
            k,
            xi: [xs, ys],
        } = *self;
        let PairLanes {
            zero,
            one,
            h2,
            inv_h,
            ..
        } = k;
        // SAFETY: the caller's guarantee.
        let [xj, yj] = unsafe { l.positions(pos, j) };
        let (dx, dy) = (xj - xs, yj - ys);
        let r2 = dx * dx + dy * dy;
        let inside = r2.lt(h2) & l.first(len);
        let a = L::F::select(inside, one - r2.sqrt() * inv_h, zero);
        let a2 = a * a;
        let [rho, near, sum_a, sum_a4, count] = acc;
        Some([
            rho + a2,
            near + a2 * a,
            sum_a + a,
            sum_a4 + a2 * a2,
            count + L::F::select(inside, one, zero),
        ])
    }
}

/// `1/max(1, λ/1.5)`, without a branch (the limiter is active in part of the bulk and
/// not in the rest, so a branch on it mispredicts). A NaN `λ` gives 1.
#[inline]
fn limiter(lambda: f32) -> f32 {
    1.0 / (lambda / LIMITER_TARGET).max(1.0)
}

/// `Gᵢ·2h/Δt²·(1 + 1/Nᵢ)`: the limiter's estimate of the largest eigenvalue of one
/// relaxation update around particle `i`, before the `Δt²/2h` factor (see
/// [`relax_jacobi`]).
#[inline]
fn stiffness_bound(p: f32, k: f32, k_near: f32, s: &KernelSums) -> f32 {
    let gain = 2.0 * s.count * p.max(0.0)
        + 4.0 * k_near * s.near * s.sum_a
        + 4.0 * k * s.rho
        + 6.0 * k_near * s.sum_a4;
    gain * (1.0 + 1.0 / s.count.max(1.0))
}

/// Double density relaxation (Clavet et al. 2005, §4, Algorithm 2), parallel gather
/// (Jacobi) form; see [`Relaxation::Jacobi`](crate::Relaxation::Jacobi).
///
/// Each iteration: (1) every particle's density `ρ = Σ(1−q)²` and near-density
/// `ρⁿ = Σ(1−q)³` at the current positions; (2) every particle's displacement
/// `Δxᵢ = −Δt²/2 · Σⱼ ((Pᵢ+Pⱼ)(1−q) + (Pⁿᵢ+Pⁿⱼ)(1−q)²)·r̂ᵢⱼ / Lᵢⱼ` with `P = k(ρ−ρ₀)`,
/// `Pⁿ = kₙ·ρⁿ` (eqs. 2–5), clamped to [`MAX_DISPLACEMENT`]`·h`, written to `scratch` and
/// swapped in.
///
/// `Lᵢⱼ = max(1, λᵢ/1.5, λⱼ/1.5)` is a stability limiter (ours, not the paper's), with
/// `λᵢ = Gᵢ·(1 + 1/Nᵢ)` and
/// `Gᵢ = Δt²/(2h) · (2Nᵢ·max(Pᵢ, 0) + 4Pⁿᵢ·Σ(1−q) + 4k·ρᵢ + 6kₙ·Σ(1−q)⁴)`: the sum over the
/// `Nᵢ` neighbours of the pair term's derivative with respect to the pair distance, i.e. an
/// estimate of the largest eigenvalue of one update (tight for an isolated pair, where it
/// is `2G`, and for a large neighbourhood, where it is about `G`). A Jacobi step is stable
/// below 2; the limiter keeps it at 1.5. Where `λ ≤ 1.5` this is exactly the paper's
/// update; where the paper's step would overshoot — stiff parameters, large time steps, the
/// high pressure deep in a tall column — it shrinks to a stable one instead of exploding.
/// The fixed point is unchanged, so the liquid settles where the paper's would, only more
/// softly. With the defaults it is already active in the bulk (doubling the stiffness
/// changes nothing, see `docs/accuracy.md`). `Lᵢⱼ` is symmetric, so momentum is conserved
/// exactly (unless the displacement clamp engages).
///
/// # Panics
/// If `neighbors` was built for a different number of particles.
pub fn relax_jacobi(
    particles: &mut Particles,
    neighbors: &Neighbors,
    params: &FluidParams,
    dt: f32,
    scratch: &mut Vec<Vec2>,
    coeffs: &mut RelaxCoeffs,
) {
    relax_jacobi_general(
        particles, neighbors, params, dt, scratch, coeffs, None, None,
    );
}

/// [`relax_jacobi`] with solid boundaries: a particle's [`BoundarySample`] adds the virtual
/// particles of the solid near it to its kernel sums, and they push it along the surface
/// normal with the mirrored pressure, `Δxᵢ += Δt²/Lᵢ·(Pᵢ·push + Pⁿᵢ·near_push)·normal` (the
/// pair term of eq. 6 with `Pⱼ = Pᵢ`, summed over the virtual particles). Like the liquid's
/// own pairs this includes tension, so a thin film clings a little to a solid (wetting). The push of
/// every iteration is summed in [`Boundary::push`], so the caller can give the solid the
/// opposite momentum. The samples are taken once per substep: with several iterations they
/// lag behind the particles' motion.
///
/// # Panics
/// If `boundary` was not [`begun`](Boundary::begin) for this many particles, or `neighbors`
/// was built for a different number of particles.
pub fn relax_jacobi_with_boundary(
    particles: &mut Particles,
    neighbors: &Neighbors,
    params: &FluidParams,
    dt: f32,
    scratch: &mut Vec<Vec2>,
    coeffs: &mut RelaxCoeffs,
    boundary: &mut Boundary,
) {
    assert_eq!(
        boundary.slot.len(),
        particles.len(),
        "Boundary::begin was not called for this many particles"
    );
    relax_jacobi_general(
        particles,
        neighbors,
        params,
        dt,
        scratch,
        coeffs,
        Some(boundary),
        None,
    );
}

/// A [`Boundary`] split into its slots, samples and pushes.
type BoundaryParts<'a> = (
    &'a [u32],
    &'a [(u32, BoundarySample)],
    Option<&'a mut Vec<Vec2>>,
);

/// [`relax_jacobi`] with optional boundary samples (see [`relax_jacobi_with_boundary`])
/// and optional per-particle `[ρ₀, k, k_near]` in `pressure` (several liquids,
/// temperature: only the per-particle pressure pass changes). Every combination compiles
/// to its own loop, so what is absent costs nothing.
#[allow(clippy::too_many_arguments)]
pub(crate) fn relax_jacobi_general(
    particles: &mut Particles,
    neighbors: &Neighbors,
    params: &FluidParams,
    dt: f32,
    scratch: &mut Vec<Vec2>,
    coeffs: &mut RelaxCoeffs,
    boundary: Option<&mut Boundary>,
    pressure: Option<&[[f32; 3]]>,
) {
    let job = Jacobi {
        particles,
        neighbors,
        params,
        dt,
        scratch,
        coeffs,
    };
    let uniform = [params.rest_density, params.stiffness, params.near_stiffness];
    match (boundary, pressure) {
        (None, None) => job.run::<false, _>(None, |_| uniform),
        (None, Some(p)) => job.run::<false, _>(None, |i| p[i]),
        (Some(b), None) => job.run::<true, _>(Some(b), |_| uniform),
        (Some(b), Some(p)) => job.run::<true, _>(Some(b), |i| p[i]),
    }
}

/// The state one Jacobi relaxation works on.
struct Jacobi<'a> {
    particles: &'a mut Particles,
    neighbors: &'a Neighbors,
    params: &'a FluidParams,
    dt: f32,
    scratch: &'a mut Vec<Vec2>,
    coeffs: &'a mut RelaxCoeffs,
}

impl Jacobi<'_> {
    /// The iterations, with (`B = true`) or without boundary terms and with the pressure
    /// parameters of particle `i` from `material(i)`.
    #[inline(always)]
    fn run<const B: bool, M: Fn(usize) -> [f32; 3] + Sync>(
        self,
        boundary: Option<&mut Boundary>,
        material: M,
    ) {
        let Jacobi {
            particles,
            neighbors,
            params,
            dt,
            scratch,
            coeffs,
        } = self;
        // Split borrows: the samples are read by both passes, the pushes written by the second.
        let (slots, list, mut pushed): BoundaryParts<'_> = match boundary {
            Some(Boundary {
                samples,
                slot,
                push,
            }) if B => (&slot[..], &samples[..], Some(push)),
            _ => (&[], &[], None),
        };
        let samples = Samples::<B> { slots, list };
        let h = params.interaction_radius;
        let (h2, inv_h) = (h * h, 1.0 / h);
        let scale = 0.5 * dt * dt;
        let n = particles.len();
        // The passes gather without bounds checks (see `Neighbors`).
        assert_eq!(
            neighbors.len(),
            n,
            "relax_jacobi: the neighbour lists were built for a different number of particles"
        );
        scratch.resize(n, Vec2::ZERO);
        coeffs.packed.resize(n, [0.0; 4]);
        coeffs.limit.resize(n, 0.0);
        for _ in 0..params.relaxation_iterations {
            let density = DensityPass {
                pos: &particles.pos,
                neighbors,
                samples,
                material: &material,
                h2,
                inv_h,
                gain_scale: scale * inv_h,
            };
            exec::map_kernel4(
                &mut particles.density,
                &mut particles.near_density,
                &mut coeffs.packed,
                &mut coeffs.limit,
                &density,
            );
            let displace = DisplacePass {
                packed: &coeffs.packed,
                limit: &coeffs.limit,
                neighbors,
                samples,
                h2,
                inv_h,
                scale,
                max_dx: MAX_DISPLACEMENT * h,
            };
            if let Some(push) = pushed.as_deref_mut() {
                exec::map_kernel_add(scratch, push, &displace);
            } else {
                exec::map_kernel(scratch, &FirstOf(&displace));
            }
            std::mem::swap(&mut particles.pos, scratch);
        }
    }
}

/// The boundary samples of one substep as the passes read them (none unless `B`).
#[derive(Clone, Copy)]
struct Samples<'a, const B: bool> {
    slots: &'a [u32],
    list: &'a [(u32, BoundarySample)],
}

impl<const B: bool> Samples<'_, B> {
    #[inline(always)]
    fn of(&self, i: usize) -> Option<&BoundarySample> {
        match self.slots.get(i) {
            Some(&k) if B && k != u32::MAX => Some(&self.list[k as usize].1),
            _ => None,
        }
    }
}

/// First pass of a Jacobi iteration: each particle's density, near-density, pressures and
/// limiter, as `(ρ, ρⁿ, [x, y, P, Pⁿ], limiter)`.
struct DensityPass<'a, M, const B: bool> {
    pos: &'a [Vec2],
    neighbors: &'a Neighbors,
    samples: Samples<'a, B>,
    material: &'a M,
    h2: f32,
    inv_h: f32,
    gain_scale: f32,
}

impl<M: Fn(usize) -> [f32; 3] + Sync, const B: bool> exec::Kernel for DensityPass<'_, M, B> {
    type Out = (f32, f32, [f32; 4], f32);

    #[inline(always)]
    fn run<L: Lanes>(&self, lanes: L, i: usize) -> Self::Out {
        let Self {
            pos,
            neighbors,
            samples,
            material,
            h2,
            inv_h,
            gain_scale,
        } = *self;
        let sample_of = |i: usize| samples.of(i);
        #[allow(unused_mut)]
        let mut sums = kernel_sums(lanes, pos, neighbors, i, h2, inv_h);
        if let Some(b) = sample_of(i) {
            sums.rho += b.rho;
            sums.near += b.near;
            sums.sum_a += b.sum_a;
            sums.sum_a4 += b.sum_a4;
            sums.count += b.count;
        }
        let (rho, near) = (sums.rho, sums.near);
        let [rho0, k, k_near] = material(i);
        let p = k * (rho - rho0);
        let pn = k_near * near;
        let lambda = stiffness_bound(p, k, k_near, &sums) * gain_scale;
        let xi = pos[i];
        (rho, near, [xi.x, xi.y, p, pn], limiter(lambda))
    }
}

/// Second pass of a Jacobi iteration: each particle's new position, and the part of its
/// displacement due to the solid (for the boundary's push).
struct DisplacePass<'a, const B: bool> {
    packed: &'a [[f32; 4]],
    limit: &'a [f32],
    neighbors: &'a Neighbors,
    samples: Samples<'a, B>,
    h2: f32,
    inv_h: f32,
    scale: f32,
    max_dx: f32,
}

impl<const B: bool> exec::Kernel for DisplacePass<'_, B> {
    type Out = (Vec2, Vec2);

    #[inline(always)]
    fn run<L: Lanes>(&self, lanes: L, i: usize) -> (Vec2, Vec2) {
        let Self {
            packed,
            limit,
            neighbors,
            samples,
            h2,
            inv_h,
            scale,
            max_dx,
        } = *self;
        let sample_of = |i: usize| samples.of(i);
        let [xix, xiy, p_i, pn_i] = packed[i];
        let (xi, lim_i) = (Vec2::new(xix, xiy), limit[i]);
        let pair = |j: usize| -> Vec2 {
            let [xjx, xjy, p_j, pn_j] = packed[j];
            let d = Vec2::new(xjx, xjy) - xi;
            let r2 = d.dot(d);
            if r2 < h2 {
                let (a, rhat) = pair_terms(d, r2, h2, inv_h, i, j);
                let m = a * ((p_i + p_j) + (pn_i + pn_j) * a) * lim_i.min(limit[j]);
                -m * rhat
            } else {
                Vec2::ZERO
            }
        };
        // Eight (or four) neighbours at a time in SIMD lanes, see `DisplaceLanes`.
        let mut dx = Vec2::ZERO;
        let l = lanes;
        let body = DisplaceLanes {
            packed,
            limit,
            k: PairLanes::new(l, h2, inv_h),
            xi: [l.splat(xi.x), l.splat(xi.y)],
            pressures: [l.splat(p_i), l.splat(pn_i)],
            limit_i: l.splat(lim_i),
        };
        // SAFETY: row indices are below `neighbors.len()`, as is `i`; `Jacobi::run` checked
        // that `packed` and `limit` are at least that long.
        let [sx, sy] =
            unsafe { row_sums(l, neighbors.of(i), i, &body, |j| dx += pair(j as usize)) };
        dx += Vec2::new(sx, sy);
        if let Some(b) = sample_of(i) {
            // The virtual particles of the solid, with the mirrored pressure.
            // The mirrored pair term, tension included: the bulk of a Clavet liquid at
            // rest is below ρ₀ (negative P) and held apart by the near-pressure, and
            // the solid's virtual particles must see the same balance.
            let wall = (2.0 * lim_i * (p_i * b.push + pn_i * b.near_push)) * b.normal;
            let total = scale * (dx + wall);
            let clamped = total.clamp_length_max(max_dx);
            let share = if total == clamped {
                1.0
            } else {
                clamped.length() / total.length()
            };
            (xi + clamped, (scale * share) * wall)
        } else {
            (xi + (scale * dx).clamp_length_max(max_dx), Vec2::ZERO)
        }
    }
}

/// The pair terms of [`DisplacePass`] in SIMD lanes (the same per-pair arithmetic as its
/// scalar `pair`), as `[Σ −m·r̂ₓ, Σ −m·r̂ᵧ]`: each neighbour's position and pressures are
/// one 16-byte load, transposed into lanes. Lanes outside `h` (and the padding) get
/// `r = h`, so nothing divides by zero, and add exact zeros. An octet with a coincident
/// pair takes the scalar path, for its safe direction.
struct DisplaceLanes<'a, F> {
    packed: &'a [[f32; 4]],
    limit: &'a [f32],
    k: PairLanes<F>,
    /// Particle `i`'s position, its pressure and near-pressure, and its limiter.
    xi: [F; 2],
    pressures: [F; 2],
    limit_i: F,
}

impl<L: Lanes> PairBody<L, 2> for DisplaceLanes<'_, L::F> {
    #[inline(always)]
    unsafe fn lanes(&self, l: L, j: &[u32], len: usize, acc: [L::F; 2]) -> Option<[L::F; 2]> {
        let Self {
            packed,
            limit,
            k,
            xi: [xs, ys],
            pressures: [pis, pnis],
            limit_i,
        } = *self;
        let PairLanes {
            zero,
            one,
            h2,
            inv_h,
            coincident,
        } = k;
        // SAFETY: the caller's guarantee.
        let [xj, yj, p_j, pn_j] = unsafe { l.packed(packed, j) };
        let (ddx, ddy) = (xj - xs, yj - ys);
        let r2 = ddx * ddx + ddy * ddy;
        let inside = r2.lt(h2) & l.first(len);
        if L::F::any(r2.le(coincident) & inside) {
            return None;
        }
        // SAFETY: as for `packed`.
        let limj = unsafe { l.gather(limit, j) };
        let r = L::F::select(inside, r2, h2).sqrt();
        let a = L::F::select(inside, one - r * inv_h, zero);
        let m = a * ((pis + p_j) + (pnis + pn_j) * a) * limit_i.min(limj);
        let inv_r = one / r;
        let [sx, sy] = acc;
        Some([sx - m * (ddx * inv_r), sy - m * (ddy * inv_r)])
    }
}

/// A kernel's first output only.
struct FirstOf<'a, K>(&'a K);

impl<A: Send, P, K: exec::Kernel<Out = (A, P)>> exec::Kernel for FirstOf<'_, K> {
    type Out = A;

    #[inline(always)]
    fn run<L: Lanes>(&self, lanes: L, i: usize) -> A {
        self.0.run(lanes, i).0
    }
}

/// Double density relaxation exactly as the paper's Algorithm 2: a sequential, in-place
/// sweep (Gauss–Seidel) over the particles in index order, each pushing its neighbours by
/// `D/2` and itself by `−D/2` with `D = Δt²(P(1−q) + Pⁿ(1−q)²)·r̂ᵢⱼ` (eq. 6), `|D|` clamped
/// to [`MAX_DISPLACEMENT`]`·h`, and scaled by the same stability limiter as
/// [`relax_jacobi`] (from particle `i`'s own kernel sums). Single-threaded by nature; see
/// [`Relaxation::GaussSeidel`](crate::Relaxation::GaussSeidel).
///
/// # Panics
/// If `neighbors` was built for a different number of particles.
pub fn relax_gauss_seidel(
    particles: &mut Particles,
    neighbors: &Neighbors,
    params: &FluidParams,
    dt: f32,
) {
    let h = params.interaction_radius;
    let (h2, inv_h) = (h * h, 1.0 / h);
    let (k, k_near, rho0) = (params.stiffness, params.near_stiffness, params.rest_density);
    let dt2 = dt * dt;
    let gain_scale = 0.5 * dt2 * inv_h;
    let max_d = MAX_DISPLACEMENT * h;
    let pos = &mut particles.pos;
    // `kernel_sums` gathers without bounds checks (see `Neighbors`).
    assert_eq!(
        neighbors.len(),
        pos.len(),
        "relax_gauss_seidel: the neighbour lists were built for a different number of particles"
    );
    for _ in 0..params.relaxation_iterations {
        for i in 0..pos.len() {
            let sums = kernel_sums(Portable, pos, neighbors, i, h2, inv_h);
            let (rho, near) = (sums.rho, sums.near);
            particles.density[i] = rho;
            particles.near_density[i] = near;
            let p = k * (rho - rho0);
            let pn = k_near * near;
            let lambda = stiffness_bound(p, k, k_near, &sums) * gain_scale;
            let inv_limit = limiter(lambda);
            let xi = pos[i];
            let mut dx = Vec2::ZERO;
            for &j in neighbors.of(i) {
                let j = j as usize;
                let d = pos[j] - xi;
                let r2 = d.dot(d);
                if r2 < h2 {
                    let (a, rhat) = pair_terms(d, r2, h2, inv_h, i, j);
                    let disp = (dt2 * inv_limit * a * (p + pn * a) * rhat).clamp_length_max(max_d);
                    pos[j] += 0.5 * disp;
                    dx -= 0.5 * disp;
                }
            }
            pos[i] += dx;
        }
    }
}
