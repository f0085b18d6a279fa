//! The demo scene and its input actions, independent of windowing: a dam break in a tank
//! that the user pours into, pushes and tilts, with rapier bodies floating in it and a
//! rotating paddle. Shared by the desktop demo and the Android app (which drives
//! [`Action::SetGravityDirection`] from the accelerometer).

use std::time::Duration;
// `std::time::Instant::now` traps on the web; `web_time` reads `performance.now()` there.
#[cfg(not(target_arch = "wasm32"))]
use std::time::Instant;
#[cfg(target_arch = "wasm32")]
use web_time::Instant;

use rapier2d::prelude::{
    ColliderBuilder, Group, InteractionGroups, InteractionTestMode, PhysicsWorld, RigidBodyBuilder,
    RigidBodyHandle, Rotation, TypedShape,
};
use sph2d::coupling::{CouplingParams, RapierCoupling};
use sph2d::effects::{Liquid, Springs, Stickiness, Temperature};
use sph2d::glam::Vec2;
use sph2d::{Container, Error, FluidParams, FluidWorld, Quality, Relaxation};

/// The scenes the demo cycles through, each enabling only the effects it shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    /// A dam break of water with floating bodies and the paddle (no effects).
    Water,
    /// The same with honey: high viscosity (no effects: just `FluidParams`).
    Honey,
    /// A jelly block that drops and wobbles back (springs).
    Jelly,
    /// Oil poured under water rises to the surface (several liquids).
    OilAndWater,
    /// Liquid that clings to the walls and the ceiling (stickiness).
    StickyWall,
    /// Liquid heated at the floor and cooled at the top (temperature).
    LavaLamp,
}

impl Preset {
    /// Every preset in cycling order.
    pub const ALL: [Preset; 6] = [
        Preset::Water,
        Preset::Honey,
        Preset::Jelly,
        Preset::OilAndWater,
        Preset::StickyWall,
        Preset::LavaLamp,
    ];

    /// Upper-case name for the overlay.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Water => "WATER",
            Preset::Honey => "HONEY",
            Preset::Jelly => "JELLY",
            Preset::OilAndWater => "OIL AND WATER",
            Preset::StickyWall => "STICKY WALL",
            Preset::LavaLamp => "LAVA LAMP",
        }
    }

    /// The next preset, wrapping.
    pub fn next(self) -> Self {
        let i = Self::ALL.iter().position(|&p| p == self).unwrap_or(0);
        Self::ALL[(i + 1) % Self::ALL.len()]
    }
}

/// Temperature of the lava lamp's heater (the floor) and cooler (the top). Unit: K.
const HOT: f32 = 380.0;
const COLD: f32 = 293.0;

/// Width and height of the tank, metres.
pub const TANK: Vec2 = Vec2::new(3.0, 2.0);
/// Largest frame time simulated in one go; slower frames run in slow motion rather than
/// in one huge step.
pub const MAX_FRAME_DT: f32 = 1.0 / 30.0;
/// Radius of the push, metres.
pub const PUSH_RADIUS: f32 = 0.35;
/// Speed the push gives a particle at its centre, m/s.
pub const PUSH_SPEED: f32 = 4.0;
/// Magnitude of gravity, m/s².
pub const GRAVITY: f32 = 9.81;
/// Pivot of the rotating paddle, metres.
pub const PADDLE_PIVOT: Vec2 = Vec2::new(2.25, 0.55);
/// Angular speed of the paddle, rad/s.
pub const PADDLE_SPEED: f32 = 1.2;
/// Densities the dropped bodies cycle through, kg/m² (water is 1000).
pub const DROP_DENSITIES: [f32; 3] = [400.0, 700.0, 2500.0];
/// Most dynamic bodies in the scene; older drops are removed first.
pub const MAX_BODIES: usize = 24;

