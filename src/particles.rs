//! The particle state as a struct of arrays: one `Vec` per field, all the same length.

use std::ops::Range;

use glam::Vec2;

use crate::effects::SpringSet;
use crate::error::{check_range, check_state_vec, Error};
use crate::exec;
use crate::handles::{Handles, ParticleHandle};

/// Most particles one [`Particles`] holds. Neighbour indices are `u32` and a real-time 2D
/// liquid of more than 16 million particles is far past any frame budget, so requests
/// beyond this are refused with [`Error::TooManyParticles`] instead of risking an abort.
pub const MAX_PARTICLES: usize = 1 << 24;

/// Largest accepted position or velocity component (m, m/s). Beyond it the step's
/// products (`β·u²` in the viscosity, `x + Δt·v`) could overflow f32; spawns refuse such
/// values and [`step`](crate::FluidWorld::step) reports them as
/// [`Error::StateOutOfRange`].
pub const MAX_STATE_MAGNITUDE: f32 = 1e12;

fn check_spacing(spacing: f32) -> Result<(), Error> {
    check_range(
        "spacing",
        spacing,
        0.0,
        false,
        f32::MAX,
        "a finite spacing > 0",
    )
}

/// Particle state, struct-of-arrays over glam [`Vec2`] (f32).
///
/// Indices are positions in these arrays. They stay valid until the next removal or the
/// next reorder by cell (at the first neighbour-list rebuild after
/// [`reorder_interval`](crate::FluidParams::reorder_interval) substeps), which permutes all
/// arrays together; keep indices only within a frame.
///
/// Every removal returns how many particles it removed. Besides these calls, only a step
/// removes particles: those that outlive their [`Template::lifetime`] and those that enter
/// a [`Drain`](crate::effects::Drain), counted in [`StepStats`](crate::StepStats).
///
/// Positions are f32. Far from the origin their resolution gets coarser than a substep's
/// motion (at `1e6·h` it is about `0.08·h`), and since velocities are derived from
/// positions the liquid then slows down and freezes. Everything stays finite and
/// correct otherwise; keep the liquid within about `1e4·h` of the origin (a floating origin
/// that the game shifts) for full fidelity.
#[derive(Debug, Clone, Default)]
pub struct Particles {
    pub(crate) pos: Vec<Vec2>,
    pub(crate) prev: Vec<Vec2>,
    pub(crate) vel: Vec<Vec2>,
    pub(crate) density: Vec<f32>,
    pub(crate) near_density: Vec<f32>,
    /// The incompressibility pressure each particle carried out of the last substep's
    /// relaxation, its warm start in the next (see
    /// [`FluidParams::incompressibility`](crate::FluidParams::incompressibility)).
    /// Unit: m/s². Zero for a new particle.
    pub(crate) carried_pressure: Vec<f32>,
    /// Optional columns, allocated on first use (see [`Template`]).
    pub(crate) kind: Option<Vec<u8>>,
    pub(crate) temperature: Option<Vec<f32>>,
    pub(crate) color: Option<Vec<[u8; 4]>>,
    pub(crate) life: Option<Vec<[f32; 2]>>,
    pub(crate) tag: Option<Vec<u32>>,
    /// A `u64` of user data per particle (allocated on first use).
    pub(crate) user: Option<Vec<u64>>,
    /// Stable handles (allocated by the first [`handle`](Self::handle) call).
    pub(crate) handles: Option<Handles>,
    /// Elastic/plastic springs between particles (effect `springs`).
    pub(crate) springs: Option<SpringSet>,
    /// Attribute values new particles get.
    pub template: Template,
}

/// The attribute values new particles get from every spawn. Setting a field to something
/// other than its default allocates that attribute's column at the next spawn (existing
/// particles get the default); until then the attribute costs nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Template {
    /// Liquid kind (index into [`Effects::liquids`](crate::effects::Effects::liquids)).
    /// Default `0`.
    pub kind: u8,
    /// Temperature. Unit: K. Default `293.0`.
    pub temperature: f32,
    /// Colour, RGBA8 (for the renderer's `prepare_colored`). Default opaque white.
    pub color: [u8; 4],
    /// Lifetime: a particle older than this is removed at the end of a step (counted in
    /// [`StepStats::expired`](crate::StepStats::expired)). Unit: s. Default `∞`.
    #[cfg_attr(feature = "serde", serde(with = "crate::world::snapshot::or_infinity"))]
    pub lifetime: f32,
    /// A user tag. Default `0`.
    pub tag: u32,
}

