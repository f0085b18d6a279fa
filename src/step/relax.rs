use glam::Vec2;

use super::boundary::{WallSample, WallSamples};
use super::PairContext;
use crate::exec;
use crate::kernel::{pair_terms, pressure_pair, PairLanes};
use crate::lanes::{group_sums, row_sums, Floats, GroupBody, Lanes, PairBody, Portable};
use crate::neighbors::{Neighbors, GROUP};
use crate::obstacles::{Boundary, BoundarySample};
use crate::params::FluidParams;
use crate::particles::Particles;

/// Largest displacement, as a fraction of `h`, that one substep's relaxation may give a
/// particle (Jacobi) or a pair (Gauss–Seidel), shared evenly by its iterations (each
/// clamps at `MAX_DISPLACEMENT·h/n`). The pressure displacement grows with `Δt²·k`; at
/// time steps far above the stable range it would throw particles many radii per step and
/// the liquid would explode. A fifth of a radius per substep still resolves any overlap
/// within a few substeps, and caps the speed a relaxation can give a particle at
/// `0.2·h/Δt` (7 m/s at the defaults, whatever the resolution: the substep scales with
/// `h`), which keeps even a clump of hundreds of particles spawned at one point from
/// bursting into fast spray. (Per iteration, more iterations would raise that speed: with 2
/// iterations a clump burst at 20 m/s rms.)
pub const MAX_DISPLACEMENT: f32 = 0.2;

/// Largest eigenvalue the limiter lets a Jacobi iteration have. The iteration is stable
/// below 2 (at 2 the stiffest mode flips sign every iteration without decaying); at 1.5 it
/// still decays by half per iteration.
const LIMITER_TARGET: f32 = 1.5;

/// The largest gain per iteration the incompressibility pressure takes of the rest
/// lattice's stability budget (the limiter's target eigenvalue 1.5, less Clavet's
/// pressures). Clavet's share
/// of the budget falls with `Δt²`, so without this bound more substeps hand the
/// incompressibility pressure more of it, up to the whole 1.5, and together with the
/// carried pressure ([`PRESSURE_CARRY`]) that gain keeps deep pools from coming to rest.
/// Measured on a pool 1 m wide and 2 m deep released at rest, rms speed 15 s later: at
/// 8 substeps of 3 iterations (gain 1.39 unbounded) 0.073 m/s, bounded at 1.2 0.0029; at
/// 12 × 3 0.116 and 0.0075; 4 m deep at 8 × 3 0.084 and 0.0115. The presets of 4 substeps
/// take less (Fast 0.85, Balanced 1.07) and are unchanged; `Accurate`'s 6 × 3 took 1.31
/// (its front against Martin & Moyce moved from 3.75% to 3.73%). Ours.
pub const INCOMPRESSIBILITY_GAIN_MAX: f32 = 1.2;

/// How much of its incompressibility pressure a particle carries into the next substep,
/// as the warm start of that substep's relaxation (ours; Ihmsen et al. 2014, "Implicit
/// Incompressible SPH", §4, start each step's pressure solve from half the last step's
/// pressure too).
///
/// Without a warm start the incompressibility pressure is a penalty: it builds up from
/// zero in every substep, so a pool must stay compressed by `∝ g·Δt²/n` to hold its weight
/// (a released 0.5 m block settled at 0.984 of its height at `Fast`'s 4 × 2). Carrying a
/// share `β` of it leaves only `1 − β` to rebuild: the same block settles at 0.992, a 2 m
/// pool at the defaults at 0.976 instead of 0.967. Above a half, the carry is unstable for
/// the slow modes the few iterations barely correct: for a mode that one substep's
/// iterations shrink by a factor `r`, the linear map of (position, velocity, carried
/// pressure) has a spectral radius above 1 for `r` near 1 once `β > 1/2` (1.004 at `β =
/// 0.55`, 1.15 at `β = 1`), and `β = 1/2` is the largest share that never grows. Measured
/// the same way: at 0.6 a 4 m pool kept 0.05 m/s rms, at 1 every pool boiled at 0.3 m/s.
pub const PRESSURE_CARRY: f32 = 0.5;

/// The pair passes' one per-particle scratch, reused between calls (it allocates only when
/// the particle count grows): the Jacobi relaxation's packed positions and pressures, and
/// the packed positions and velocities of [`apply_viscosity`](crate::step::apply_viscosity),
/// which share one buffer (the passes run one after the other); and the relaxation's last
/// pressures ([`pressures`](Self::pressures)). 24 bytes per particle with the Jacobi
/// relaxation, 16 with Gauss–Seidel (only the viscosity pass uses it then). It was called
/// `RelaxCoeffs`.
#[derive(Debug, Clone, Default)]
pub struct PairScratch {
    /// `[x, y, P, Pⁿ]` of each particle in the relaxation, `[x, y, vx, vy]` in the
    /// viscosity pass: what a neighbour reads of it, in one 16-byte load.
    packed: Vec<[f32; 4]>,
    /// Each particle's incompressibility pressure in the last relaxation iteration, as the
    /// displacement used it, and the substep's total incompressibility pressure so far
    /// (see [`PairScratch::pressures`]; the whole pressure is in `packed`).
    pressure: Vec<[f32; 2]>,
    /// `1/n` for the `n` iterations of the last relaxation.
    share: f32,
}

impl PairScratch {
    /// Empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Heap bytes held (capacities).
    pub fn heap_bytes(&self) -> usize {
        self.packed.capacity() * 16 + self.pressure.capacity() * 8
    }

    /// Each particle's `[P, P_c]` in the last Jacobi relaxation iteration, per iteration:
    /// its Clavet pressure as the displacement used it (already scaled for stability) plus
    /// the incompressibility pressure `P_c` (see [`FluidParams::incompressibility`]), and
    /// `P_c` alone, where `P_c` is the substep's whole incompressibility pressure divided
    /// evenly among its `n` iterations (the displacement applies it as it accumulates).
    /// In a liquid at rest `P` grows linearly with depth, by
    /// `4g/(h·Σq(1−q)·n)` per unit depth for `n` relaxation iterations (the hydrostatic
    /// balance of the pair displacements with gravity; `Σq(1−q)` is
    /// [`LatticeSums::stress`](crate::LatticeSums::stress) of the rest lattice). Unit:
    /// m/s². Empty before the first Jacobi relaxation, and after a world's Gauss–Seidel
    /// relaxation (the standalone [`relax_gauss_seidel`] leaves it as it was).
    pub fn pressures(&self) -> Vec<[f32; 2]> {
        let share = self.share;
        if self.packed.len() != self.pressure.len() {
            return Vec::new();
        }
        self.pressure
            .iter()
            .zip(&self.packed)
            .map(|(&[applied, total], q)| {
                let held = total * share;
                [q[2] - applied + held, held]
            })
            .collect()
    }

