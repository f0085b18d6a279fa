//! The demo scene and its input actions, independent of windowing: a dam break in a tank
//! that the user pours into, pushes and tilts, with rapier bodies floating in it and a
//! rotating paddle. Shared by the desktop demo and the Android app (which drives
//! [`Action::SetGravityDirection`] from the accelerometer).

use std::time::{Duration, Instant};

use rapier2d::prelude::{
    ColliderBuilder, Group, InteractionGroups, InteractionTestMode, PhysicsWorld, RigidBodyBuilder,
    RigidBodyHandle, Rotation, TypedShape,
};
use sph2d::coupling::{CouplingParams, RapierCoupling};
use sph2d::glam::Vec2;
use sph2d::{Container, Error, FluidParams, FluidWorld, Relaxation};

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
    /// (Effects join here as they arrive.)
    Toggle(u8),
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
        let mut scene = Self {
            world: FluidWorld::new(params(particles), Self::container()?)?,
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
            paddle: RigidBodyHandle::invalid(),
            dropped: Vec::new(),
            drops: 0,
            time: 0.0,
            pour_count: 0,
        };
        scene.reset()?;
        Ok(scene)
    }

    /// A fresh rapier world: the tank walls, two wooden boxes, a ball, a stone and the
    /// paddle.
    fn build_bodies(&mut self) {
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

    /// Back to the initial column, gravity down.
    pub fn reset(&mut self) -> Result<(), Error> {
        let spacing = self.world.params().rest_spacing();
        self.world.particles_mut().clear();
        self.world.particles_mut().spawn_block(
            Vec2::splat(0.5 * spacing),
            Vec2::new(COLUMN_WIDTH, 2.0 * COLUMN_WIDTH),
            spacing,
        )?;
        self.gravity_dir = Vec2::NEG_Y;
        self.build_bodies();
        self.apply_gravity()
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
                p.substeps = if p.substeps == 4 { 2 } else { 4 };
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