/// The tank walls as rapier sees them: only bodies collide with them (the liquid has its
/// own container), so they are in group 2, which the liquid does not see.
const WALL_GROUPS: InteractionGroups =
    InteractionGroups::new(Group::GROUP_2, Group::ALL, InteractionTestMode::And);
/// What the liquid sees: everything but the walls.
const LIQUID_GROUPS: InteractionGroups =
    InteractionGroups::new(Group::GROUP_1, Group::GROUP_1, InteractionTestMode::And);

/// How a body is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum BodyShape {
    /// A convex polygon, world coordinates.
    Polygon(Vec<Vec2>),
    /// A circle: centre and radius.
    Circle(Vec2, f32),
}

/// A body to draw and what it is.
#[derive(Debug, Clone, PartialEq)]
pub struct DrawnBody {
    /// Its outline.
    pub shape: BodyShape,
    /// Density, kg/m² (0 for the kinematic paddle).
    pub density: f32,
    /// Whether it is the user-driven paddle.
    pub kinematic: bool,
}

/// What the user can do to the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// Pour particles at this world point (one burst per frame while held).
    Pour(Vec2),
    /// Radial impulse away from this world point.
    Push(Vec2),
    /// Back to the initial dam break.
    Reset,
    /// Rotate gravity by this many radians (arrow keys).
    Tilt(f32),
    /// Point gravity along this direction (accelerometer; normalised here).
    SetGravityDirection(Vec2),
    /// Pause or resume the simulation.
    TogglePause,
    /// Drop a rigid body (box or ball, cycling densities) at this world point.
    DropBody(Vec2),
    /// Number keys: 1 colour by speed, 2 Gauss–Seidel / Jacobi relaxation, 3 quality
    /// preset Fast / Balanced, 4 the paddle on / off, 5 two-way coupling on / off.
    Toggle(u8),
    /// The next scene preset (see [`Preset`]).
    NextScene,
}

/// The demo scene.
pub struct Scene {
    /// The liquid.
    pub world: FluidWorld,
    /// Most particles pouring may create.
    pub max_particles: usize,
    /// Gravity direction (unit).
    pub gravity_dir: Vec2,
    /// Whether the simulation is paused.
    pub paused: bool,
    /// Whether the renderer colours by speed.
    pub color_by_speed: bool,
    /// Wall-clock time of the last update's step (bodies, liquid and coupling).
    pub last_step: Duration,
    /// The rigid bodies (rapier): walls, floating bodies, the paddle.
    pub physics: PhysicsWorld,
    /// Colliders as the liquid's geometry, impulses back to the bodies.
    pub coupling: RapierCoupling,
    /// Whether the paddle turns.
    pub paddle_on: bool,
    /// The current scene.
    pub preset: Preset,
    /// Parameters at the demo's resolution, before the preset's changes.
    base: FluidParams,
    paddle: RigidBodyHandle,
    dropped: Vec<RigidBodyHandle>,
    drops: usize,
    time: f32,
    pour_count: u64,
}

/// Width of the initial column, metres (its height is twice that).
pub const COLUMN_WIDTH: f32 = 0.8;

/// Default parameters at the resolution that puts `particles` particles in the initial
/// column.
fn params(particles: usize) -> FluidParams {
    let base = FluidParams::default();
    let spacing = (2.0 * COLUMN_WIDTH * COLUMN_WIDTH / particles.max(100) as f32).sqrt();
    base.with_resolution(spacing / base.rest_spacing())
}

impl Scene {
    /// A dam break with about `particles` particles (1:2 column on the left of the tank).
    pub fn new(particles: usize) -> Result<Self, Error> {
        let base = params(particles);
        let mut scene = Self {
            world: FluidWorld::new(base.clone(), Self::container()?)?,
            max_particles: (particles * 2).max(particles + 2000),
            gravity_dir: Vec2::NEG_Y,
            paused: false,
            color_by_speed: true,
            last_step: Duration::ZERO,
            physics: PhysicsWorld::new(),
            coupling: RapierCoupling::new(CouplingParams {
                groups: LIQUID_GROUPS,
                ..CouplingParams::default()
            })?,
            paddle_on: true,
            preset: Preset::Water,
            base,
            paddle: RigidBodyHandle::invalid(),
            dropped: Vec::new(),
            drops: 0,
            time: 0.0,
            pour_count: 0,
        };
        scene.reset()?;
        Ok(scene)
    }