    /// Forgets the last Jacobi relaxation's pressures, before a Gauss–Seidel relaxation:
    /// it keeps none, and the viscosity pass overwrites the packed buffer they are read
    /// from, so [`pressures`](Self::pressures) is empty after it.
    pub(crate) fn forget_pressures(&mut self) {
        self.pressure.clear();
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
    /// Neighbours within `h`.
    count: f32,
    /// The pressure's sensitivity terms of the limiter: `Σa²` over the neighbours, plus
    /// `push²` for a solid (see [`KernelSums::add_solid`]).
    bound_rho: f32,
    /// The near-pressure's: `Σa⁴`, plus `near_push²` for a solid.
    bound_a4: f32,
}

impl KernelSums {
    /// Adds the virtual particles of a solid (a [`BoundarySample`] or [`WallSample`]) with
    /// density `rho`, near-density `near`, `Σa`, count, and pushes `push = Σa·cos θ`,
    /// `near_push = Σa²·cos θ` (as magnitudes).
    ///
    /// For the limiter, a solid is not like as many independent neighbours: its virtual
    /// particles mirror the particle's own pressure, so when the particle moves towards the
    /// solid, all of them push harder at once. The derivative of the solid's push
    /// `Δt²·(P·push + Pⁿ·near_push)` with respect to the distance is
    /// `Δt²/h·(2k·push² + 3k_near·near_push²)`, in place of the `Δt²/h·(2k·Σa² +
    /// 3k_near·Σa⁴)` of independent pairs (which underestimates it several times over and
    /// lets the liquid at a wall jitter).
    #[inline(always)]
    fn add_solid(
        &mut self,
        rho: f32,
        near: f32,
        sum_a: f32,
        count: f32,
        push: f32,
        near_push: f32,
    ) {
        self.rho += rho;
        self.near += near;
        self.sum_a += sum_a;
        self.count += count;
        self.bound_rho += push * push;
        self.bound_a4 += near_push * near_push;
    }
}

/// Kernel sums of particle `i` over its neighbours `row` (copied out of the lists): eight
/// (or four) neighbours at a time in SIMD lanes (the last octet padded, see
/// [`octets`](crate::lanes::octets)), for the sequential Gauss–Seidel sweep.
///
/// # Safety
/// Every index in `row`, and `i`, must be below `pos.len()`.
#[inline(always)]
unsafe fn kernel_sums<L: Lanes>(
    l: L,
    pos: &[Vec2],
    row: &[u32],
    i: usize,
    h2: f32,
    inv_h: f32,
) -> KernelSums {
    let xi = pos[i];
    let body = DensityLanes {
        pos,
        k: PairLanes::new(l, h2, inv_h),
        xi: [l.splat(xi.x), l.splat(xi.y)],
    };
    // SAFETY: the caller's guarantee.
    let [rho, near, sum_a, sum_a4, count] = unsafe {
        row_sums(l, row, i, &body, |_| {
            unreachable!("the density body never declines an octet")
        })
    };
    KernelSums {
        rho,
        near,
        sum_a,
        count,
        bound_rho: rho,
        bound_a4: sum_a4,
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
        // SAFETY: the caller's guarantee.
        let [xj, yj] = unsafe { l.positions(pos, j) };
        let (dx, dy) = (xj - xs, yj - ys);
        let r2 = dx * dx + dy * dy;
        Some(density_terms(&k, k.inside(l, r2, len), r2, acc))
    }
}

/// Adds the kernel terms `[(1−q)², (1−q)³, 1−q, (1−q)⁴, 1]` of the lanes in `inside` (at
/// squared distance `r2`) to `acc` (`[ρ, ρⁿ, Σa, Σa⁴, count]`): the density bodies' shared
/// arithmetic.
#[inline(always)]
fn density_terms<F: Floats>(k: &PairLanes<F>, inside: F::M, r2: F, acc: [F; 5]) -> [F; 5] {
    let (_, a) = k.distance_weight(inside, r2);
    let a2 = a * a;
    let [rho, near, sum_a, sum_a4, count] = acc;
    [
        rho + a2,
        near + a2 * a,
        sum_a + a,
        sum_a4 + a2 * a2,
        count + F::select(inside, k.one, k.zero),
    ]
}

/// The terms of [`KernelSums`] of a group of particles, one per lane (see
/// [`group_sums`]), as `[ρ, ρⁿ, Σa, Σa⁴, count]`: the same per-pair arithmetic as
/// [`DensityLanes`] ([`density_terms`]). No pair is declined: a coincident neighbour only weighs 1.
struct DensityGroup<'a, F> {
    pos: &'a [Vec2],
    k: PairLanes<F>,
}

impl<L: Lanes> GroupBody<L, 5> for DensityGroup<'_, L::F> {
    type Own = [L::F; 2];

    #[inline(always)]
    unsafe fn own(&self, l: L, i: &[u32]) -> [L::F; 2] {
        // SAFETY: the caller's guarantee.
        unsafe { l.positions(self.pos, i) }
    }

    #[inline(always)]
    unsafe fn pairs(
        &self,
        l: L,
        own: &[L::F; 2],
        j: &[u32],
        valid: <L::F as Floats>::M,
        acc: [L::F; 5],
    ) -> ([L::F; 5], <L::F as Floats>::M) {
        let Self { pos, k } = *self;
        let [xs, ys] = *own;
        // SAFETY: the caller's guarantee.
        let [xj, yj] = unsafe { l.positions(pos, j) };
        let (dx, dy) = (xj - xs, yj - ys);
        let r2 = dx * dx + dy * dy;
        let inside = r2.lt(k.h2) & valid;
        (density_terms(&k, inside, r2, acc), l.first(0))
    }
}

/// `1/max(1, λ/1.5)`, without a branch (the limiter is active in part of the bulk and
/// not in the rest, so a branch on it mispredicts). A NaN `λ` gives 1.
#[inline]
fn limiter(lambda: f32) -> f32 {
    1.0 / (lambda / LIMITER_TARGET).max(1.0)
}

/// Pressure law `[k·ρ₀ + Pₜ, k, k_near, ρ₀]` as each of `n` relaxation iterations
/// applies it, with `share = 1/n`: Clavet's pressures (and the rest tension) divided evenly
/// among the iterations (ours). A displacement of `Δt²·P` in a substep is the impulse of a
/// force `P`, so with the whole law in every iteration the liquid's cohesion, surface
/// tension and droplets grew with the iteration count (a preset of 3 iterations was 1.5×
/// as cohesive as one of 2: a hot blob that rose 0.42 m in 5 s at 6 × 2 rose 0.06 m at
/// 4 × 3). Shared, `k` and `k_near` are forces per substep at any iteration count, and the
/// iterations only make the relaxation converge (the incompressibility pressure, which
/// converges to its constraint, is not shared). For 2 iterations the share is exact, so
/// `k = 300` there is bit for bit the `k = 150` of every iteration before.
#[inline(always)]
pub(crate) fn per_iteration(law: [f32; 4], share: f32) -> [f32; 4] {
    let [base, k, k_near, rho0] = law;
    [base * share, k * share, k_near * share, rho0]
}

/// The share of [`per_iteration`] for `params`' iteration count.
#[inline]
fn iteration_share(params: &FluidParams) -> f32 {
    1.0 / params.relaxation_iterations.max(1) as f32
}

/// `Gᵢ·2h/Δt²·(1 + 1/Nᵢ)`: the limiter's estimate of the largest eigenvalue of one
/// relaxation update around particle `i`, before the `Δt²/2h` factor (see
/// [`relax_jacobi`]).
#[inline]
fn stiffness_bound(p: f32, k: f32, k_near: f32, s: &KernelSums) -> f32 {
    let gain = 2.0 * s.count * p.max(0.0)
        + 4.0 * k_near * s.near * s.sum_a
        + 4.0 * k * s.bound_rho
        + 6.0 * k_near * s.bound_a4;
    gain * (1.0 + 1.0 / s.count.max(1.0))
}

/// How much tension a wall mirrors, in rest tensions `Pₜ` (ours): the Clavet pressure its
/// virtual particles mirror is never below `−WALL_TENSION_FLOOR·Pₜ`.
/// At 1 (only the rest tension) a resting pool 1 m × 0.6 m kept a circulation of
/// 0.1 m/s along its walls for 15 s; at 2 it comes to rest (0.001 m/s), and the tension
/// of a lone droplet (about 4 `Pₜ`) is still halved.
pub const WALL_TENSION_FLOOR: f32 = 2.0;

/// The push of a wall's virtual particles mirroring the Clavet pressure `p` of a particle
/// whose pressure law is `law` (ours): a pressure is mirrored along `w.push`, a tension
/// along [`w.tension_push`](WallSample::tension_push) (so a ceiling mirrors none), and no
/// more tension than [`WALL_TENSION_FLOOR`] rest tensions `Pₜ`. In the rest lattice the
/// mirrored tension is what keeps the particle half a spacing off the wall; the much larger
/// tension of a particle with few neighbours (a droplet, a thin film) is not mirrored
/// whole, or splashed drops stick to the walls.
#[inline(always)]
fn wall_mirror(p: f32, law: [f32; 4], w: &WallSample) -> Vec2 {
    let [base, k, _, rho0] = law;
    let tension = p.max(WALL_TENSION_FLOOR * (k * rho0 - base)).min(0.0);
    p.max(0.0) * w.push + tension * w.tension_push
}

/// How much of the incompressibility pressure a solid's virtual particles mirror (ours).
///
/// Clavet's pressures are mirrored whole (`Pⱼ = Pᵢ` for every virtual particle, as in
/// Akinci et al. 2012), which puts a particle half a spacing from the wall at rest. That
/// push is not the gradient of any energy, and mirroring the stiff incompressibility
/// pressure `P_c` the same way pumps energy into the liquid next to a wall (measured: a
/// resting 1 m pool kept a jitter of 0.1 m/s for as long as it ran). The energy-consistent
/// push of a fixed solid is half the mirror (the solid's virtual particles have no energy
/// of their own), which lets the first layer crowd a tenth of a spacing closer to the wall;
/// at 0.3 of the way from that to the mirror the pool comes to rest (0.005 m/s after 8 s)
/// with its first layer 0.46–0.47 spacings from the wall.
pub const BOUNDARY_STIFF_MIRROR: f32 = 0.3;

