//! What the liquid did to the colliders: per-collider contacts with begin and end events,
//! and the particles inside sensor colliders (feature `rapier`).

use std::collections::{HashMap, HashSet};

use glam::Vec2;
use rapier2d::geometry::{ColliderHandle, ColliderSet};

use super::report::CouplingReport;
use crate::{FluidWorld, ParticleHandle};

/// One collider the liquid touched in a step (see [`CouplingReport::touched`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColliderContact {
    /// The collider.
    pub collider: ColliderHandle,
    /// Particle contacts with it, summed over the step's substeps (a particle that rests
    /// on it counts once per substep).
    pub contacts: usize,
    /// The impulse the particles gave it (to its body, if dynamic and
    /// [`two_way`](super::CouplingParams::two_way)). Unit: kg·m/s.
    pub impulse: Vec2,
}

/// Fills the report's contact lists from this step's `touched` colliders and the last
/// step's `touching` (which becomes this step's).
pub(super) fn contact_events(
    touched: impl Iterator<Item = ColliderContact>,
    touching: &mut Vec<ColliderHandle>,
    report: &mut CouplingReport,
) {
    report.touched.clear();
    report.touched.extend(touched);
    let before: HashSet<ColliderHandle> = touching.iter().copied().collect();
    let now: HashSet<ColliderHandle> = report.touched.iter().map(|c| c.collider).collect();
    report.contact_began = report
        .touched
        .iter()
        .map(|c| c.collider)
        .filter(|h| !before.contains(h))
        .collect();
    report.contact_ended = touching
        .iter()
        .copied()
        .filter(|h| !now.contains(h))
        .collect();
    touching.clear();
    touching.extend(report.touched.iter().map(|c| c.collider));
}

/// What a sensor collider held after a step (see
/// [`RapierCoupling::track_sensors`](super::RapierCoupling::track_sensors)).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SensorReport {
    /// The sensor collider.
    pub collider: ColliderHandle,
    /// Particles inside its shape.
    pub inside: usize,
    /// Particles inside now that were not after the last step (all of them, the first
    /// time the sensor is seen).
    pub entered: usize,
    /// Particles inside after the last step that are not now (left, or removed).
    pub exited: usize,
    /// The indices of the particles inside, ascending, if asked for.
    pub particles: Vec<usize>,
}

/// The sensor tracking state: on or off, and each sensor's particles (by handle).
#[derive(Debug, Default)]
pub(super) struct Sensors {
    on: bool,
    indices: bool,
    reports: Vec<SensorReport>,
    /// Each sensor's particles after the last step, sorted.
    inside: HashMap<ColliderHandle, Vec<ParticleHandle>>,
    scratch: Vec<usize>,
}

impl Sensors {
    pub(super) fn set(&mut self, on: bool, indices: bool) {
        self.on = on;
        self.indices = indices;
        if !on {
            self.reports.clear();
            self.inside.clear();
        }
    }

    pub(super) fn reports(&self) -> &[SensorReport] {
        &self.reports
    }

    /// Queries every enabled sensor collider of `colliders` against `fluid`'s particles.
    pub(super) fn update(&mut self, fluid: &mut FluidWorld, colliders: &ColliderSet) {
        if !self.on {
            return;
        }
        fluid.particles_mut().enable_handles();
        self.reports.clear();
        let mut next = HashMap::with_capacity(self.inside.len());
        for (handle, collider) in colliders.iter() {
            if !collider.is_sensor() || !collider.is_enabled() || !collider.position().is_finite() {
                continue;
            }
            fluid.particles_in_shape(collider.shape(), collider.position(), &mut self.scratch);
            self.scratch.sort_unstable();
            let p = fluid.particles();
            let mut now: Vec<ParticleHandle> = self
                .scratch
                .iter()
                .filter_map(|&i| p.try_handle(i))
                .collect();
            now.sort_unstable();
            let before = self.inside.remove(&handle).unwrap_or_default();
            let stayed = count_common(&before, &now);
            self.reports.push(SensorReport {
                collider: handle,
                inside: now.len(),
                entered: now.len() - stayed,
                exited: before.len() - stayed,
                particles: if self.indices {
                    self.scratch.clone()
                } else {
                    Vec::new()
                },
            });
            next.insert(handle, now);
        }
        // Sensors that went away are forgotten with the rest.
        self.inside = next;
    }
}

/// The number of elements two sorted lists share.
fn count_common(a: &[ParticleHandle], b: &[ParticleHandle]) -> usize {
    let (mut i, mut j, mut n) = (0, 0, 0);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                n += 1;
                i += 1;
                j += 1;
            }
        }
    }
    n
}