    /// A fresh rapier world: the tank walls and, with `floaters`, two wooden boxes, a
    /// ball, a stone and the paddle.
    fn build_bodies(&mut self, floaters: bool) {
        let mut physics = PhysicsWorld::new();
        physics.gravity = self.gravity_dir * GRAVITY;
        let t = 0.2;
        for (center, half) in [
            (Vec2::new(TANK.x * 0.5, -t), Vec2::new(TANK.x, t)),
            (Vec2::new(TANK.x * 0.5, TANK.y + t), Vec2::new(TANK.x, t)),
            (Vec2::new(-t, TANK.y * 0.5), Vec2::new(t, TANK.y)),
            (Vec2::new(TANK.x + t, TANK.y * 0.5), Vec2::new(t, TANK.y)),
        ] {
            physics.insert_collider(
                ColliderBuilder::cuboid(half.x, half.y)
                    .translation(center)
                    .collision_groups(WALL_GROUPS),
                None,
            );
        }
        let bodies = [
            (
                Vec2::new(1.3, 1.2),
                ColliderBuilder::cuboid(0.16, 0.1),
                500.0,
            ),
            (Vec2::new(1.8, 1.5), ColliderBuilder::ball(0.1), 300.0),
            (
                Vec2::new(2.6, 1.3),
                ColliderBuilder::cuboid(0.12, 0.12),
                600.0,
            ),
            (
                Vec2::new(1.0, 1.7),
                ColliderBuilder::cuboid(0.08, 0.08),
                2500.0,
            ),
        ];
        self.dropped.clear();
        self.paddle = RigidBodyHandle::invalid();
        if !floaters {
            self.physics = physics;
            self.coupling.reset_poses();
            self.time = 0.0;
            return;
        }
        for (at, collider, density) in bodies {
            let b = physics.insert_body(RigidBodyBuilder::dynamic().translation(at));
            physics.insert_collider(collider.density(density), Some(b));
            self.dropped.push(b);
        }
        self.paddle = physics
            .insert_body(RigidBodyBuilder::kinematic_position_based().translation(PADDLE_PIVOT));
        physics.insert_collider(ColliderBuilder::cuboid(0.32, 0.025), Some(self.paddle));
        self.physics = physics;
        self.coupling.reset_poses();
        self.time = 0.0;
    }

    /// Drops a body at `at`: boxes and balls in turn, densities from [`DROP_DENSITIES`].
    fn drop_body(&mut self, at: Vec2) {
        if !at.is_finite() {
            return;
        }
        let at = at.clamp(Vec2::splat(0.15), TANK - 0.15);
        let k = self.drops;
        self.drops += 1;
        let density = DROP_DENSITIES[k % DROP_DENSITIES.len()];
        let collider = if k.is_multiple_of(2) {
            ColliderBuilder::cuboid(0.1, 0.07)
        } else {
            ColliderBuilder::ball(0.08)
        };
        let b = self
            .physics
            .insert_body(RigidBodyBuilder::dynamic().translation(at));
        self.physics
            .insert_collider(collider.density(density), Some(b));
        self.dropped.push(b);
        if self.dropped.len() > MAX_BODIES {
            let old = self.dropped.remove(0);
            self.physics.remove_body_with_colliders(old, true);
        }
    }

    /// Number of dynamic bodies.
    pub fn body_count(&self) -> usize {
        self.dropped.len()
    }

