//! Saving and loading a [`FluidWorld`] with serde (feature `serde`).
//!
//! A world serialises as its parameters, walls, emitters, drains, every particle column
//! (springs included), and what the step carries from one frame to the next: the positions
//! the neighbour lists were built from, with their radius and skin, the substeps since
//! the last reorder, and the frames of colour mixing so far. Loading rebuilds the lists from those positions exactly as the step
//! built them, so a loaded world continues **bitwise** as the saved one would have (see
//! `tests/snapshot.rs`). What is derived (caches, scratch, statistics) is not saved.
//!
//! Loading checks everything it reads and fails with [`Error`] (never a panic): parameters
//! and walls as their constructors would, finite state within
//! [`MAX_STATE_MAGNITUDE`](crate::MAX_STATE_MAGNITUDE), columns of one length, springs
//! between particles that exist, in the order the step keeps them.

use glam::Vec2;
use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::FluidWorld;
use crate::container::Container;
use crate::effects::{Drain, Emitter};
use crate::error::Error;
use crate::params::FluidParams;
use crate::particles::{Particles, Template, MAX_PARTICLES};

/// The format version written by this crate. Loading also takes, in a self-describing
/// format such as JSON, version 2 (before the walls' drag, [`Container::with_drag`], was
/// saved: such a container has none, as every container had then) and version 1 (before
/// the carried pressure was saved as well: such a world starts its next substep with no
/// carried pressure, so it continues close to, but not bitwise as, the saved one). An older
/// file in a format without field names (bincode, postcard) does not load. Any other
/// version is refused.
const SNAPSHOT_VERSION: u32 = 3;

/// The saved form of a world (borrowed to save, owned to load).
#[derive(Serialize, Deserialize)]
struct Saved<P, E, D, L> {
    version: u32,
    params: P,
    container: Container,
    particles: L,
    emitters: E,
    drains: D,
    lists: SavedLists,
    /// Frames of colour mixing so far (version 2 on; 0 when absent).
    #[serde(default)]
    mix_rounds: u64,
}

/// An `f32` that may be `+∞` (a speed cap or lifetime meaning "none"), saved as an
/// optional number (`None` = `+∞`), since formats such as JSON have no infinity.
pub(crate) mod or_infinity {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub(crate) fn serialize<S: Serializer>(v: &f32, s: S) -> Result<S::Ok, S::Error> {
        (*v != f32::INFINITY).then_some(*v).serialize(s)
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f32, D::Error> {
        Ok(Option::<f32>::deserialize(d)?.unwrap_or(f32::INFINITY))
    }
}

/// The particle columns.
#[derive(Serialize, Deserialize)]
struct SavedParticles {
    pos: Vec<Vec2>,
    prev: Vec<Vec2>,
    vel: Vec<Vec2>,
    density: Vec<f32>,
    near_density: Vec<f32>,
    /// The incompressibility pressure carried into the next substep (version 2 on).
    #[serde(default)]
    carried_pressure: Vec<f32>,
    kind: Option<Vec<u8>>,
    temperature: Option<Vec<f32>>,
    color: Option<Vec<[u8; 4]>>,
    /// Age and lifetime (`None`: `+∞`).
    life: Option<Vec<(f32, Option<f32>)>>,
    tag: Option<Vec<u32>>,
    user: Option<Vec<u64>>,
    /// The handle table: each particle's slot, each slot's generation, the free slots.
    handles: Option<(Vec<u32>, Vec<u32>, Vec<u32>)>,
    /// Spring pairs `i < j` in ascending order, and their rest lengths.
    springs: Option<(Vec<[u32; 2]>, Vec<f32>)>,
    template: Template,
}

/// What the neighbour lists were built from.
#[derive(Serialize, Deserialize)]
struct SavedLists {
    positions: Vec<Vec2>,
    radius: f32,
    skin: f32,
    since_reorder: u64,
}

impl Serialize for FluidWorld {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let p = &self.particles;
        let particles = SavedParticles {
            pos: p.pos.clone(),
            prev: p.prev.clone(),
            vel: p.vel.clone(),
            density: p.density.clone(),
            near_density: p.near_density.clone(),
            carried_pressure: p.carried_pressure.clone(),
            kind: p.kind.clone(),
            temperature: p.temperature.clone(),
            color: p.color.clone(),
            life: p.life.as_ref().map(|l| {
                l.iter()
                    .map(|&[age, max]| (age, (max != f32::INFINITY).then_some(max)))
                    .collect()
            }),
            tag: p.tag.clone(),
            user: p.user.clone(),
            handles: p.handles.as_ref().map(|h| h.to_parts()),
            springs: p.springs.as_ref().map(|s| s.to_parts()),
            template: p.template,
        };
        Saved {
            version: SNAPSHOT_VERSION,
            params: &self.params,
            container: self.container.clone(),
            particles,
            emitters: &self.emitters,
            drains: &self.drains,
            lists: SavedLists {
                positions: self.lists.positions.clone(),
                radius: self.lists.h,
                skin: self.lists.skin,
                since_reorder: self.lists.since_reorder,
            },
            mix_rounds: self.mix_rounds,
        }
        .serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for FluidWorld {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let saved = Saved::<FluidParams, Vec<Emitter>, Vec<Drain>, SavedParticles>::deserialize(
            deserializer,
        )?;
        FluidWorld::from_saved(saved).map_err(D::Error::custom)
    }
}

fn invalid(what: &'static str, expected: &'static str) -> Error {
    Error::InvalidSnapshot { what, expected }
}

/// `Some(column)` must have `n` entries.
fn check_len<T>(what: &'static str, column: &Option<Vec<T>>, n: usize) -> Result<(), Error> {
    match column {
        Some(c) if c.len() != n => Err(invalid(what, "one entry per particle")),
        _ => Ok(()),
    }
}

/// Every value finite and within the state limit.
fn check_values(what: &'static str, values: impl IntoIterator<Item = f32>) -> Result<(), Error> {
    let m = crate::MAX_STATE_MAGNITUDE;
    if values.into_iter().all(|v| v.abs() <= m) {
        Ok(())
    } else {
        Err(invalid(what, "finite and within the state limit (1e12)"))
    }
}

fn vec_values(v: &[Vec2]) -> impl Iterator<Item = f32> + '_ {
    v.iter().flat_map(|p| [p.x, p.y])
}

