//! The demo scene and its input actions, independent of windowing: a dam break in a tank
//! that the user pours into, pushes and tilts. Shared by the desktop demo and the Android
//! app (which drives [`Action::SetGravityDirection`] from the accelerometer).

use std::time::{Duration, Instant};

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
    /// Number keys: 1 colour by speed, 2 Gauss–Seidel / Jacobi relaxation, 3 quality
    /// preset Fast / Balanced. (Effects join here as they arrive.)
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
    /// Wall-clock time of the last update's step.
    pub last_step: Duration,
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
            pour_count: 0,
        };
        scene.reset()?;
        Ok(scene)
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
        self.apply_gravity()
    }

    fn apply_gravity(&mut self) -> Result<(), Error> {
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
        self.world.step(dt)?;
        self.last_step = start.elapsed();
        Ok(())
    }
}