    /// The bodies to draw (not the walls): boxes as polygons, balls as circles.
    pub fn drawn_bodies(&self) -> Vec<DrawnBody> {
        let mut out = Vec::new();
        for (_, c) in self.physics.colliders.iter() {
            if c.collision_groups() == WALL_GROUPS {
                continue;
            }
            let pose = c.position();
            let shape = match c.shape().as_typed_shape() {
                TypedShape::Cuboid(b) => {
                    let e = b.half_extents;
                    BodyShape::Polygon(
                        [
                            Vec2::new(-e.x, -e.y),
                            Vec2::new(e.x, -e.y),
                            Vec2::new(e.x, e.y),
                            Vec2::new(-e.x, e.y),
                        ]
                        .iter()
                        .map(|&p| pose.transform_point(p))
                        .collect(),
                    )
                }
                TypedShape::Ball(b) => BodyShape::Circle(pose.translation, b.radius),
                _ => continue,
            };
            let kinematic = c.parent() == Some(self.paddle);
            out.push(DrawnBody {
                shape,
                density: if kinematic { 0.0 } else { c.density() },
                kinematic,
            });
        }
        out
    }

    fn container() -> Result<Container, Error> {
        Container::aabb(Vec2::ZERO, TANK)?.with_friction(0.1)
    }

    /// Splat radius for the renderer: about two particle spacings.
    pub fn render_radius(&self) -> f32 {
        2.0 * self.world.params().rest_spacing()
    }