/// Particle `i`'s pressures for one relaxation iteration, each already multiplied by the
/// factor that keeps the iteration stable, from its pressure law `[k·ρ₀ + Pₜ, k, k_near,
/// ρ₀]` (see [`pressure_law`](crate::pressure_law)), its kernel sums, `Δt²/(2h)` and the incompressibility
/// stiffness `k_c` ([`RestStiffness::at`]) and `carried = [C, T]`: the pressure carried
/// from the last substep that this iteration applies (`C`, in the first iteration only)
/// and the substep's incompressibility pressure so far (`T`, which is `C` in the first
/// iteration); as `[P, Pⁿ, P_c, T']`, where `P` includes the `P_c` this iteration applies
/// and `T'` is the substep's incompressibility pressure after it:
///
/// - Clavet's pressures `P = k(ρ − ρ₀) − Pₜ`, `Pⁿ = k_near·ρⁿ`, shrunk by
///   `1/max(1, λ/1.5)` where their stiffness bound `λ` (see [`relax_jacobi`]) exceeds 1.5;
/// - plus the incompressibility pressure `P_c = k_c·(ρ − ρ₀)⁺` (ours): a pressure on the
///   density constraint `ρ ≤ ρ₀` as stiff as the stability budget that Clavet's pressures
///   leave in the rest lattice allows (in the manner of position-based fluids, Macklin &
///   Müller 2013, whose constraint it is). Its stiffness is the same for every particle, so
///   it is the gradient of an energy `Σ k_c/2·((ρ − ρ₀)⁺)²` and does not pump energy into
///   the liquid (a per-particle normalised step did: measured, a resting pool kept a
///   jitter); only where that stiffness would be unstable (deep in a column, at a solid)
///   is it shrunk to `(1.5 − λ')/G_c`, with `λ' = min(λ, 1.5)` and `G_c` its own bound.
///   It only pushes over a substep (a liquid below `ρ₀` is left to Clavet's tension; a
///   later iteration may take back part of what an earlier one pushed), it is zero in the
///   rest lattice, and it makes the compression of a deep pool fall with the substep
///   (`∝ g·Δt²/h²`), while Clavet's pressures, below their bound, give the same tension and
///   droplets at any substep.
/// - The substep's incompressibility pressure accumulates over its iterations, from the
///   share [`PRESSURE_CARRY`] of the last substep's that the particle carries: each
///   iteration moves it by `k_c·(ρ − ρ₀)` (down, too, where the liquid has expanded), never
///   below zero, and applies that step; the first also applies the carried pressure. The
///   carried pressure's geometric term (`2N·C`) takes its share of the budget first, the
///   step the rest.
#[inline(always)]
fn scaled_pressures(
    law: [f32; 4],
    s: &KernelSums,
    gain_scale: f32,
    k_c: f32,
    carried: [f32; 2],
) -> [f32; 4] {
    let [base, k, k_near, rho0] = law;
    let [carry, before] = carried;
    let p = k * s.rho - base;
    let pn = k_near * s.near;
    let lambda = stiffness_bound(p, k, k_near, s) * gain_scale;
    let clavet = limiter(lambda);
    let self_term = 1.0 + 1.0 / s.count.max(1.0);
    // The substep's incompressibility pressure after this iteration, never below zero,
    // and the step it takes from `before`.
    let total = (before + k_c * (s.rho - rho0)).max(0.0);
    let step = total - before;
    let budget = (LIMITER_TARGET - lambda * clavet).max(0.0);
    // The carried pressure's own bound (its geometric term, as in `stiffness_bound`)
    // comes first; what it leaves bounds the step (geometric and density terms).
    let held = 2.0 * s.count * carry * self_term * gain_scale;
    let carry_scale = if held > budget { budget / held } else { 1.0 };
    let left = (budget - held).max(0.0);
    let unit = (2.0 * s.count * step.max(0.0) + 4.0 * k_c * s.bound_rho) * self_term * gain_scale;
    let step_scale = if unit > left { left / unit } else { 1.0 };
    let applied = carry * carry_scale + step * step_scale;
    [
        p * clavet + applied,
        pn * clavet,
        applied,
        ((before - carry) + applied).max(0.0),
    ]
}

/// `max(x, c)` per lane with [`f32::max`]'s rule for a NaN `x`: `c`.
#[inline(always)]
fn max_lanes<F: Floats>(x: F, c: F) -> F {
    F::select(x.gt(c), x, c)
}

/// [`scaled_pressures`] of `L::WIDTH` particles at once, one per lane: the same IEEE
/// operations in the same order (and `max` with [`f32::max`]'s rule for NaN), so the same
/// bits. The pressure laws come as lanes `[base, k, k_near, ρ₀]`, the kernel sums as
/// `[ρ, ρⁿ, Σa, count, bound_rho, bound_a4]` (see [`KernelSums`]).
///
/// A particle's pressures are a chain of four dependent divisions (the limiter's two, the
/// incompressibility budget's, and `1/N` before them), and the profile of the density pass
/// put a third of its time there; in lanes the chain is paid once for eight particles.
#[inline(always)]
fn scaled_pressures_lanes<L: Lanes>(
    l: L,
    law: [L::F; 4],
    sums: [L::F; 6],
    carried: [L::F; 2],
    gain_scale: f32,
    k_c: f32,
) -> [L::F; 4] {
    let [base, k, k_near, rho0] = law;
    let [rho, near, sum_a, count, bound_rho, bound_a4] = sums;
    let [carry, before] = carried;
    let c = |x: f32| l.splat(x);
    let (zero, one) = (c(0.0), c(1.0));
    let p = k * rho - base;
    let pn = k_near * near;
    let self_term = one + one / max_lanes(count, one);
    let gain = c(2.0) * count * max_lanes(p, zero)
        + c(4.0) * k_near * near * sum_a
        + c(4.0) * k * bound_rho
        + c(6.0) * k_near * bound_a4;
    let lambda = gain * self_term * c(gain_scale);
    let clavet = one / max_lanes(lambda / c(LIMITER_TARGET), one);
    let k_c = c(k_c);
    let gs = c(gain_scale);
    let total = max_lanes(before + k_c * (rho - rho0), zero);
    let step = total - before;
    let budget = max_lanes(c(LIMITER_TARGET) - lambda * clavet, zero);
    let held = c(2.0) * count * carry * self_term * gs;
    let carry_scale = L::F::select(held.gt(budget), budget / held, one);
    let left = max_lanes(budget - held, zero);
    let unit = (c(2.0) * count * max_lanes(step, zero) + c(4.0) * k_c * bound_rho) * self_term * gs;
    let step_scale = L::F::select(unit.gt(left), left / unit, one);
    let applied = carry * carry_scale + step * step_scale;
    [
        p * clavet + applied,
        pn * clavet,
        applied,
        max_lanes((before - carry) + applied, zero),
    ]
}

/// What the incompressibility pressure's stiffness depends on, from the rest lattice
/// (computed once per parameter set: it costs a few microseconds).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct RestStiffness {
    /// Clavet's stiffness bound `λ` of the rest lattice, per `Δt²`.
    clavet: f32,
    /// The bound of a unit incompressibility stiffness, per `Δt²`.
    unit: f32,
    incompressibility: f32,
}

impl RestStiffness {
    /// For `params`, whose uniform pressure law is `law` and rest spacing `spacing`.
    pub(crate) fn new(params: &FluidParams, law: [f32; 4], spacing: f32) -> Self {
        let h = params.interaction_radius;
        let l = crate::params::lattice_sums(spacing / h);
        let [base, k, k_near, _] = per_iteration(law, iteration_share(params));
        let sums = KernelSums {
            rho: l.density,
            near: l.near_density,
            sum_a: l.sum_a,
            count: l.count,
            bound_rho: l.density,
            bound_a4: l.sum_a4,
        };
        let per_dt2 = 0.5 / h;
        let p = k * sums.rho - base;
        Self {
            clavet: stiffness_bound(p, k, k_near, &sums) * per_dt2,
            unit: 4.0 * sums.rho * (1.0 + 1.0 / sums.count.max(1.0)) * per_dt2,
            incompressibility: params.incompressibility,
        }
    }

    /// The stiffness `k_c` of the incompressibility pressure for substeps of `dt`: the
    /// [`incompressibility`](FluidParams::incompressibility) times the largest the rest
    /// lattice's stability budget allows after Clavet's pressures (see
    /// [`scaled_pressures`]), but at most [`INCOMPRESSIBILITY_GAIN_MAX`]. Unit: m/s² per
    /// unit density.
    pub(crate) fn at(&self, dt: f32) -> f32 {
        let dt2 = dt * dt;
        let used = (self.clavet * dt2).min(LIMITER_TARGET);
        let gain = (LIMITER_TARGET - used).min(INCOMPRESSIBILITY_GAIN_MAX);
        let k_c = self.incompressibility * gain / (self.unit * dt2);
        if k_c.is_finite() {
            k_c.max(0.0)
        } else {
            0.0
        }
    }
}