impl Default for Template {
    fn default() -> Self {
        Self {
            kind: 0,
            temperature: DEFAULT_TEMPERATURE,
            color: [255; 4],
            lifetime: f32::INFINITY,
            tag: 0,
        }
    }
}

impl Template {
    /// Checks the values.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a lifetime that is not > 0 (∞ allowed) or a
    /// temperature that is not finite.
    pub fn validate(&self) -> Result<(), Error> {
        if self.lifetime.is_nan() || self.lifetime <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "template.lifetime",
                value: self.lifetime as f64,
                expected: "a lifetime > 0 seconds, or f32::INFINITY for none",
            });
        }
        check_range(
            "template.temperature",
            self.temperature,
            -MAX_TEMPERATURE_MAGNITUDE,
            true,
            MAX_TEMPERATURE_MAGNITUDE,
            "a finite temperature within ±1e9 K",
        )
    }
}

/// Largest temperature magnitude a particle may carry, in K: the limit of
/// [`Template::temperature`] and of what [`Particles::check_state`] lets a step start
/// with. Far beyond any liquid, and small enough that the differences and sums of the heat
/// diffusion stay finite in f32.
pub const MAX_TEMPERATURE_MAGNITUDE: f32 = 1e9;

/// Default particle temperature. Unit: K.
pub const DEFAULT_TEMPERATURE: f32 = 293.0;

/// Appends `n` copies of `value` to an enabled column.
fn extend_column<T: Copy>(column: &mut Option<Vec<T>>, n: usize, value: T) {
    if let Some(c) = column {
        c.extend(std::iter::repeat_n(value, n));
    }
}

/// Allocates a column filled with `fill` if absent; returns it.
fn enable_column<T: Copy>(column: &mut Option<Vec<T>>, len: usize, fill: T) -> &mut Vec<T> {
    column.get_or_insert_with(|| vec![fill; len])
}

impl Particles {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Positions. Unit: m.
    pub fn positions(&self) -> &[Vec2] {
        &self.pos
    }

    /// Positions, writable (teleporting particles). Non-finite values are caught by the next
    /// [`step`](crate::FluidWorld::step), which then returns [`Error::NonFiniteState`].
    pub fn positions_mut(&mut self) -> &mut [Vec2] {
        &mut self.pos
    }

    /// Velocities. Unit: m/s.
    pub fn velocities(&self) -> &[Vec2] {
        &self.vel
    }

    /// Velocities, writable (impulses from game code). Non-finite values are caught by the
    /// next step.
    pub fn velocities_mut(&mut self) -> &mut [Vec2] {
        &mut self.vel
    }

    /// Positions at the start of the last substep. Unit: m.
    pub fn previous_positions(&self) -> &[Vec2] {
        &self.prev
    }

    /// Kernel density `Σ(1−q)²` of each particle from the last relaxation iteration
    /// (Clavet et al. 2005, Algorithm 2); `0` before the first step. Dimensionless.
    pub fn densities(&self) -> &[f32] {
        &self.density
    }

    /// Near-density `Σ(1−q)³` from the last relaxation iteration. Dimensionless.
    pub fn near_densities(&self) -> &[f32] {
        &self.near_density
    }

    fn reserve(&mut self, additional: usize) -> Result<(), Error> {
        let total = self.len() as u64 + additional as u64;
        if total > MAX_PARTICLES as u64 {
            return Err(Error::TooManyParticles {
                requested: total,
                max: MAX_PARTICLES,
            });
        }
        let oom = |_| Error::OutOfMemory {
            particles: additional,
        };
        self.pos.try_reserve(additional).map_err(oom)?;
        self.prev.try_reserve(additional).map_err(oom)?;
        self.vel.try_reserve(additional).map_err(oom)?;
        self.density.try_reserve(additional).map_err(oom)?;
        self.near_density.try_reserve(additional).map_err(oom)?;
        self.carried_pressure.try_reserve(additional).map_err(oom)?;
        Ok(())
    }

