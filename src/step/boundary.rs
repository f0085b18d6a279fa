//! Boundary density: what a solid surface near a particle adds to its relaxation. The
//! virtual lattice's [`BoundaryTable`] serves the container walls ([`WallSamples`], here)
//! and the bodies of an [`Obstacles`] hook ([`Boundary`], which lives beside the hook).
//!
//! [`Obstacles`]: crate::Obstacles
//! [`Boundary`]: crate::step::Boundary

use glam::Vec2;

use crate::container::Container;
use crate::exec;
use crate::obstacles::BoundarySample;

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
    pub(crate) rows: Vec<BoundarySample>,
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
    /// `Σ_walls share·push·normal`: the push per unit of mirrored *tension*, each wall's
    /// part weighted by its [`tension_share`](WallSamples::tension_share) (a side wall
    /// whole, a ceiling none), so that in a corner under a ceiling only the side wall
    /// mirrors the liquid's tension.
    pub tension_push: Vec2,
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
    /// Whether ceilings mirror the liquid's tension like floors (see
    /// [`tension_share`](Self::tension_share)).
    wet_ceilings: bool,
    /// Each plane's [`tension_share`](Self::tension_share), taken when the planes or the
    /// wetness change rather than for every particle in every iteration.
    shares: Vec<f32>,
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
        self.flag.resize(positions.len(), false);
        self.planes.clear();
        if container.planes().is_empty() || !container.boundary_density() {
            // No walls: clear the last build's flags (with walls, every flag is set below).
            for &i in &self.near {
                if let Some(f) = self.flag.get_mut(i as usize) {
                    *f = false;
                }
            }
            self.near.clear();
            return;
        }
        self.near.clear();
        self.planes.extend_from_slice(container.planes());
        self.h = h;
        self.friction = container.friction();
        self.up = -gravity.normalize_or_zero();
        self.refresh_shares();
        if !self.table.is_for(h, spacing) {
            self.table = BoundaryTable::new(h, spacing);
        }
        let (planes, limit) = (&self.planes, h + reach);
        // Every flag, in parallel (`<` is false for NaN: a non-finite position is never
        // near), then the near ones' indices in order.
        exec::map_cheap(&mut self.flag, |i| {
            planes.iter().any(|w| w.distance(positions[i]) < limit)
        });
        let flags = self.flag.iter().enumerate();
        self.near
            .extend(flags.filter(|&(_, &near)| near).map(|(i, _)| i as u32));
    }

    /// Makes ceilings and overhangs mirror the liquid's tension like floors and side walls
    /// (`true`), or not (`false`, the default): the world turns it on with the
    /// [`Stickiness`](crate::effects::Stickiness) effect, whose pull holds a film under a
    /// ceiling only together with that tension (measured: a film of 28 particles under a
    /// ceiling kept 0 after 1 s without it, 19 with it).
    pub fn set_wet_ceilings(&mut self, wet: bool) {
        if wet != self.wet_ceilings {
            self.wet_ceilings = wet;
            self.refresh_shares();
        }
    }

    /// Each plane's tension share, for [`sample`](Self::sample).
    fn refresh_shares(&mut self) {
        let mut shares = std::mem::take(&mut self.shares);
        shares.clear();
        shares.extend(self.planes.iter().map(|w| self.tension_share(w.normal)));
        self.shares = shares;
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
        for (wall, &share) in self.planes.iter().zip(&self.shares) {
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
                sample.tension_push += (share * t.push) * wall.normal;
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
        let load = push.dot(self.up);
        if self.friction <= 0.0 || push.dot(along) <= 0.0 || load <= 0.0 {
            return Vec2::ZERO;
        }
        // A push so small that its length underflows (a decaying pressure) has no
        // direction: no friction rather than a NaN.
        let Some(n) = push.try_normalize() else {
            return Vec2::ZERO;
        };
        let tangential = slide - slide.dot(n) * n;
        -tangential.clamp_length_max(self.friction * load)
    }

    /// How much of the liquid's tension a wall whose virtual particles push along `push`
    /// mirrors (see [`WallSample::tension_push`]): `1 + n·up` clamped to `[0, 1]`, with `n`
    /// the push's direction (ours). Floors and side walls mirror the
    /// whole floor (the rest lattice's spacing at the wall, and a resting pool's calm, need
    /// it); a ceiling mirrors none, an overhang of 30° below the horizontal half. A ceiling
    /// that mirrored the tension held a lone particle, or a splashed drop of 16, against
    /// itself indefinitely (measured at Fast and Balanced: 2 s after release their highest
    /// particle was still within 1.4 cm of a 1 m ceiling); taken for the two walls of a
    /// corner together, it still held three particles in the top corner of a dam-break
    /// tank, so each wall takes its own. 1 without gravity, for a push
    /// without a direction, and on every wall while the ceilings are wet
    /// ([`set_wet_ceilings`](Self::set_wet_ceilings)).
    #[inline]
    pub fn tension_share(&self, push: Vec2) -> f32 {
        match push.try_normalize() {
            Some(_) if self.wet_ceilings => 1.0,
            Some(n) => (1.0 + n.dot(self.up)).clamp(0.0, 1.0),
            None => 1.0,
        }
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
            + self.shares.capacity() * 4
            + self.table.rows.capacity() * std::mem::size_of::<BoundarySample>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression (warm-started pressure): a push whose components are tiny but positive
    /// (a decayed pressure, about 1e-24 m) has a length that underflows to zero; the
    /// friction took its direction as `push / 0` and a resting particle became NaN.
    #[test]
    fn a_push_too_small_to_have_a_length_gives_no_nan() {
        let walls = WallSamples {
            friction: 0.5,
            up: Vec2::Y,
            ..WallSamples::default()
        };
        let push = Vec2::new(1e-25, 1e-24);
        assert_eq!(push.length(), 0.0, "the case needs an underflowing length");
        let f = walls.friction(push, Vec2::Y, Vec2::new(0.01, 0.0));
        assert!(f.is_finite(), "{f}");
        // An ordinary push still takes the tangential slide away, up to μ times the load.
        let f = walls.friction(Vec2::new(0.0, 0.02), Vec2::Y, Vec2::new(0.004, 0.001));
        assert!((f - Vec2::new(-0.004, 0.0)).length() < 1e-7, "{f}");
    }
}