/// Double density relaxation (Clavet et al. 2005, §4, Algorithm 2), parallel gather
/// (Jacobi) form; see [`Relaxation::Jacobi`](crate::Relaxation::Jacobi).
///
/// Each iteration: (1) every particle's density `ρ = Σ(1−q)²` and near-density
/// `ρⁿ = Σ(1−q)³` at the current positions, and from them its pressures (below); (2)
/// every particle's displacement
/// `Δxᵢ = −Δt²/2 · Σⱼ ((Pᵢ+Pⱼ)(1−q) + (Pⁿᵢ+Pⁿⱼ)(1−q)²)·r̂ᵢⱼ` (eqs. 2–6), clamped to
/// [`MAX_DISPLACEMENT`]`·h/n` (`n` iterations), written to `scratch` and swapped in.
///
/// The pressures are Clavet's `P = k(ρ−ρ₀) − Pₜ` (with the rest tension `Pₜ` of
/// [`pressure_law`](crate::pressure_law), ours: it puts the lattice at `ρ₀` at rest) and `Pⁿ = kₙ·ρⁿ`, each
/// scaled by the stability limiter `1/max(1, λᵢ/1.5)` (ours, not the paper's), with
/// `λᵢ = Gᵢ·(1 + 1/Nᵢ)` and
/// `Gᵢ = Δt²/(2h) · (2Nᵢ·max(Pᵢ, 0) + 4Pⁿᵢ·Σ(1−q) + 4k·ρᵢ + 6kₙ·Σ(1−q)⁴)`: the sum over the
/// `Nᵢ` neighbours of the pair term's derivative with respect to the pair distance, i.e. an
/// estimate of the largest eigenvalue of one update. A Jacobi step is stable below 2; the
/// limiter keeps it at 1.5. With the default stiffnesses it is idle at rest (λ ≈ 0.43 per
/// iteration at the default 4 substeps of 3 iterations, 0.65 at Fast's 2); it shrinks the
/// update where it would overshoot (stiff parameters,
/// large time steps). Plus the incompressibility pressure `P_c`, which takes the rest of
/// the budget. The pair term stays symmetric, so momentum is conserved exactly (unless the
/// displacement clamp engages).
///
/// # Panics
/// If `ctx.neighbors` was built for a different number of particles; in debug builds, if
/// `ctx.h` is not `params.interaction_radius`.
pub fn relax_jacobi(
    ctx: &PairContext<'_>,
    particles: &mut Particles,
    params: &FluidParams,
    scratch: &mut Vec<Vec2>,
    coeffs: &mut PairScratch,
) {
    let (law, k_c) = params_law(params, ctx.dt);
    relax_jacobi_general(
        ctx,
        particles,
        params,
        k_c,
        scratch,
        coeffs,
        None,
        None,
        |_| law,
    );
}

/// [`relax_jacobi`] with solid boundaries: a particle's [`BoundarySample`] adds the virtual
/// particles of the solid near it to its kernel sums, and they push it along the surface
/// normal with its own pressures, `Δxᵢ += Δt²/2·(Pᵢ·push + Pⁿᵢ·near_push)·normal` (the pair
/// term of eq. 6 with the virtual particles' pressures left out: see the comment in the
/// displacement pass on why not the mirror). Like the liquid's own pairs this includes
/// tension, so a thin film clings a
/// little to a solid (wetting). The push of every iteration is summed in
/// [`Boundary::push`], so the caller can give the solid the opposite momentum. In each
/// iteration a sample follows its particle along `normal` (see [`Boundary::follow`]) once
/// the caller has called `follow`.
///
/// # Panics
/// If `boundary` was not [`begun`](Boundary::begin) for this many particles, or
/// `ctx.neighbors` was built for a different number of particles; in debug builds, if
/// `ctx.h` is not `params.interaction_radius`.
pub fn relax_jacobi_with_boundary(
    ctx: &PairContext<'_>,
    particles: &mut Particles,
    params: &FluidParams,
    scratch: &mut Vec<Vec2>,
    coeffs: &mut PairScratch,
    boundary: &mut Boundary,
) {
    assert_eq!(
        boundary.slot.len(),
        particles.len(),
        "Boundary::begin was not called for this many particles"
    );
    let (law, k_c) = params_law(params, ctx.dt);
    relax_jacobi_general(
        ctx,
        particles,
        params,
        k_c,
        scratch,
        coeffs,
        Some(boundary),
        None,
        |_| law,
    );
}

/// The uniform pressure law of `params` (see [`pressure_law`](crate::pressure_law)) and the incompressibility
/// stiffness for substeps of `dt`, computed from scratch (a few microseconds; the world
/// keeps them with its parameters).
fn params_law(params: &FluidParams, dt: f32) -> ([f32; 4], f32) {
    let law = params.uniform_pressure_law(params.rest_tension_ratio());
    let k_c = RestStiffness::new(params, law, params.rest_spacing()).at(dt);
    (law, k_c)
}

/// [`relax_jacobi`] with optional boundary samples (see [`relax_jacobi_with_boundary`]),
/// optional container wall samples (see [`WallSamples`]), and the per-particle
/// `[k·ρ₀ + Pₜ, k, k_near, ρ₀]` from `material` (see
/// [`pressure_law`](crate::pressure_law); several liquids and temperature give each
/// particle its own). Every combination of boundaries compiles to its own loop, so what is
/// absent costs nothing. `k_c` is the incompressibility stiffness
/// ([`RestStiffness::at`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn relax_jacobi_general<M: Fn(usize) -> [f32; 4] + Sync>(
    ctx: &PairContext<'_>,
    particles: &mut Particles,
    params: &FluidParams,
    k_c: f32,
    scratch: &mut Vec<Vec2>,
    coeffs: &mut PairScratch,
    boundary: Option<&mut Boundary>,
    walls: Option<&WallSamples>,
    material: M,
) {
    debug_assert_eq!(
        ctx.h, params.interaction_radius,
        "PairContext::h is not params' h"
    );
    let share = iteration_share(params);
    let material = move |i: usize| per_iteration(material(i), share);
    let job = Jacobi {
        particles,
        neighbors: ctx.neighbors,
        params,
        dt: ctx.dt,
        k_c,
        scratch,
        coeffs,
    };
    let walls = walls.filter(|w| !w.is_empty());
    match (boundary, walls) {
        (None, None) => job.run::<false, false, _>(None, None, material),
        (None, Some(w)) => job.run::<false, true, _>(None, Some(w), material),
        (Some(b), None) => job.run::<true, false, _>(Some(b), None, material),
        (Some(b), Some(w)) => job.run::<true, true, _>(Some(b), Some(w), material),
    }
}

/// The state one Jacobi relaxation works on.
struct Jacobi<'a> {
    particles: &'a mut Particles,
    neighbors: &'a Neighbors,
    params: &'a FluidParams,
    dt: f32,
    /// The incompressibility stiffness ([`RestStiffness::at`]).
    k_c: f32,
    scratch: &'a mut Vec<Vec2>,
    coeffs: &'a mut PairScratch,
}

impl Jacobi<'_> {
    /// The iterations, with (`B = true`) or without boundary terms, with (`W = true`) or
    /// without container wall terms, and with the pressure parameters of particle `i` from
    /// `material(i)`.
    #[inline(always)]
    fn run<const B: bool, const W: bool, M: Fn(usize) -> [f32; 4] + Sync>(
        self,
        boundary: Option<&mut Boundary>,
        walls: Option<&WallSamples>,
        material: M,
    ) {
        let Jacobi {
            particles,
            neighbors,
            params,
            dt,
            k_c,
            scratch,
            coeffs,
        } = self;
        // The samples are read by both passes and the pushes written by the second: the
        // pushes are taken out of the boundary for the iterations and put back after.
        let boundary = boundary.filter(|_| B);
        let (solids, mut pushed) = match boundary {
            Some(b) => {
                let push = std::mem::take(&mut b.push);
                (Some(b), Some(push))
            }
            None => (None, None),
        };
        let samples = Samples::<B, W> {
            solids: solids.as_deref(),
            walls: walls.filter(|_| W),
        };
        let h = params.interaction_radius;
        let (h2, inv_h) = (h * h, 1.0 / h);
        let scale = 0.5 * dt * dt;
        let stiff_k = k_c;
        let n = particles.len();
        // The passes gather without bounds checks (see `Neighbors`).
        assert_eq!(
            neighbors.len(),
            n,
            "relax_jacobi: the neighbour lists were built for a different number of particles"
        );
        scratch.resize(n, Vec2::ZERO);
        coeffs.packed.resize(n, [0.0; 4]);
        coeffs.pressure.resize(n, [0.0; 2]);
        coeffs.share = iteration_share(params);
        for iteration in 0..params.relaxation_iterations {
            let pos = &particles.pos;
            let carried = &particles.carried_pressure;
            exec::for_each_chunk4(
                &mut particles.density,
                &mut particles.near_density,
                &mut coeffs.packed,
                &mut coeffs.pressure,
                |base, density, near, packed, pressure| {
                    exec::dispatch(DensityChunk {
                        pos,
                        neighbors,
                        samples,
                        material: &material,
                        h2,
                        inv_h,
                        gain_scale: scale * inv_h,
                        stiff_k,
                        carried,
                        first: iteration == 0,
                        base,
                        density,
                        near,
                        packed,
                        pressure,
                    })
                },
            );
            let displace = DisplacePass {
                packed: &coeffs.packed,
                material: &material,
                prev: &particles.prev,
                pressure: &coeffs.pressure,
                neighbors,
                samples,
                h2,
                inv_h,
                scale,
                max_dx: MAX_DISPLACEMENT * h / params.relaxation_iterations.max(1) as f32,
            };
            if let Some(push) = pushed.as_deref_mut() {
                exec::map_groups_add(scratch, push, &displace);
            } else {
                exec::map_groups(scratch, &FirstOf(&displace));
            }
            std::mem::swap(&mut particles.pos, scratch);
        }
        if params.relaxation_iterations > 0 {
            let pressure = &coeffs.pressure;
            exec::map_cheap(&mut particles.carried_pressure, |i| pressure[i][1]);
        }
        if let (Some(b), Some(push)) = (solids, pushed) {
            b.push = push;
        }
    }
}