    /// Appends one particle after capacity was reserved and the values were checked. The
    /// optional columns are filled by [`finish_spawn`](Self::finish_spawn).
    fn push_unchecked(&mut self, p: Vec2, v: Vec2) {
        self.pos.push(p);
        self.prev.push(p);
        self.vel.push(v);
        self.density.push(0.0);
        self.near_density.push(0.0);
        self.carried_pressure.push(0.0);
    }

    /// Brings the optional columns to the new length with the template's values, enabling
    /// those whose template value is not the default.
    fn finish_spawn(&mut self, start: usize) {
        let d = Template::default();
        let t = self.template;
        if t.kind != d.kind {
            enable_column(&mut self.kind, start, d.kind);
        }
        if t.temperature != d.temperature {
            enable_column(&mut self.temperature, start, d.temperature);
        }
        if t.color != d.color {
            enable_column(&mut self.color, start, d.color);
        }
        if t.lifetime != d.lifetime {
            enable_column(&mut self.life, start, [0.0, d.lifetime]);
        }
        if t.tag != d.tag {
            enable_column(&mut self.tag, start, d.tag);
        }
        let n = self.len() - start;
        extend_column(&mut self.kind, n, t.kind);
        extend_column(&mut self.temperature, n, t.temperature);
        extend_column(&mut self.color, n, t.color);
        extend_column(&mut self.life, n, [0.0, t.lifetime]);
        extend_column(&mut self.tag, n, t.tag);
        extend_column(&mut self.user, n, 0);
        if let Some(h) = &mut self.handles {
            h.push_new(n);
        }
    }

    /// Liquid kind of each particle, if the column exists (see [`Template::kind`]).
    pub fn kinds(&self) -> Option<&[u8]> {
        self.kind.as_deref()
    }

    /// Liquid kinds, writable; allocates the column (all `0`) on first use. Kinds beyond
    /// the scene's list of liquids use its last liquid.
    pub fn kinds_mut(&mut self) -> &mut [u8] {
        let n = self.len();
        enable_column(&mut self.kind, n, 0)
    }

    /// Temperatures, if the column exists. Unit: K.
    pub fn temperatures(&self) -> Option<&[f32]> {
        self.temperature.as_deref()
    }

    /// Temperatures, writable; allocates the column (all [`DEFAULT_TEMPERATURE`]) on first
    /// use. Values that are not finite or beyond [`MAX_TEMPERATURE_MAGNITUDE`] are caught
    /// by the next step, which then returns an error and changes nothing.
    pub fn temperatures_mut(&mut self) -> &mut [f32] {
        let n = self.len();
        enable_column(&mut self.temperature, n, DEFAULT_TEMPERATURE)
    }

    /// Per-particle colours (RGBA8), if the column exists.
    pub fn colors(&self) -> Option<&[[u8; 4]]> {
        self.color.as_deref()
    }

    /// Colours, writable; allocates the column (all white) on first use.
    pub fn colors_mut(&mut self) -> &mut [[u8; 4]] {
        let n = self.len();
        enable_column(&mut self.color, n, [255; 4])
    }

    /// `[age, lifetime]` of each particle in seconds, if the column exists.
    pub fn lives(&self) -> Option<&[[f32; 2]]> {
        self.life.as_deref()
    }

    /// `[age, lifetime]`, writable; allocates the column (age 0, lifetime ∞) on first use.
    pub fn lives_mut(&mut self) -> &mut [[f32; 2]] {
        let n = self.len();
        enable_column(&mut self.life, n, [0.0, f32::INFINITY])
    }

    /// User tags, if the column exists.
    pub fn tags(&self) -> Option<&[u32]> {
        self.tag.as_deref()
    }

    /// User tags, writable; allocates the column (all `0`) on first use.
    pub fn tags_mut(&mut self) -> &mut [u32] {
        let n = self.len();
        enable_column(&mut self.tag, n, 0)
    }

    /// User data, a `u64` per particle, if the column exists.
    pub fn user_data(&self) -> Option<&[u64]> {
        self.user.as_deref()
    }

    /// User data, writable; allocates the column (all `0`) on first use. It follows its
    /// particle through reorders and removals; new particles get `0`.
    pub fn user_data_mut(&mut self) -> &mut [u64] {
        let n = self.len();
        enable_column(&mut self.user, n, 0)
    }