impl FluidWorld {
    fn from_saved(
        s: Saved<FluidParams, Vec<Emitter>, Vec<Drain>, SavedParticles>,
    ) -> Result<Self, Error> {
        if !(1..=SNAPSHOT_VERSION).contains(&s.version) {
            return Err(invalid(
                "version",
                "3 (the format this crate writes), 2 or 1",
            ));
        }
        s.container.validate()?;
        for e in &s.emitters {
            e.validate()?;
            if !(e.carry.is_finite() && (0.0..=1.0).contains(&e.carry)) {
                return Err(invalid("emitters.carry", "a fraction in [0, 1]"));
            }
        }
        for d in &s.drains {
            Drain::new(d.min, d.max)?;
        }
        let particles = load_particles(s.particles, s.version)?;
        let n = particles.len();
        let lists = s.lists;
        if !(lists.positions.is_empty() || lists.positions.len() == n) {
            return Err(invalid(
                "lists.positions",
                "empty or one entry per particle",
            ));
        }
        check_values("lists.positions", vec_values(&lists.positions))?;
        let radius_ok = lists.radius.is_finite() && lists.radius >= 0.0;
        if !(radius_ok && (0.0..=1.0).contains(&lists.skin)) {
            return Err(invalid(
                "lists.radius",
                "a radius >= 0 and a skin in [0, 1]",
            ));
        }
        let mut world = FluidWorld::new(s.params, s.container)?;
        world.particles = particles;
        world.emitters = s.emitters;
        world.drains = s.drains;
        world.lists.since_reorder = lists.since_reorder;
        world.mix_rounds = s.mix_rounds;
        // Lists built for another radius or skin than the parameters' are not reused by the
        // step (it rebuilds them at the next substep), so they need not be rebuilt here;
        // this also bounds the work a loaded file can ask for.
        let current = lists.radius == world.params.interaction_radius
            && lists.skin == world.params.neighbor_skin;
        if !lists.positions.is_empty() && current {
            // The lists as the step built them: from the same positions, with the same
            // radius and cap (the grid numbers the particles as the step's did, since they
            // are still in the order that build left them).
            let radius = lists.radius * (1.0 + lists.skin);
            world.grid.build(&lists.positions, radius);
            world.neighbors.build_rows(
                &world.grid,
                &lists.positions,
                radius,
                super::list_cap(lists.skin),
            );
            world
                .lists
                .rebuilt(&lists.positions, lists.radius, lists.skin);
        }
        Ok(world)
    }
}

