//! A rapier world, a liquid and the coupling, stepped in the documented order: shared by
//! `tests/coupling.rs` and `tests/tunnelling.rs`.

use rapier2d::prelude::*;
use sph2d::coupling::{CouplingParams, RapierCoupling};
use sph2d::FluidWorld;

/// The frame time of every coupling test. Unit: s.
pub const DT: f32 = 1.0 / 60.0;

/// A rapier world, a liquid and the coupling.
pub struct Scene {
    pub physics: PhysicsWorld,
    pub fluid: FluidWorld,
    pub coupling: RapierCoupling,
}

impl Scene {
    /// With rapier's default integration parameters (linear speeds capped at 400 m/s).
    pub fn new(fluid: FluidWorld) -> Self {
        let mut physics = PhysicsWorld::new();
        physics.integration_parameters.dt = DT;
        physics.gravity = fluid.params().gravity;
        Self {
            physics,
            fluid,
            coupling: RapierCoupling::new(CouplingParams::default()).unwrap(),
        }
    }

    /// As [`new`](Self::new), without rapier's cap on linear speeds, for bodies faster
    /// than 400 m/s.
    pub fn uncapped(fluid: FluidWorld) -> Self {
        let mut scene = Self::new(fluid);
        scene
            .physics
            .integration_parameters
            .normalized_max_linear_velocity = f32::MAX;
        scene
    }

    /// One frame: bodies first, then the liquid against their new poses, by the full scan
    /// or (`broad`) through rapier's broad phase.
    pub fn step_with(&mut self, broad: bool) {
        self.physics.step();
        let p = &mut self.physics;
        if broad {
            self.coupling
                .step_with_broad_phase(
                    &mut self.fluid,
                    DT,
                    &mut p.bodies,
                    &p.colliders,
                    &p.broad_phase,
                )
                .unwrap();
        } else {
            self.coupling
                .step(&mut self.fluid, DT, &mut p.bodies, &p.colliders)
                .unwrap();
        }
        let pos = self.fluid.particles().positions();
        assert!(pos.iter().all(|x| x.is_finite()), "non-finite position");
    }

    /// One frame by the full scan.
    pub fn step(&mut self) {
        self.step_with(false);
    }

    pub fn fixed(&mut self, collider: ColliderBuilder) -> ColliderHandle {
        self.physics.colliders.insert(collider)
    }

    pub fn body(&mut self, body: RigidBodyBuilder, collider: ColliderBuilder) -> RigidBodyHandle {
        let b = self.physics.bodies.insert(body);
        let p = &mut self.physics;
        p.colliders.insert_with_parent(collider, b, &mut p.bodies);
        b
    }

    /// The fastest particle's speed. Unit: m/s.
    pub fn max_speed(&self) -> f32 {
        let v = self.fluid.particles().velocities();
        v.iter().map(|v| v.length()).fold(0.0, f32::max)
    }

    /// How deep the deepest particle is inside any solid collider (0 when none is);
    /// polylines and segments have no inside.
    pub fn max_penetration(&self) -> f32 {
        let mut worst = 0.0f32;
        for (_, c) in self.physics.colliders.iter() {
            let s = c.shape();
            if c.is_sensor() || s.as_polyline().is_some() || s.as_segment().is_some() {
                continue;
            }
            for &x in self.fluid.particles().positions() {
                let proj = s.project_point(c.position(), x, false);
                if proj.is_inside {
                    worst = worst.max((proj.point - x).length());
                }
            }
        }
        worst
    }
}