    /// The stable handle of particle `index` (`None` if there is no such particle). The
    /// first call gives every particle a handle; from then on spawned particles get one
    /// too (4 bytes per particle, and 8 per slot of the table). See [`ParticleHandle`].
    ///
    /// ```
    /// # use sph2d::{glam::Vec2, Particles};
    /// let mut p = Particles::new();
    /// p.spawn_block(Vec2::ZERO, Vec2::new(0.2, 0.2), 0.05)?;
    /// let h = p.handle(5).unwrap();
    /// p.remove_indices(&[0, 1])?;
    /// assert_eq!(p.index_of(h), Some(3)); // the same particle, two places earlier
    /// p.remove_indices(&[3])?;
    /// assert_eq!(p.index_of(h), None); // it is gone
    /// # Ok::<(), sph2d::Error>(())
    /// ```
    pub fn handle(&mut self, index: usize) -> Option<ParticleHandle> {
        let n = self.len();
        self.handles
            .get_or_insert_with(|| Handles::new(n))
            .handle(index)
    }

    /// Gives every particle a stable handle from now on (as the first
    /// [`handle`](Self::handle) call does); idempotent.
    pub fn enable_handles(&mut self) {
        let n = self.len();
        self.handles.get_or_insert_with(|| Handles::new(n));
    }

    /// The handle of particle `index` if handles are enabled (see
    /// [`enable_handles`](Self::enable_handles)), without enabling them.
    pub fn try_handle(&self, index: usize) -> Option<ParticleHandle> {
        self.handles.as_ref()?.handle(index)
    }

    /// The current index of the particle `handle` names, or `None` if it was removed.
    /// Constant time. A handle belongs to the particle set that gave it: in another set it
    /// may name some other particle.
    pub fn index_of(&self, handle: ParticleHandle) -> Option<usize> {
        self.handles.as_ref()?.index_of(handle)
    }

    /// Number of elastic/plastic springs (0 unless the `springs` effect is on).
    pub fn spring_count(&self) -> usize {
        self.springs.as_ref().map_or(0, |s| s.len())
    }

    /// Heap bytes held by the optional columns and springs (capacities).
    pub fn attribute_bytes(&self) -> usize {
        fn cap<T>(c: &Option<Vec<T>>) -> usize {
            c.as_ref()
                .map_or(0, |v| v.capacity() * std::mem::size_of::<T>())
        }
        cap(&self.kind)
            + cap(&self.temperature)
            + cap(&self.color)
            + cap(&self.life)
            + cap(&self.tag)
            + cap(&self.user)
            + self.handles.as_ref().map_or(0, |h| h.heap_bytes())
            + self.springs.as_ref().map_or(0, |s| s.heap_bytes())
    }

    /// Adds one particle at `position` with `velocity` and returns its index.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-finite position or velocity;
    /// [`Error::TooManyParticles`] past [`MAX_PARTICLES`].
    pub fn spawn(&mut self, position: Vec2, velocity: Vec2) -> Result<usize, Error> {
        check_state_vec("position", position)?;
        check_state_vec("velocity", velocity)?;
        self.template.validate()?;
        self.reserve(1)?;
        let start = self.len();
        self.push_unchecked(position, velocity);
        self.finish_spawn(start);
        Ok(start)
    }