/// The boundary samples of one substep as the passes read them (none unless `B`), and the
/// container wall samples (none unless `W`).
#[derive(Clone, Copy)]
struct Samples<'a, const B: bool, const W: bool> {
    solids: Option<&'a Boundary>,
    walls: Option<&'a WallSamples>,
}

impl<'a, const B: bool, const W: bool> Samples<'a, B, W> {
    /// The boundary and particle `i`'s slot in it, if a solid is near `i`.
    #[inline(always)]
    fn solid_slot(&self, i: usize) -> Option<(&'a Boundary, usize)> {
        let b = self.solids.filter(|_| B)?;
        match b.slot.get(i) {
            Some(&k) if k != u32::MAX => Some((b, k as usize)),
            _ => None,
        }
    }

    /// The container walls, if particle `i` was within their reach.
    #[inline(always)]
    fn walls_near(&self, i: usize) -> Option<&'a WallSamples> {
        self.walls.filter(|w| W && w.is_near(i))
    }

    /// The solids' sample of particle `i` at position `x` (see [`Boundary::follow`]).
    #[inline(always)]
    fn of(&self, i: usize, x: Vec2) -> Option<BoundarySample> {
        self.solid_slot(i).map(|(b, k)| b.at(k, x))
    }

    /// Whether particle `i` may have a solid's or a wall's sample (the passes take their
    /// general path for it).
    #[inline(always)]
    fn near(&self, i: usize) -> bool {
        self.solid_slot(i).is_some() || self.walls_near(i).is_some()
    }

    /// The container walls' sample of particle `i` at position `x`.
    #[inline(always)]
    fn wall(&self, i: usize, x: Vec2) -> Option<WallSample> {
        self.walls_near(i)?.sample(x)
    }
}

/// First pass of a Jacobi iteration over one chunk of particles (from `base`): each
/// particle's density, near-density, pressures and incompressibility pressure, written as
/// `ρ`, `ρⁿ`, `[x, y, P, Pⁿ]` and `[P_c, T]` (the incompressibility pressure this iteration
/// applies and the substep's total so far; see [`scaled_pressures`]). The kernel sums of
/// a group of eight particles are taken one particle per lane, slot by slot
/// ([`group_sums`]), and the eight particles' pressures then in lanes
/// ([`scaled_pressures_lanes`]): bitwise what [`scaled_pressures`] gives each alone.
struct DensityChunk<'a, 'o, M, const B: bool, const W: bool> {
    pos: &'a [Vec2],
    neighbors: &'a Neighbors,
    samples: Samples<'a, B, W>,
    material: &'a M,
    h2: f32,
    inv_h: f32,
    gain_scale: f32,
    /// The incompressibility pressure's stiffness ([`RestStiffness::at`]).
    stiff_k: f32,
    /// Each particle's incompressibility pressure carried from the last substep, read in
    /// the substep's first iteration (`first`); later iterations go on from their last.
    carried: &'a [f32],
    first: bool,
    base: usize,
    density: &'o mut [f32],
    near: &'o mut [f32],
    packed: &'o mut [[f32; 4]],
    pressure: &'o mut [[f32; 2]],
}

/// The pressure laws of the particles `head..head + len` (at most [`GROUP`]) as one array
/// per parameter, lane `k` particle `head + k` (lanes past `len` get the first particle's
/// law: finite, and unused). A liquid of one material fills each array with one value.
#[inline(always)]
fn group_laws<M: Fn(usize) -> [f32; 4]>(
    material: &M,
    head: usize,
    len: usize,
) -> [[f32; GROUP]; 4] {
    let first = material(head);
    let [a, b, c, d] = first;
    let mut law = [[a; GROUP], [b; GROUP], [c; GROUP], [d; GROUP]];
    for k in 1..len {
        let l = material(head + k);
        if l != first {
            for (lane, v) in law.iter_mut().zip(l) {
                lane[k] = v;
            }
        }
    }
    law
}

/// `v` (at most [`GROUP`] values) as a group's lanes, zero past its end; one copy when the
/// group is whole.
#[inline(always)]
fn group_load(v: &[f32]) -> [f32; GROUP] {
    match <&[f32; GROUP]>::try_from(v) {
        Ok(full) => *full,
        Err(_) => {
            let mut out = [0.0; GROUP];
            out[..v.len()].copy_from_slice(v);
            out
        }
    }
}

/// The first `out.len()` lanes of `v` into `out`; one copy when the group is whole.
#[inline(always)]
fn group_store(out: &mut [f32], v: &[f32; GROUP]) {
    match <&mut [f32; GROUP]>::try_from(&mut *out) {
        Ok(full) => *full = *v,
        Err(_) => {
            let n = out.len();
            out.copy_from_slice(&v[..n]);
        }
    }
}

/// [`scaled_pressures_lanes`] of a group of [`GROUP`] particles, the laws and kernel sums
/// given one array per quantity (lane `k` is particle `k`), `L::WIDTH` lanes at a time;
/// as `[P, Pⁿ, P_c, P_c total]` per particle.
#[inline(always)]
fn group_pressures<L: Lanes>(
    lanes: L,
    law: &[[f32; GROUP]; 4],
    sums: &[[f32; GROUP]; 6],
    carried: &[[f32; GROUP]; 2],
    gain_scale: f32,
    k_c: f32,
) -> [[f32; GROUP]; 4] {
    let mut out = [[0.0f32; GROUP]; 4];
    for off in (0..GROUP).step_by(L::WIDTH) {
        // Element by element, not `[T; N]::map`: `map` is compiled without the caller's
        // target features, so it was not inlined into the AVX2 loops and passed the vectors
        // through memory.
        let load = |v: &[f32; GROUP]| lanes.load(&v[off..]);
        let r = scaled_pressures_lanes(
            lanes,
            [load(&law[0]), load(&law[1]), load(&law[2]), load(&law[3])],
            [
                load(&sums[0]),
                load(&sums[1]),
                load(&sums[2]),
                load(&sums[3]),
                load(&sums[4]),
                load(&sums[5]),
            ],
            [load(&carried[0]), load(&carried[1])],
            gain_scale,
            k_c,
        );
        for (o, v) in out.iter_mut().zip(r) {
            v.store(&mut o[off..]);
        }
    }
    out
}

