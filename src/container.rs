//! The static geometry that holds the liquid: an axis-aligned box and/or arbitrary
//! half-planes, each a wall the particles cannot cross.

use glam::Vec2;

use crate::error::{check_finite_vec, check_range, check_state_vec, range, Error, Range};

/// The range of a friction coefficient `μ`, for the container and the rapier coupling.
pub(crate) const FRICTION: Range = range!("a friction coefficient" in closed(0, 1));
/// The walls' shear coefficient: the roughest natural channels give a few hundredths.
pub(crate) const DRAG: Range = range!("a shear coefficient" in closed(0, 1));

/// A wall: the liquid may occupy `{ x : normal · x ≥ offset }`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HalfPlane {
    /// Unit normal pointing into the liquid side.
    pub normal: Vec2,
    /// `normal · p` for any point `p` on the wall. Unit: m.
    pub offset: f32,
}

impl HalfPlane {
    /// A wall through `point` whose liquid side is the one `normal` points to.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if `point` is not finite or beyond
    /// [`MAX_STATE_MAGNITUDE`](crate::MAX_STATE_MAGNITUDE) on either axis (where the
    /// particles it collides could not go), or `normal` is not finite or has zero length.
    pub fn new(point: Vec2, normal: Vec2) -> Result<Self, Error> {
        check_state_vec("point", point)?;
        check_finite_vec("normal", normal)?;
        let n = normal.try_normalize().ok_or(Error::InvalidParameter {
            name: "normal",
            value: normal.length() as f64,
            expected: "a finite, non-zero normal vector",
        })?;
        Ok(Self {
            normal: n,
            offset: n.dot(point),
        })
    }

    /// Signed distance of `p` from the wall: positive on the liquid side.
    #[inline]
    pub fn distance(&self, p: Vec2) -> f32 {
        self.normal.dot(p) - self.offset
    }
}

/// Walls that keep the liquid in, with one friction coefficient and one drag.
///
/// Half-planes are intersected: a particle must be on the liquid side of all of them. An
/// axis-aligned box is four half-planes.
///
/// The walls count in the density of the particles next to them (boundary density, see
/// [`WallSamples`](crate::step::WallSamples)), so a liquid at rest touches them and its
/// pressure grows with depth right up to the wall;
/// [`with_boundary_density(false)`](Self::with_boundary_density) turns that off.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Container {
    planes: Vec<HalfPlane>,
    friction: f32,
    boundary_density: bool,
    /// The walls' shear coefficient (see [`with_drag`](Self::with_drag)); absent in
    /// snapshots before version 3.
    #[cfg_attr(feature = "serde", serde(default))]
    drag: f32,
}

impl Default for Container {
    fn default() -> Self {
        Self {
            planes: Vec::new(),
            friction: 0.0,
            boundary_density: true,
            drag: 0.0,
        }
    }
}

impl Container {
    /// No walls: the liquid falls forever.
    pub fn unbounded() -> Self {
        Self::default()
    }

    /// Whether the walls count in the density of the particles next to them. Default
    /// `true`. Without it a particle at a wall sees half a neighbourhood: its density and
    /// pressure are too low, the liquid's tension pulls it off the wall (a gap of one to
    /// several spacings) and the pressure at the wall is wrong. Off is the behaviour of
    /// Clavet et al. 2005, whose walls only collide.
    #[must_use]
    pub fn with_boundary_density(mut self, on: bool) -> Self {
        self.boundary_density = on;
        self
    }

    /// Whether the walls count in the density (see
    /// [`with_boundary_density`](Self::with_boundary_density)).
    pub fn boundary_density(&self) -> bool {
        self.boundary_density
    }