    /// Fills the rectangle `min..max` with a square lattice of the given `spacing`, at rest.
    /// The first particle sits at `min + spacing/2` on both axes, so adjacent blocks tile.
    /// Returns the index range of the new particles (empty if the box is smaller than one
    /// spacing). Use [`FluidParams::rest_spacing`](crate::FluidParams::rest_spacing) to
    /// start at rest density.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for non-finite corners, `max < min` or a spacing that is
    /// not finite and > 0; [`Error::TooManyParticles`] when the block would exceed
    /// [`MAX_PARTICLES`] (checked before anything is allocated).
    pub fn spawn_block(
        &mut self,
        min: Vec2,
        max: Vec2,
        spacing: f32,
    ) -> Result<Range<usize>, Error> {
        check_state_vec("min", min)?;
        check_state_vec("max", max)?;
        check_spacing(spacing)?;
        self.template.validate()?;
        if max.x < min.x || max.y < min.y {
            return Err(Error::InvalidParameter {
                name: "max",
                value: max.x.min(max.y) as f64,
                expected: "a corner >= `min` on both axes",
            });
        }
        let nx = (((max.x as f64 - min.x as f64) / spacing as f64) + 1e-6).floor();
        let ny = (((max.y as f64 - min.y as f64) / spacing as f64) + 1e-6).floor();
        if nx < 1.0 || ny < 1.0 {
            // Thinner than one spacing on an axis: no lattice point, however many the
            // other axis would have (that count can saturate; never loop over it).
            return Ok(self.len()..self.len());
        }
        let count = nx * ny;
        if count + self.len() as f64 > MAX_PARTICLES as f64 {
            return Err(Error::TooManyParticles {
                requested: (count + self.len() as f64).min(u64::MAX as f64) as u64,
                max: MAX_PARTICLES,
            });
        }
        let (nx, ny) = (nx as usize, ny as usize);
        self.reserve(nx * ny)?;
        let start = self.len();
        for y in 0..ny {
            for x in 0..nx {
                let p = min + spacing * Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                self.push_unchecked(p, Vec2::ZERO);
            }
        }
        self.finish_spawn(start);
        Ok(start..self.len())
    }

    /// Fills a disc with a square lattice of the given `spacing` centred on `center`, at rest.
    /// Returns the index range of the new particles.
    ///
    /// # Errors
    /// As [`spawn_block`](Self::spawn_block), and for a radius that is not finite and ≥ 0
    /// or takes the disc beyond [`MAX_STATE_MAGNITUDE`].
    pub fn spawn_disc(
        &mut self,
        center: Vec2,
        radius: f32,
        spacing: f32,
    ) -> Result<Range<usize>, Error> {
        check_state_vec("center", center)?;
        check_range(
            "radius",
            radius,
            0.0,
            true,
            MAX_STATE_MAGNITUDE,
            "a radius in [0, 1e12]",
        )?;
        check_spacing(spacing)?;
        self.template.validate()?;
        // Every particle of the disc must start within the state limit, or the next step
        // would refuse the world.
        let extent = center.abs().max_element() as f64 + radius as f64;
        if extent > MAX_STATE_MAGNITUDE as f64 {
            return Err(Error::InvalidParameter {
                name: "radius",
                value: radius as f64,
                expected: "a disc within ±1e12 (MAX_STATE_MAGNITUDE) on both axes",
            });
        }
        let n = (radius as f64 / spacing as f64).floor();
        // The disc holds about π n² lattice points; refuse before looping over (2n+1)².
        let estimate = std::f64::consts::PI * (n + 1.0) * (n + 1.0);
        if estimate + self.len() as f64 > MAX_PARTICLES as f64 * 1.1 {
            return Err(Error::TooManyParticles {
                requested: (estimate + self.len() as f64).min(u64::MAX as f64) as u64,
                max: MAX_PARTICLES,
            });
        }
        let n = n as i64;
        let r2 = radius as f64 * radius as f64;
        let inside = |x: i64, y: i64| {
            let (dx, dy) = (x as f64 * spacing as f64, y as f64 * spacing as f64);
            dx * dx + dy * dy <= r2
        };
        let mut count = 0usize;
        for y in -n..=n {
            for x in -n..=n {
                count += inside(x, y) as usize;
            }
        }
        self.reserve(count)?;
        let start = self.len();
        for y in -n..=n {
            for x in -n..=n {
                if inside(x, y) {
                    let p = center + spacing * Vec2::new(x as f32, y as f32);
                    self.push_unchecked(p, Vec2::ZERO);
                }
            }
        }
        self.finish_spawn(start);
        Ok(start..self.len())
    }

    /// Removes the particles at `indices` (any order, duplicates allowed) and returns how many
    /// were removed. The others keep their relative order.
    ///
    /// # Errors
    /// [`Error::IndexOutOfRange`] if any index is `>= len()`; nothing is removed then.
    pub fn remove_indices(&mut self, indices: &[usize]) -> Result<usize, Error> {
        let len = self.len();
        if let Some(&index) = indices.iter().find(|&&i| i >= len) {
            return Err(Error::IndexOutOfRange { index, len });
        }
        let mut remove = vec![false; len];
        for &i in indices {
            remove[i] = true;
        }
        Ok(self.retain_mask(|i| !remove[i]))
    }