impl<M: Fn(usize) -> [f32; 4] + Sync, const B: bool, const W: bool> exec::ChunkJob
    for DensityChunk<'_, '_, M, B, W>
{
    #[inline(always)]
    fn run<L: Lanes>(self, lanes: L) {
        let Self {
            pos,
            neighbors,
            samples,
            material,
            h2,
            inv_h,
            gain_scale,
            stiff_k,
            carried,
            first,
            base,
            density,
            near,
            packed,
            pressure,
        } = self;
        debug_assert!(GROUP.is_multiple_of(L::WIDTH) && base.is_multiple_of(GROUP));
        let n = density.len();
        let body = DensityGroup {
            pos,
            k: PairLanes::new(lanes, h2, inv_h),
        };
        let mut start = 0;
        while start < n {
            let len = (n - start).min(GROUP);
            let head = base + start;
            // SAFETY: row indices are below `neighbors.len()`, as are the group's
            // particles; `Jacobi::run` checked that `pos` is that long.
            let [rho, rho_near, sum_a, sum_a4, count] = unsafe {
                group_sums(lanes, neighbors.group(head), head, &body, |_, _| {
                    unreachable!("the density body never declines a pair")
                })
            };
            // Lanes past `len` stay zero: their pressures are finite and unused.
            let mut sums = [rho, rho_near, sum_a, count, rho, sum_a4];
            for k in 0..len {
                let i = head + k;
                let solid = samples.of(i, pos[i]);
                let wall = samples.wall(i, pos[i]);
                if solid.is_some() || wall.is_some() {
                    let mut s = KernelSums {
                        rho: sums[0][k],
                        near: sums[1][k],
                        sum_a: sums[2][k],
                        count: sums[3][k],
                        bound_rho: sums[4][k],
                        bound_a4: sums[5][k],
                    };
                    if let Some(b) = solid {
                        s.add_solid(b.rho, b.near, b.sum_a, b.count, b.push, b.near_push);
                    }
                    if let Some(w) = wall {
                        let (push, near_push) = (w.push.length(), w.near_push.length());
                        s.add_solid(w.rho, w.near, w.sum_a, w.count, push, near_push);
                    }
                    let row = [s.rho, s.near, s.sum_a, s.count, s.bound_rho, s.bound_a4];
                    for (lane, v) in sums.iter_mut().zip(row) {
                        lane[k] = v;
                    }
                }
            }
            // The laws, the carried pressures and the results move between the lanes and
            // the particle arrays a whole group at a time where they can, not lane by lane
            // (eight scalar stores that a vector load then reads back). Loops, not
            // `[T; N]::map` (see `group_pressures`).
            let law = group_laws(material, head, len);
            let carry = if first {
                let mut held = group_load(&carried[head..head + len]);
                for p in &mut held {
                    *p *= PRESSURE_CARRY;
                }
                [held, held]
            } else {
                let mut total = [0.0f32; GROUP];
                for (t, [_, b]) in total.iter_mut().zip(&pressure[start..start + len]) {
                    *t = *b;
                }
                [[0.0; GROUP], total]
            };
            let out = group_pressures(lanes, &law, &sums, &carry, gain_scale, stiff_k);
            let range = start..start + len;
            group_store(&mut density[range.clone()], &sums[0]);
            group_store(&mut near[range.clone()], &sums[1]);
            for (k, (packed, pressure)) in packed[range.clone()]
                .iter_mut()
                .zip(&mut pressure[range])
                .enumerate()
            {
                let x = pos[head + k];
                *packed = [x.x, x.y, out[0][k], out[1][k]];
                *pressure = [out[2][k], out[3][k]];
            }
            start += len;
        }
    }
}

/// Second pass of a Jacobi iteration: each particle's new position, and the part of its
/// displacement due to the solid (for the boundary's push).
struct DisplacePass<'a, M, const B: bool, const W: bool> {
    packed: &'a [[f32; 4]],
    /// The pressure laws, for the walls' mirrored tension.
    material: &'a M,
    /// Positions at the start of the substep, for the walls' friction.
    prev: &'a [Vec2],
    /// `[P_c, _]` of each particle (see [`scaled_pressures`]).
    pressure: &'a [[f32; 2]],
    neighbors: &'a Neighbors,
    samples: Samples<'a, B, W>,
    h2: f32,
    inv_h: f32,
    scale: f32,
    max_dx: f32,
}

impl<M: Fn(usize) -> [f32; 4] + Sync, const B: bool, const W: bool> exec::GroupKernel
    for DisplacePass<'_, M, B, W>
{
    type Out = (Vec2, Vec2);

    #[inline(always)]
    fn run<L: Lanes>(&self, lanes: L, head: usize, out: &mut [(Vec2, Vec2)]) {
        let Self {
            packed,
            neighbors,
            h2,
            inv_h,
            ..
        } = *self;
        // A coincident pair, declined by the lanes: its safe direction, in scalar code.
        let pair = |i: usize, j: usize| -> Vec2 {
            let [xix, xiy, p_i, pn_i] = packed[i];
            let [xjx, xjy, p_j, pn_j] = packed[j];
            let d = Vec2::new(xjx, xjy) - Vec2::new(xix, xiy);
            let r2 = d.dot(d);
            if r2 < h2 {
                let (a, rhat) = pair_terms(d, r2, h2, inv_h, i, j);
                let m = pressure_pair(a, p_i + p_j, pn_i + pn_j);
                -m * rhat
            } else {
                Vec2::ZERO
            }
        };
        // The group's particles one per SIMD lane, see `DisplaceGroup`.
        let body = DisplaceGroup {
            packed,
            k: PairLanes::new(lanes, h2, inv_h),
        };
        let mut scalar = [Vec2::ZERO; GROUP];
        // SAFETY: row indices are below `neighbors.len()`, as are the group's particles;
        // `Jacobi::run` checked that `packed` is at least that long.
        let [sx, sy] = unsafe {
            group_sums(lanes, neighbors.group(head), head, &body, |m, j| {
                scalar[m] += pair(head + m, j as usize)
            })
        };
        if out.len() == GROUP && (head..head + GROUP).all(|i| !self.samples.near(i)) {
            // SAFETY: the group's particles are below `neighbors.len()` (as above).
            let moved = unsafe { self.clamped_lanes(lanes, head, &scalar, [&sx, &sy]) };
            for (out, x) in out.iter_mut().zip(moved) {
                *out = (x, Vec2::ZERO);
            }
            return;
        }
        for (m, out) in out.iter_mut().enumerate() {
            let i = head + m;
            let [xix, xiy, p_i, pn_i] = packed[i];
            let xi = Vec2::new(xix, xiy);
            let mut dx = scalar[m];
            dx += Vec2::new(sx[m], sy[m]);
            *out = displaced(self, i, xi, [p_i, pn_i], dx);
        }
    }
}

impl<M: Fn(usize) -> [f32; 4] + Sync, const B: bool, const W: bool> DisplacePass<'_, M, B, W> {
    /// The new positions of a whole group with no wall or solid near (the common case of
    /// [`displaced`]) in lanes: `xᵢ + (scale·dx).clamp_length_max(max_dx)` with `dx` the
    /// declined pairs' `scalar` sum plus the lanes' `[sx, sy]`, in the same IEEE
    /// operations as glam's `clamp_length_max`, so bitwise what `displaced` gives.
    ///
    /// # Safety
    /// `head + GROUP` must be at most `packed.len()`.
    #[inline(always)]
    unsafe fn clamped_lanes<L: Lanes>(
        &self,
        l: L,
        head: usize,
        scalar: &[Vec2; GROUP],
        [sx, sy]: [&[f32; GROUP]; 2],
    ) -> [Vec2; GROUP] {
        let (mut own, mut ax, mut ay) = ([0u32; GROUP], [0.0f32; GROUP], [0.0f32; GROUP]);
        for m in 0..GROUP {
            own[m] = (head + m) as u32;
            (ax[m], ay[m]) = (scalar[m].x, scalar[m].y);
        }
        let (scale, max) = (l.splat(self.scale), l.splat(self.max_dx));
        let (mut nx, mut ny) = ([0.0f32; GROUP], [0.0f32; GROUP]);
        for off in (0..GROUP).step_by(L::WIDTH) {
            // SAFETY: the caller's guarantee.
            let [xs, ys, _, _] = unsafe { l.packed(self.packed, &own[off..]) };
            let tx = scale * (l.load(&ax[off..]) + l.load(&sx[off..]));
            let ty = scale * (l.load(&ay[off..]) + l.load(&sy[off..]));
            let length_sq = tx * tx + ty * ty;
            // `>` is false for NaN: such a lane keeps its (NaN) step, as in glam.
            let long = length_sq.gt(max * max);
            let (cx, cy) = if L::F::any(long) {
                let r = length_sq.sqrt();
                (
                    L::F::select(long, max * (tx / r), tx),
                    L::F::select(long, max * (ty / r), ty),
                )
            } else {
                (tx, ty)
            };
            (xs + cx).store(&mut nx[off..]);
            (ys + cy).store(&mut ny[off..]);
        }
        let mut moved = [Vec2::ZERO; GROUP];
        for m in 0..GROUP {
            moved[m] = Vec2::new(nx[m], ny[m]);
        }
        moved
    }
}