    /// The world box the camera should show.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        (Vec2::ZERO, TANK)
    }

    /// Back to the current preset's start, gravity down.
    pub fn reset(&mut self) -> Result<(), Error> {
        let base = self.base.clone();
        let spacing = base.rest_spacing();
        let mut params = base.clone();
        let water = Liquid::from_params(&base, [0.05, 0.25, 0.85, 1.0]);
        match self.preset {
            Preset::Water | Preset::StickyWall => {}
            Preset::Honey => {
                params.viscosity_linear = 40.0;
                params.viscosity_quadratic = 0.0;
            }
            Preset::Jelly => {
                // A finer lattice has more springs in a column carrying the same weight:
                // stiffen them as the particles get smaller.
                let finer = FluidParams::default().interaction_radius / base.interaction_radius;
                params.effects.springs = Some(Springs {
                    stiffness: Springs::default().stiffness * finer.max(1.0),
                    ..Springs::default()
                });
            }
            Preset::OilAndWater => {
                let oil = Liquid {
                    rest_density: 0.55 * base.rest_density,
                    color: [0.95, 0.7, 0.1, 1.0],
                    ..water
                };
                params.effects.liquids = Some(vec![water, oil]);
            }
            Preset::LavaLamp => {
                params.effects.temperature = Some(Temperature {
                    diffusivity: 0.2,
                    expansion: 0.004,
                    reference: COLD,
                });
            }
        }
        if self.preset == Preset::StickyWall {
            params.effects.stickiness = Some(Stickiness {
                distance: 0.5 * base.interaction_radius,
                ..Stickiness::default()
            });
        }
        self.world.set_params(params)?;
        let particles = self.world.particles_mut();
        particles.clear();
        particles.template = Default::default();
        match self.preset {
            Preset::Water | Preset::Honey => {
                particles.spawn_block(
                    Vec2::splat(0.5 * spacing),
                    Vec2::new(COLUMN_WIDTH, 2.0 * COLUMN_WIDTH),
                    spacing,
                )?;
            }
            Preset::Jelly => {
                let side = 0.6 * COLUMN_WIDTH;
                particles.spawn_block(
                    Vec2::new(1.2, 0.9),
                    Vec2::new(1.2 + side, 0.9 + side),
                    spacing,
                )?;
            }
            Preset::OilAndWater => {
                particles.spawn_block(
                    Vec2::splat(0.5 * spacing),
                    Vec2::new(TANK.x, 0.45 * COLUMN_WIDTH),
                    spacing,
                )?;
                // A blob of oil under the water in the middle.
                let positions = particles.positions().to_vec();
                let centre = Vec2::new(0.5 * TANK.x, 0.12 * COLUMN_WIDTH);
                for (k, p) in particles.kinds_mut().iter_mut().zip(positions) {
                    if (p - centre).length() < 0.3 * COLUMN_WIDTH {
                        *k = 1;
                    }
                }
            }
            Preset::StickyWall => {
                // A slab against the left wall, up to the ceiling.
                particles.spawn_block(
                    Vec2::new(0.5 * spacing, 0.5 * COLUMN_WIDTH),
                    Vec2::new(0.4 * COLUMN_WIDTH, TANK.y - 0.5 * spacing),
                    spacing,
                )?;
            }
            Preset::LavaLamp => {
                particles.template.temperature = COLD;
                particles.spawn_block(
                    Vec2::splat(0.5 * spacing),
                    Vec2::new(TANK.x, 0.9 * COLUMN_WIDTH),
                    spacing,
                )?;
            }
        }
        self.gravity_dir = Vec2::NEG_Y;
        self.build_bodies(matches!(self.preset, Preset::Water | Preset::Honey));
        self.apply_gravity()
    }

    /// One linear RGBA8 colour per particle when the preset colours particles itself (each
    /// liquid in its colour, temperature from dark red to yellow); `false` when the
    /// renderer should use its own colouring.
    pub fn particle_colors(&self, out: &mut Vec<[u8; 4]>) -> bool {
        let p = self.world.particles();
        match self.preset {
            Preset::OilAndWater => {
                self.world.params().effects.particle_colors(p, out);
                true
            }
            Preset::LavaLamp => {
                out.clear();
                let Some(t) = p.temperatures() else {
                    return false;
                };
                out.extend(t.iter().map(|&t| {
                    let x = ((t - COLD) / (HOT - COLD)).clamp(0.0, 1.0);
                    [
                        (90.0 + 165.0 * x) as u8,
                        (10.0 + 200.0 * x * x) as u8,
                        (20.0 * (1.0 - x)) as u8,
                        255,
                    ]
                }));
                true
            }
            _ => false,
        }
    }

    /// The lava lamp's heater and cooler: particles near the floor warm toward [`HOT`],
    /// those near the surface cool toward [`COLD`].
    fn heat_exchange(&mut self, dt: f32) {
        if self.preset != Preset::LavaLamp {
            return;
        }
        let h = self.world.params().interaction_radius;
        let top = 0.9 * COLUMN_WIDTH - 2.0 * h;
        let positions = self.world.particles().positions().to_vec();
        for (t, p) in self
            .world
            .particles_mut()
            .temperatures_mut()
            .iter_mut()
            .zip(positions)
        {
            if p.y < 1.5 * h {
                *t += (HOT - *t) * (2.0 * dt).min(1.0);
            } else if p.y > top {
                *t += (COLD - *t) * (1.0 * dt).min(1.0);
            }
        }
    }

    fn apply_gravity(&mut self) -> Result<(), Error> {
        self.physics.gravity = self.gravity_dir * GRAVITY;
        let p = FluidParams {
            gravity: self.gravity_dir * GRAVITY,
            ..self.world.params().clone()
        };
        self.world.set_params(p)
    }

    /// Applies one user action.
    pub fn apply(&mut self, action: Action) -> Result<(), Error> {
        match action {
            Action::Pour(at) => self.pour(at)?,
            Action::Push(at) => self.push(at),
            Action::Reset => self.reset()?,
            Action::Tilt(angle) => {
                self.gravity_dir = Vec2::from_angle(angle).rotate(self.gravity_dir);
                self.apply_gravity()?;
            }
            Action::SetGravityDirection(d) => {
                if d.is_finite() && d.length_squared() > 1e-6 {
                    self.gravity_dir = d.normalize();
                    self.apply_gravity()?;
                }
            }
            Action::TogglePause => self.paused = !self.paused,
            Action::DropBody(at) => self.drop_body(at),
            Action::Toggle(4) => self.paddle_on = !self.paddle_on,
            Action::NextScene => {
                self.preset = self.preset.next();
                self.reset()?;
            }
            Action::Toggle(5) => {
                let mut c = *self.coupling.params();
                c.two_way = !c.two_way;
                self.coupling.set_params(c)?;
            }
            Action::Toggle(1) => self.color_by_speed = !self.color_by_speed,
            Action::Toggle(2) => {
                let mut p = self.world.params().clone();
                p.relaxation = match p.relaxation {
                    Relaxation::Jacobi => Relaxation::GaussSeidel,
                    Relaxation::GaussSeidel => Relaxation::Jacobi,
                };
                self.world.set_params(p)?;
            }
            Action::Toggle(3) => {
                let mut p = self.world.params().clone();
                // Fast and Balanced, each at the demo's resolution.
                let fast = p.with_quality(Quality::Fast);
                p = if p.substeps == fast.substeps {
                    p.with_quality(Quality::Balanced)
                } else {
                    fast
                };
                self.world.set_params(p)?;
            }
            Action::Toggle(_) => {}
        }
        Ok(())
    }

    /// One burst of a pour: a small disc of particles with a little downward speed, kept
    /// inside the tank and under [`max_particles`](Self::max_particles).
    fn pour(&mut self, at: Vec2) -> Result<(), Error> {
        let spacing = self.world.params().rest_spacing();
        let room = self
            .max_particles
            .saturating_sub(self.world.particles().len());
        if room == 0 {
            return Ok(());
        }
        let radius = 3.0 * spacing;
        let margin = Vec2::splat(radius + spacing);
        let at = at.clamp(margin, TANK - margin);
        // Alternate the lattice phase so a held pour does not stack particles exactly.
        self.pour_count += 1;
        let jitter = if self.pour_count.is_multiple_of(2) {
            0.5 * spacing
        } else {
            0.0
        };
        let particles = self.world.particles_mut();
        let before = particles.len();
        particles.spawn_disc(at + Vec2::splat(jitter), radius, spacing)?;
        let added = particles.len() - before;
        if added > room {
            particles.remove_where(|i, _, _| i >= before + room);
        }
        for v in &mut particles.velocities_mut()[before..] {
            *v = Vec2::new(0.0, -1.0);
        }
        Ok(())
    }

    /// Radial impulse away from `at`, fading to zero at [`PUSH_RADIUS`].
    fn push(&mut self, at: Vec2) {
        let particles = self.world.particles_mut();
        let positions = particles.positions().to_vec();
        for (v, p) in particles.velocities_mut().iter_mut().zip(positions) {
            let d = p - at;
            let r = d.length();
            if r < PUSH_RADIUS {
                *v += d.normalize_or_zero() * PUSH_SPEED * (1.0 - r / PUSH_RADIUS);
            }
        }
    }

    /// Advances by `frame_dt` seconds (clamped to [`MAX_FRAME_DT`]) unless paused.
    pub fn update(&mut self, frame_dt: f32) -> Result<(), Error> {
        if self.paused {
            return Ok(());
        }
        let dt = frame_dt.clamp(sph2d::MIN_FRAME_DT, MAX_FRAME_DT);
        let start = Instant::now();
        self.heat_exchange(dt);
        if self.paddle_on {
            self.time += dt;
        }
        if let Some(paddle) = self.physics.bodies.get_mut(self.paddle) {
            paddle.set_next_kinematic_rotation(Rotation::new(self.time * PADDLE_SPEED));
        }
        // Clavet et al. 2005, Algorithm 6: advance the bodies, then the liquid against
        // them; the coupling applies the liquid's impulses for rapier's next step.
        self.physics.integration_parameters.dt = dt;
        self.physics.step();
        let physics = &mut self.physics;
        self.coupling
            .step(&mut self.world, dt, &mut physics.bodies, &physics.colliders)?;
        self.last_step = start.elapsed();
        Ok(())
    }
}