    /// Removes every particle for which `predicate(index, position, velocity)` is true and
    /// returns how many were removed.
    pub fn remove_where(&mut self, mut predicate: impl FnMut(usize, Vec2, Vec2) -> bool) -> usize {
        let remove: Vec<bool> = (0..self.len())
            .map(|i| predicate(i, self.pos[i], self.vel[i]))
            .collect();
        self.retain_mask(|i| !remove[i])
    }

    /// Removes every particle inside the closed rectangle `min..=max` and returns how many
    /// were removed.
    pub fn remove_in_region(&mut self, min: Vec2, max: Vec2) -> usize {
        self.remove_where(|_, p, _| p.cmpge(min).all() && p.cmple(max).all())
    }

    /// Removes all particles and returns how many there were.
    pub fn clear(&mut self) -> usize {
        let n = self.len();
        self.pos.clear();
        self.prev.clear();
        self.vel.clear();
        self.density.clear();
        self.near_density.clear();
        self.carried_pressure.clear();
        fn clear_opt<T>(c: &mut Option<Vec<T>>) {
            if let Some(v) = c {
                v.clear();
            }
        }
        clear_opt(&mut self.kind);
        clear_opt(&mut self.temperature);
        clear_opt(&mut self.color);
        clear_opt(&mut self.life);
        clear_opt(&mut self.tag);
        clear_opt(&mut self.user);
        if let Some(h) = &mut self.handles {
            h.clear();
        }
        if let Some(s) = &mut self.springs {
            s.clear();
        }
        n
    }

    /// Ages every particle that has a lifetime by `dt` and removes those at or past it;
    /// returns how many were removed.
    pub(crate) fn age(&mut self, dt: f32) -> usize {
        let Some(mut life) = self.life.take() else {
            return 0;
        };
        let mut any = false;
        for l in &mut life {
            l[0] += dt;
            any |= l[0] >= l[1];
        }
        let removed = if any {
            // The column is out of `self`, so compact it here with the same test.
            let removed = self.retain_mask(|i| life[i][0] < life[i][1]);
            life.retain(|l| l[0] < l[1]);
            removed
        } else {
            0
        };
        self.life = Some(life);
        removed
    }

    /// Keeps particles with `keep(i)`, preserving order; returns the number removed.
    fn retain_mask(&mut self, keep: impl Fn(usize) -> bool) -> usize {
        fn compact<T: Copy>(v: &mut Vec<T>, keep: &impl Fn(usize) -> bool) {
            let mut w = 0;
            for r in 0..v.len() {
                if keep(r) {
                    v[w] = v[r];
                    w += 1;
                }
            }
            v.truncate(w);
        }
        let before = self.len();
        if let Some(springs) = &mut self.springs {
            springs.retain_particles(before, &keep);
        }
        compact(&mut self.pos, &keep);
        compact(&mut self.prev, &keep);
        compact(&mut self.vel, &keep);
        compact(&mut self.density, &keep);
        compact(&mut self.near_density, &keep);
        compact(&mut self.carried_pressure, &keep);
        fn compact_opt<T: Copy>(c: &mut Option<Vec<T>>, keep: &impl Fn(usize) -> bool) {
            if let Some(v) = c {
                compact(v, keep);
            }
        }
        compact_opt(&mut self.kind, &keep);
        compact_opt(&mut self.temperature, &keep);
        compact_opt(&mut self.color, &keep);
        compact_opt(&mut self.life, &keep);
        compact_opt(&mut self.tag, &keep);
        compact_opt(&mut self.user, &keep);
        if let Some(h) = &mut self.handles {
            h.retain(&keep);
        }
        before - self.len()
    }