/// Particle `i`'s new position from its pair sum `dx` (at `xi`, with pressures `[P, Pⁿ]`),
/// with the walls' and solids' terms and the displacement clamp; and the part of the
/// displacement due to a solid.
#[inline(always)]
fn displaced<M: Fn(usize) -> [f32; 4] + Sync, const B: bool, const W: bool>(
    pass: &DisplacePass<'_, M, B, W>,
    i: usize,
    xi: Vec2,
    [p_i, pn_i]: [f32; 2],
    mut dx: Vec2,
) -> (Vec2, Vec2) {
    let DisplacePass {
        material,
        prev,
        pressure,
        samples,
        scale,
        max_dx,
        ..
    } = *pass;
    if let Some(w) = samples.wall(i, xi) {
        // The walls' virtual particles, with the mirrored pressure (`Pⱼ = Pᵢ`) but only
        // part of the incompressibility pressure (see `BOUNDARY_STIFF_MIRROR`).
        let [p_c, _] = pressure[i];
        let wall = 2.0 * wall_mirror(p_i - p_c, material(i), &w)
            + ((1.0 + BOUNDARY_STIFF_MIRROR) * p_c) * w.push
            + 2.0 * pn_i * w.near_push;
        dx += wall;
        if let Some(walls) = samples.walls {
            let along = w.push + w.near_push;
            dx += walls.friction(scale * wall, along, xi - prev[i]) / scale;
        }
    }
    if let Some(b) = samples.of(i, xi) {
        // The virtual particles of a body push with the particle's own pressures
        // once, not mirrored: the energy-consistent push of a solid whose virtual
        // particles have no energy of their own. The mirror (as for the container's
        // walls) is not the gradient of an energy, and a moving body turns that into
        // motion: a floating box at rest buzzed at 0.8 m/s with it, 0.1 m/s without.
        // The particle then rests about a third of a spacing off the body, not half.
        let wall = (p_i * b.push + pn_i * b.near_push) * b.normal;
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

/// The pair terms of [`DisplacePass`] of a group of particles, one per lane (see
/// [`group_sums`]), as `[Σ −m·r̂ₓ, Σ −m·r̂ᵧ]`: each particle's and neighbour's position and
/// pressures are one 16-byte load, transposed into lanes. Lanes outside `h` (and the
/// padding) get `r = h`, so nothing divides by zero, and add exact zeros. A coincident pair
/// is declined, for its safe direction.
struct DisplaceGroup<'a, F> {
    packed: &'a [[f32; 4]],
    k: PairLanes<F>,
}

impl<L: Lanes> GroupBody<L, 2> for DisplaceGroup<'_, L::F> {
    /// Position and (scaled) pressure and near-pressure.
    type Own = [L::F; 4];

    #[inline(always)]
    unsafe fn own(&self, l: L, i: &[u32]) -> [L::F; 4] {
        // SAFETY: the caller's guarantee.
        unsafe { l.packed(self.packed, i) }
    }

    #[inline(always)]
    unsafe fn pairs(
        &self,
        l: L,
        own: &[L::F; 4],
        j: &[u32],
        valid: <L::F as Floats>::M,
        acc: [L::F; 2],
    ) -> ([L::F; 2], <L::F as Floats>::M) {
        let Self { packed, k } = *self;
        let [xs, ys, pis, pnis] = *own;
        // SAFETY: the caller's guarantee.
        let [xj, yj, p_j, pn_j] = unsafe { l.packed(packed, j) };
        let (ddx, ddy) = (xj - xs, yj - ys);
        let r2 = ddx * ddx + ddy * ddy;
        let mut inside = r2.lt(k.h2) & valid;
        let declined = r2.le(k.coincident) & inside;
        if L::F::any(declined) {
            inside = inside & r2.gt(k.coincident);
        }
        let (r, a) = k.distance_weight(inside, r2);
        let m = pressure_pair(a, pis + p_j, pnis + pn_j);
        let inv_r = k.one / r;
        let [sx, sy] = acc;
        ([sx - m * (ddx * inv_r), sy - m * (ddy * inv_r)], declined)
    }
}

/// A kernel's first output only.
struct FirstOf<'a, K>(&'a K);

impl<A: Send + Copy + Default, P: Copy + Default, K: exec::GroupKernel<Out = (A, P)>>
    exec::GroupKernel for FirstOf<'_, K>
{
    type Out = A;

    #[inline(always)]
    fn run<L: Lanes>(&self, lanes: L, head: usize, out: &mut [A]) {
        let mut both = [(A::default(), P::default()); GROUP];
        let both = &mut both[..out.len()];
        self.0.run(lanes, head, both);
        for (o, &(a, _)) in out.iter_mut().zip(both.iter()) {
            *o = a;
        }
    }
}

/// Double density relaxation exactly as the paper's Algorithm 2: a sequential, in-place
/// sweep (Gauss–Seidel) over the particles in index order, each pushing its neighbours by
/// `D/2` and itself by `−D/2` with `D = Δt²(P(1−q) + Pⁿ(1−q)²)·r̂ᵢⱼ` (eq. 6), `|D|` clamped
/// to [`MAX_DISPLACEMENT`]`·h/n` (`n` iterations), and scaled by the same stability limiter as
/// [`relax_jacobi`] (from particle `i`'s own kernel sums). Single-threaded by nature; see
/// [`Relaxation::GaussSeidel`](crate::Relaxation::GaussSeidel).
///
/// # Panics
/// If `ctx.neighbors` was built for a different number of particles; in debug builds, if
/// `ctx.h` is not `params.interaction_radius`.
pub fn relax_gauss_seidel(ctx: &PairContext<'_>, particles: &mut Particles, params: &FluidParams) {
    let (law, k_c) = params_law(params, ctx.dt);
    relax_gauss_seidel_general(ctx, particles, params, k_c, None, |_| law);
}