fn load_particles(s: SavedParticles, version: u32) -> Result<Particles, Error> {
    let n = s.pos.len();
    if n > MAX_PARTICLES {
        return Err(invalid("particles.pos", "at most MAX_PARTICLES particles"));
    }
    for (what, len) in [
        ("particles.prev", s.prev.len()),
        ("particles.vel", s.vel.len()),
        ("particles.density", s.density.len()),
        ("particles.near_density", s.near_density.len()),
    ] {
        if len != n {
            return Err(invalid(what, "one entry per particle"));
        }
    }
    let carried_pressure = if version == 1 && s.carried_pressure.is_empty() {
        vec![0.0; n]
    } else if s.carried_pressure.len() == n {
        s.carried_pressure
    } else {
        return Err(invalid(
            "particles.carried_pressure",
            "one entry per particle",
        ));
    };
    // A pressure, finite and not below zero: what the relaxation could have carried (it
    // has no physical bound: the stiffness grows as 1/Δt²).
    if !carried_pressure.iter().all(|p| p.is_finite() && *p >= 0.0) {
        return Err(invalid(
            "particles.carried_pressure",
            "finite pressures >= 0",
        ));
    }
    check_len("particles.kind", &s.kind, n)?;
    check_len("particles.temperature", &s.temperature, n)?;
    check_len("particles.color", &s.color, n)?;
    check_len("particles.life", &s.life, n)?;
    check_len("particles.tag", &s.tag, n)?;
    check_len("particles.user", &s.user, n)?;
    let handles = match s.handles {
        None => None,
        Some((id, generations, free)) => {
            if id.len() != n {
                return Err(invalid("particles.handles", "one slot per particle"));
            }
            Some(
                crate::handles::Handles::from_parts(id, generations, free).ok_or(invalid(
                    "particles.handles",
                    "a slot of its own per particle, the others free, each once",
                ))?,
            )
        }
    };
    check_values("particles.pos", vec_values(&s.pos))?;
    check_values("particles.prev", vec_values(&s.prev))?;
    check_values("particles.vel", vec_values(&s.vel))?;
    check_values("particles.density", s.density.iter().copied())?;
    check_values("particles.near_density", s.near_density.iter().copied())?;
    if let Some(t) = &s.temperature {
        let m = crate::MAX_TEMPERATURE_MAGNITUDE;
        if !t.iter().all(|v| v.abs() <= m) {
            return Err(invalid(
                "particles.temperature",
                "finite and within the temperature limit (1e9 K)",
            ));
        }
    }
    let life: Option<Vec<[f32; 2]>> = s.life.map(|l| {
        l.into_iter()
            .map(|(age, max)| [age, max.unwrap_or(f32::INFINITY)])
            .collect()
    });
    if let Some(life) = &life {
        let ok = life
            .iter()
            .all(|[age, max]| age.is_finite() && *age >= 0.0 && !max.is_nan() && *max > 0.0);
        if !ok {
            return Err(invalid(
                "particles.life",
                "ages finite and >= 0, lifetimes > 0 (or infinite)",
            ));
        }
    }
    s.template.validate()?;
    let springs = match s.springs {
        None => None,
        Some((pairs, rest)) => {
            if pairs.len() != rest.len() {
                return Err(invalid("particles.springs", "one rest length per pair"));
            }
            let ordered = pairs.iter().all(|&[i, j]| i < j && (j as usize) < n)
                && pairs.windows(2).all(|w| w[0] < w[1]);
            if !ordered {
                return Err(invalid(
                    "particles.springs",
                    "pairs i < j of existing particles, in ascending order, each once",
                ));
            }
            if !rest.iter().all(|l| l.is_finite() && *l >= 0.0) {
                return Err(invalid("particles.springs", "finite rest lengths >= 0"));
            }
            Some(crate::effects::SpringSet::from_parts(pairs, rest))
        }
    };
    Ok(Particles {
        pos: s.pos,
        prev: s.prev,
        vel: s.vel,
        density: s.density,
        near_density: s.near_density,
        carried_pressure,
        kind: s.kind,
        temperature: s.temperature,
        color: s.color,
        life,
        tag: s.tag,
        user: s.user,
        handles,
        springs,
        template: s.template,
    })
}