    /// Checks every position and velocity: finite and within [`MAX_STATE_MAGNITUDE`]; and
    /// every temperature, if the column exists: finite and within
    /// [`MAX_TEMPERATURE_MAGNITUDE`].
    ///
    /// # Errors
    /// [`Error::NonFiniteState`] or [`Error::StateOutOfRange`] naming the first offending
    /// particle and field.
    pub fn check_state(&self) -> Result<(), Error> {
        for (field, values) in [("position", &self.pos), ("velocity", &self.vel)] {
            // One branch-free pass (it vectorises); the slow path only runs to name the
            // culprit. `!(|x| <= M)` also catches NaN and ±∞.
            let all_ok = values.chunks(64).all(|chunk| {
                chunk.iter().fold(true, |ok, v| {
                    ok & (v.x.abs() <= MAX_STATE_MAGNITUDE) & (v.y.abs() <= MAX_STATE_MAGNITUDE)
                })
            });
            if !all_ok {
                let particle = values
                    .iter()
                    .position(|v| !v.is_finite() || v.abs().max_element() > MAX_STATE_MAGNITUDE)
                    .unwrap_or(0);
                let v = values[particle];
                return Err(if v.is_finite() {
                    Error::StateOutOfRange {
                        particle,
                        field,
                        value: v.abs().max_element(),
                    }
                } else {
                    Error::NonFiniteState { particle, field }
                });
            }
        }
        if let Some(t) = &self.temperature {
            if let Some(particle) = t
                .iter()
                .position(|t| !t.is_finite() || t.abs() > MAX_TEMPERATURE_MAGNITUDE)
            {
                let t = t[particle];
                return Err(if t.is_finite() {
                    Error::StateOutOfRange {
                        particle,
                        field: "temperature",
                        value: t.abs(),
                    }
                } else {
                    Error::NonFiniteState {
                        particle,
                        field: "temperature",
                    }
                });
            }
        }
        Ok(())
    }

    /// A 64-bit FNV-1a hash of every position and velocity bit pattern, in index order.
    /// Equal hashes mean (with overwhelming probability) bitwise-equal states; used by the
    /// determinism tests and printed by the examples.
    pub fn state_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for v in self.pos.iter().chain(self.vel.iter()) {
            for word in [v.x.to_bits(), v.y.to_bits()] {
                for byte in word.to_le_bytes() {
                    h ^= byte as u64;
                    h = h.wrapping_mul(0x0000_0100_0000_01b3);
                }
            }
        }
        h
    }

    /// Reorders the arrays that carry state across substeps so that particle `order[k]`
    /// moves to index `k`, at the start of a substep. The positions, velocities and carried
    /// pressures are gathered in one loop (parallel above `exec::HASH_SERIAL_MAX`
    /// particles) into `scratch`, the previous positions and the densities, and swapped in:
    /// the substep writes the previous positions (prediction) and the densities
    /// (relaxation) again before anything reads them, and no column is added for the
    /// reorder. After warm-up this allocates nothing; the effects' columns, when there are
    /// any, go into new arrays.
    pub(crate) fn permute(&mut self, order: &[u32], scratch: &mut Vec<Vec2>) {
        debug_assert_eq!(order.len(), self.len());
        let n = order.len();
        scratch.resize(n, Vec2::ZERO);
        self.prev.resize(n, Vec2::ZERO);
        self.density.resize(n, 0.0);
        let (pos, vel, carried) = (&self.pos, &self.vel, &self.carried_pressure);
        let (to_vel, to_carried) = (&mut self.prev, &mut self.density);
        exec::for_each_chunk3(
            scratch,
            to_vel,
            to_carried,
            exec::HASH_SERIAL_MAX,
            |base, p, v, c| {
                let order = &order[base..base + p.len()];
                for (k, &i) in order.iter().enumerate() {
                    let i = i as usize;
                    (p[k], v[k], c[k]) = (pos[i], vel[i], carried[i]);
                }
            },
        );
        std::mem::swap(&mut self.pos, scratch);
        std::mem::swap(&mut self.vel, &mut self.prev);
        std::mem::swap(&mut self.carried_pressure, &mut self.density);
        fn permute_opt<T: Copy>(c: &mut Option<Vec<T>>, order: &[u32]) {
            if let Some(v) = c {
                let permuted: Vec<T> = order.iter().map(|&i| v[i as usize]).collect();
                *v = permuted;
            }
        }
        permute_opt(&mut self.kind, order);
        permute_opt(&mut self.temperature, order);
        permute_opt(&mut self.color, order);
        permute_opt(&mut self.life, order);
        permute_opt(&mut self.tag, order);
        permute_opt(&mut self.user, order);
        if let Some(h) = &mut self.handles {
            h.permute(order);
        }
        if let Some(springs) = &mut self.springs {
            springs.permute(order);
        }
    }
}