/// [`relax_gauss_seidel`] with optional container wall samples (see [`WallSamples`]:
/// the virtual particles push particle `i` by `Δt²/Lᵢ·(Pᵢ·push + Pⁿᵢ·near_push)`, both
/// halves of the mirrored pair term, since the wall does not take its turn in the sweep) and
/// per-particle `[k·ρ₀ + Pₜ, k, k_near, ρ₀]` from `material`.
pub(crate) fn relax_gauss_seidel_general<M: Fn(usize) -> [f32; 4]>(
    ctx: &PairContext<'_>,
    particles: &mut Particles,
    params: &FluidParams,
    k_c: f32,
    walls: Option<&WallSamples>,
    material: M,
) {
    debug_assert_eq!(
        ctx.h, params.interaction_radius,
        "PairContext::h is not params' h"
    );
    let PairContext { neighbors, dt, .. } = *ctx;
    let share = iteration_share(params);
    let material = move |i: usize| per_iteration(material(i), share);
    let h = params.interaction_radius;
    let (h2, inv_h) = (h * h, 1.0 / h);
    let dt2 = dt * dt;
    let gain_scale = 0.5 * dt2 * inv_h;
    let max_d = MAX_DISPLACEMENT * h / params.relaxation_iterations.max(1) as f32;
    let stiff_k = k_c;
    let pos = &mut particles.pos;
    // `kernel_sums` gathers without bounds checks (see `Neighbors`).
    assert_eq!(
        neighbors.len(),
        pos.len(),
        "relax_gauss_seidel: the neighbour lists were built for a different number of particles"
    );
    // The row being swept, copied out of the lists' strided storage.
    let mut row = Vec::new();
    for iteration in 0..params.relaxation_iterations {
        for i in 0..pos.len() {
            row.clear();
            row.extend(neighbors.of(i));
            // SAFETY: row indices are below `neighbors.len()`, as is `i`, and `pos` is that
            // long (checked above).
            let mut sums = unsafe { kernel_sums(Portable, pos, &row, i, h2, inv_h) };
            let wall = walls
                .filter(|w| w.is_near(i))
                .and_then(|w| w.sample(pos[i]));
            if let Some(w) = &wall {
                let (push, near_push) = (w.push.length(), w.near_push.length());
                sums.add_solid(w.rho, w.near, w.sum_a, w.count, push, near_push);
            }
            let (rho, near) = (sums.rho, sums.near);
            particles.density[i] = rho;
            particles.near_density[i] = near;
            let carried = &mut particles.carried_pressure[i];
            let held = if iteration == 0 {
                *carried * PRESSURE_CARRY
            } else {
                0.0
            };
            let before = if iteration == 0 { held } else { *carried };
            let [p, pn, pc, total] =
                scaled_pressures(material(i), &sums, gain_scale, stiff_k, [held, before]);
            *carried = total;
            let xi = pos[i];
            let mut dx = Vec2::ZERO;
            for &j in neighbors.of(i) {
                let j = j as usize;
                let d = pos[j] - xi;
                let r2 = d.dot(d);
                if r2 < h2 {
                    let (a, rhat) = pair_terms(d, r2, h2, inv_h, i, j);
                    let disp = (dt2 * a * (p + pn * a) * rhat).clamp_length_max(max_d);
                    pos[j] += 0.5 * disp;
                    dx -= 0.5 * disp;
                }
            }
            if let Some(w) = &wall {
                let mirrored = wall_mirror(p - pc, material(i), w)
                    + (0.5 * (1.0 + BOUNDARY_STIFF_MIRROR) * pc) * w.push;
                let push = dt2 * (mirrored + pn * w.near_push);
                let along = w.push + w.near_push;
                let slide = xi + dx - particles.prev[i];
                let friction = walls.map_or(Vec2::ZERO, |s| s.friction(push, along, slide));
                dx += (push + friction).clamp_length_max(max_d);
            }
            pos[i] += dx;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gain the incompressibility pressure takes at a preset's counts (at the reference
    /// radius), before the bound.
    fn unbounded_gain(substeps: u32, iterations: u32) -> f32 {
        let p = FluidParams {
            substeps,
            relaxation_iterations: iterations,
            ..FluidParams::default()
        };
        let law = p.uniform_pressure_law(p.rest_tension_ratio());
        let r = RestStiffness::new(&p, law, p.rest_spacing());
        let dt = 1.0 / 60.0 / substeps as f32;
        LIMITER_TARGET - (r.clavet * dt * dt).min(LIMITER_TARGET)
    }

    /// The figures of [`INCOMPRESSIBILITY_GAIN_MAX`]'s docs: the bound leaves Fast and
    /// Balanced as they were and bounds Accurate and more substeps.
    #[test]
    fn the_incompressibility_gain_is_bounded_above_the_presets_of_4_substeps() {
        let gains = [(4, 2), (4, 3), (6, 3), (8, 3)].map(|(s, n)| unbounded_gain(s, n));
        let expect = [0.85, 1.07, 1.31, 1.39];
        for (g, e) in gains.iter().zip(expect) {
            assert!(
                (g - e).abs() < 0.01,
                "gains {gains:?}, documented {expect:?}"
            );
        }
        assert!(gains[1] < INCOMPRESSIBILITY_GAIN_MAX && gains[2] > INCOMPRESSIBILITY_GAIN_MAX);
        let p = FluidParams {
            substeps: 8,
            ..FluidParams::default()
        };
        let law = p.uniform_pressure_law(p.rest_tension_ratio());
        let r = RestStiffness::new(&p, law, p.rest_spacing());
        let dt = 1.0 / 480.0;
        let k_c = r.at(dt);
        assert!((k_c * r.unit * dt * dt - INCOMPRESSIBILITY_GAIN_MAX).abs() < 1e-4);
    }

    /// Awkward and ordinary kernel sums and laws: every lane of the lanes pressures has the
    /// bits of the scalar [`scaled_pressures`] of its particle, on every build this CPU
    /// runs (the portable one, and AVX2 where present).
    #[test]
    fn pressures_in_lanes_are_the_scalar_ones_bit_for_bit() {
        let mut rng = crate::test_rng(0x9e37_79b9);
        let mut next = move || (rng() % 10_000) as f32 / 10_000.0;
        let special = [0.0f32, -0.0, 1.0, f32::NAN, f32::INFINITY, 1e-30, 1e6];
        let mut cases: Vec<([f32; 4], KernelSums, [f32; 2])> = Vec::new();
        for c in 0..400 {
            let pick = |r: f32, scale: f32| {
                if c % 7 == 0 {
                    special[(r * 7.0) as usize % 7]
                } else {
                    r * scale
                }
            };
            let law = [
                pick(next(), 4000.0),
                300.0 * next(),
                540.0 * next(),
                10.0 + next(),
            ];
            let sums = KernelSums {
                rho: pick(next(), 20.0),
                near: pick(next(), 10.0),
                sum_a: 8.0 * next(),
                count: (30.0 * next()).floor(),
                bound_rho: pick(next(), 20.0),
                bound_a4: 3.0 * next(),
            };
            // The first iteration (carried pressure and total alike), a later one (none
            // carried), and none at all.
            let before = pick(next(), 2.0e5);
            let carried = match c % 3 {
                0 => [before, before],
                1 => [0.0, before],
                _ => [0.0, 0.0],
            };
            cases.push((law, sums, carried));
        }
        let (gain_scale, k_c) = (0.5 * (1.0f32 / 240.0).powi(2) / 0.1, 2.0e4);
        type GroupFn<'a> = dyn Fn(&[[f32; GROUP]; 4], &[[f32; GROUP]; 6], &[[f32; GROUP]; 2]) -> [[f32; GROUP]; 4]
            + 'a;
        let check = |l: &GroupFn<'_>| {
            for group in cases.chunks(GROUP) {
                let mut law = [[0.0f32; GROUP]; 4];
                let mut sums = [[0.0f32; GROUP]; 6];
                let mut carried = [[0.0f32; GROUP]; 2];
                for (k, (m, s, c)) in group.iter().enumerate() {
                    for f in 0..4 {
                        law[f][k] = m[f];
                    }
                    let row = [s.rho, s.near, s.sum_a, s.count, s.bound_rho, s.bound_a4];
                    for f in 0..6 {
                        sums[f][k] = row[f];
                    }
                    for f in 0..2 {
                        carried[f][k] = c[f];
                    }
                }
                let out = l(&law, &sums, &carried);
                for (k, (m, s, c)) in group.iter().enumerate() {
                    let want = scaled_pressures(*m, s, gain_scale, k_c, *c);
                    for f in 0..4 {
                        assert_eq!(
                            out[f][k].to_bits(),
                            want[f].to_bits(),
                            "law {m:?}, carried {c:?}, output {f}"
                        );
                    }
                }
            }
        };
        check(&|law, sums, c| group_pressures(Portable, law, sums, c, gain_scale, k_c));
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 checked just above.
            let avx = unsafe { crate::lanes::Avx2::new_unchecked() };
            check(&|law, sums, c| group_pressures(avx, law, sums, c, gain_scale, k_c));
        }
    }

    /// The displacement pass's clamp in lanes ([`DisplacePass::clamped_lanes`]) gives each
    /// particle bitwise what the scalar [`displaced`] gives it, on both builds: steps below,
    /// at and above the clamp, zero sums of either sign, declined pairs' sums, NaN and ∞.
    #[test]
    fn the_clamp_in_lanes_is_the_scalar_one_bit_for_bit() {
        let mut rng = crate::test_rng(0x2545_f491);
        let mut next = move || (rng() % 20_001) as f32 / 10_000.0 - 1.0;
        let special = [
            0.0f32,
            -0.0,
            f32::NAN,
            f32::INFINITY,
            -f32::INFINITY,
            1e-30,
            3e3,
        ];
        let n = 64 * GROUP;
        // Positions near zero in every other group, so that the step's last bits show
        // in the sum.
        let packed: Vec<[f32; 4]> = (0..n)
            .map(|i| {
                let at = if (i / GROUP).is_multiple_of(2) {
                    1.0
                } else {
                    1e-4
                };
                [at * next(), at * next(), 100.0 * next(), 100.0 * next()]
            })
            .collect();
        let (prev, pressure) = (vec![Vec2::ZERO; n], vec![[0.0f32; 2]; n]);
        let neighbors = Neighbors::new();
        let (scale, h) = (0.5 * (1.0f32 / 240.0).powi(2), 0.1);
        let pass = DisplacePass::<_, false, false> {
            packed: &packed,
            material: &|_| [0.0f32; 4],
            prev: &prev,
            pressure: &pressure,
            neighbors: &neighbors,
            samples: Samples {
                solids: None,
                walls: None,
            },
            h2: h * h,
            inv_h: 1.0 / h,
            scale,
            max_dx: MAX_DISPLACEMENT * h / 3.0,
        };
        // Sums around the clamp's length (`max_dx / scale` is about 5e2).
        let sum = |k: usize, r: f32| match k % 5 {
            0 => special[(k / 5) % special.len()],
            1 => 5e2 * r,
            2 => 2e3 * r,
            _ => 50.0 * r,
        };
        let mut clamped = 0;
        for head in (0..n).step_by(GROUP) {
            let mut scalar = [Vec2::ZERO; GROUP];
            let (mut sx, mut sy) = ([0.0f32; GROUP], [0.0f32; GROUP]);
            for m in 0..GROUP {
                let k = head + m;
                (sx[m], sy[m]) = (sum(k, next()), sum(k + 2, next()));
                if k % 3 == 0 {
                    scalar[m] = Vec2::new(sum(k + 1, next()), 10.0 * next());
                }
            }
            let want: Vec<Vec2> = (0..GROUP)
                .map(|m| {
                    let [x, y, p, pn] = packed[head + m];
                    let dx = scalar[m] + Vec2::new(sx[m], sy[m]);
                    clamped += ((scale * dx).length_squared() > pass.max_dx.powi(2)) as usize;
                    displaced(&pass, head + m, Vec2::new(x, y), [p, pn], dx).0
                })
                .collect();
            let bits = |v: &[Vec2]| -> Vec<[u32; 2]> {
                v.iter().map(|p| [p.x.to_bits(), p.y.to_bits()]).collect()
            };
            // SAFETY: `head + GROUP` is at most `packed.len()`.
            let portable = unsafe { pass.clamped_lanes(Portable, head, &scalar, [&sx, &sy]) };
            assert_eq!(bits(&portable), bits(&want), "portable, group at {head}");
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 checked just above; the bound as for the portable build.
                let avx = unsafe { crate::lanes::Avx2::new_unchecked() };
                let got = unsafe { pass.clamped_lanes(avx, head, &scalar, [&sx, &sy]) };
                assert_eq!(bits(&got), bits(&want), "AVX2, group at {head}");
            }
        }
        assert!(
            clamped > n / 4,
            "the steps should often exceed the clamp ({clamped} of {n})"
        );
    }
}