    /// An axis-aligned box from `min` to `max` with friction 0 (free slip).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless both corners are finite, within
    /// [`MAX_STATE_MAGNITUDE`](crate::MAX_STATE_MAGNITUDE), and `min < max` on both axes.
    pub fn aabb(min: Vec2, max: Vec2) -> Result<Self, Error> {
        check_state_vec("min", min)?;
        check_state_vec("max", max)?;
        for (lo, hi) in [(min.x, max.x), (min.y, max.y)] {
            if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
                return Err(Error::InvalidParameter {
                    name: "max",
                    value: hi as f64,
                    expected: "a box corner strictly greater than `min` on both axes",
                });
            }
        }
        Ok(Self::unbounded()
            .with_half_plane(HalfPlane::new(min, Vec2::X)?)
            .with_half_plane(HalfPlane::new(min, Vec2::Y)?)
            .with_half_plane(HalfPlane::new(max, Vec2::NEG_X)?)
            .with_half_plane(HalfPlane::new(max, Vec2::NEG_Y)?))
    }

    /// Adds a wall. A wall made with [`HalfPlane::new`] is always valid; a hand-made one
    /// (its fields are public) is checked by [`validate`](Self::validate) when the
    /// container is handed to [`FluidWorld::new`](crate::FluidWorld::new) or
    /// [`FluidWorld::set_container`](crate::FluidWorld::set_container), which refuse a
    /// non-unit normal or an offset beyond the state limit instead of stepping into NaN.
    #[must_use]
    pub fn with_half_plane(mut self, plane: HalfPlane) -> Self {
        self.planes.push(plane);
        self
    }

    /// Checks every wall, the friction and the drag: each half-plane's normal finite and of unit
    /// length (within 1e-3, as [`HalfPlane::new`] makes it) and its offset within twice
    /// [`MAX_STATE_MAGNITUDE`](crate::MAX_STATE_MAGNITUDE) (a wall through a point within
    /// the limit has at most √2 times it), the friction and the drag in `[0, 1]`. A
    /// container built with [`aabb`](Self::aabb) and [`HalfPlane::new`] always passes; one
    /// loaded from saved data, or given a hand-made [`HalfPlane`], may not.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending value.
    pub fn validate(&self) -> Result<(), Error> {
        for w in &self.planes {
            check_finite_vec("half_plane.normal", w.normal)?;
            let len = w.normal.length();
            if (len - 1.0).abs() > 1e-3 {
                return Err(Error::InvalidParameter {
                    name: "half_plane.normal",
                    value: len as f64,
                    expected: "a unit normal (HalfPlane::new normalises it)",
                });
            }
            // A wall through a point within the state limit has |offset| ≤ √2·1e12.
            let m = 2.0 * crate::MAX_STATE_MAGNITUDE;
            check_range(
                "half_plane.offset",
                w.offset,
                -m,
                true,
                m,
                "a finite offset within twice the state limit (2e12)",
            )?;
        }
        FRICTION.check("friction", self.friction)?;
        DRAG.check("drag", self.drag)
    }

    /// Sets the wall friction `μ` of the collision impulse (Clavet et al. 2005, §6):
    /// `0` lets liquid slide freely, `1` stops its tangential motion at the wall.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless `0 ≤ friction ≤ 1`.
    pub fn with_friction(mut self, friction: f32) -> Result<Self, Error> {
        FRICTION.check("friction", friction)?;
        self.friction = friction;
        Ok(self)
    }

    /// Sets the walls' shear coefficient `c`: liquid flowing along a wall at speed `vₜ` feels
    /// the stress `τ = ρ·c·vₜ²` against its motion, the bed friction of a real channel
    /// (see [`step::apply_wall_drag`](crate::step::apply_wall_drag)). Default `0`: the
    /// walls are frictionless, as in Clavet et al. 2005. Unlike
    /// [`with_friction`](Self::with_friction), which is Coulomb's law and holds liquid at
    /// rest in proportion to its weight, the drag only slows liquid that flows, most where
    /// it is shallow: the tip of a surge, a film running down a wall. It is dimensionless
    /// and the same at any resolution and length unit.
    ///
    /// From Manning's law, `c = g·n²/d^(1/3)` for a roughness `n` (s/m^⅓) and flow depth
    /// `d` (m): a smooth glass floor (`n ≈ 0.010`, Chow 1959, *Open-Channel
    /// Hydraulics*, Table 5-6) under 1–2 cm of water gives `c ≈ 0.004`, a concrete channel
    /// (`n ≈ 0.013`) under 10 cm `0.0036`, a rough stone bed (`n ≈ 0.035`) under 10 cm
    /// `0.026`. [`accuracy::dam_break`](crate::accuracy::dam_break) uses the glass value of
    /// the experiments it is compared with.
    ///
    /// Every wall of the container has the same drag, and it acts on the liquid within 1.5
    /// rest spacings of a wall, where a liquid rests with the walls in its density (the
    /// default). Without them ([`with_boundary_density(false)`](Self::with_boundary_density))
    /// the liquid is pulled one or more spacings off its walls, and the drag reaches little
    /// of it.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless `0 ≤ drag ≤ 1`.
    pub fn with_drag(mut self, drag: f32) -> Result<Self, Error> {
        DRAG.check("drag", drag)?;
        self.drag = drag;
        Ok(self)
    }

    /// The walls' shear coefficient `c` in `[0, 1]` (see [`with_drag`](Self::with_drag)).
    pub fn drag(&self) -> f32 {
        self.drag
    }

    /// The walls.
    pub fn planes(&self) -> &[HalfPlane] {
        &self.planes
    }

    /// The friction coefficient `μ` in `[0, 1]`.
    pub fn friction(&self) -> f32 {
        self.friction
    }

    /// Whether `p` is on the liquid side of every wall, allowing `tolerance` of penetration.
    pub fn contains(&self, p: Vec2, tolerance: f32) -> bool {
        self.planes.iter().all(|w| w.distance(p) >= -tolerance)
    }
}
