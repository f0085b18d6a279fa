//! How a collider moves over a frame ([`Motion`]): its body's rotation as rapier integrates
//! it ([`rapier_turn`], [`unwrap_turn`]), its interpolated poses, the sweeps a turning one
//! is cut into, and the box it sweeps ([`swept_aabb`]).

use std::f32::consts::{PI, TAU};

use glam::Vec2;
use parry2d::bounding_volume::{Aabb, BoundingVolume};
use parry2d::math::{Pose, Rotation};
use parry2d::shape::Shape;
use rapier2d::dynamics::RigidBodySet;
use rapier2d::geometry::Collider;

/// Largest rotation of one sweep of a turning collider, in radians (22.5°). Over a sweep the
/// particle's motion relative to the collider is taken as a straight line (the chord of its
/// arc about the turning point), and the collider's box as the boxes at the sweep's ends; a
/// frame or substep that turns a collider farther is cut into sweeps of at most this angle,
/// so a blade turned 170° in a frame, or several turns, sweeps along its arc. The chord
/// strays from the arc by at most `r·δ²/8 ≈ 0.019·r` at radius `r`.
pub(super) const SWEEP_TURN: f32 = PI / 8.0;

/// Most sweeps per substep and piece: beyond `MAX_SWEEPS·SWEEP_TURN` (16 turns) per
/// substep, the sweeps grow longer than [`SWEEP_TURN`] instead of more numerous.
///
/// A frame's turn is within `π` of rapier's `n·atan(ω·dt/n)` (see [`unwrap_turn`]), below
/// `n·π/2 + π` for `n` substeps of rapier ([`CouplingParams::rapier_substeps`] plus the
/// body's `additional_solver_iterations`), so a frame needs at most `4·n + 8` sweeps
/// (24 with rapier's defaults, `n = 4`), and a substep that is a fraction `s` of the frame
/// at most `⌈(4·n + 8)·s⌉`; this cap only binds beyond `n = 62`.
///
/// [`CouplingParams::rapier_substeps`]: super::CouplingParams::rapier_substeps
pub(super) const MAX_SWEEPS: u32 = 256;

/// How a collider moves over a frame: from `start` to `end`, with the point `pivot` (its
/// body's centre of mass) on a straight line while the collider turns by `turn` about it, as
/// rapier integrates a body (Clavet et al. 2005 interpolate each body between its poses of
/// the frame; a fast-turning body needs the rotation, not the shortest path between poses).
#[derive(Debug, Clone, Copy)]
pub(super) struct Motion {
    pub(super) start: Pose,
    pub(super) end: Pose,
    /// The turning point in the collider's frame (the origin without a moving body).
    pub(super) pivot: Vec2,
    /// The rotation over the frame in radians: the shortest one from `start` to `end`, plus
    /// the whole turns nearest rapier's turn `n·atan(ω·dt/n)` (see [`unwrap_turn`]).
    pub(super) turn: f32,
    /// Whether this is the plain interpolation (pivot at the origin, shortest rotation):
    /// then [`Pose::lerp`], as before the rotation-following sweep.
    plain: bool,
}

impl Motion {
    /// The motion of `collider` over a frame of `dt` seconds that ends at its pose now and
    /// starts at `last` (its pose at the last step), or where its body's velocity says it
    /// was (a collider not near the liquid at the last step).
    pub(super) fn of(
        collider: &Collider,
        bodies: &RigidBodySet,
        last: Option<Pose>,
        dt: f32,
        substeps: u32,
    ) -> Self {
        let end = *collider.position();
        let moving = collider
            .parent()
            .and_then(|b| bodies.get(b))
            .filter(|rb| !rb.is_fixed());
        let Some(rb) = moving else {
            let start = last.unwrap_or(end);
            let turn = start.rotation.angle_between(&end.rotation);
            return Self::new(start, end, Vec2::ZERO, turn);
        };
        let com = rb.center_of_mass();
        let pivot = end.inverse_transform_point(com);
        let n = substeps
            .saturating_add(rb.additional_solver_iterations().min(u32::MAX as usize) as u32);
        let w = rapier_turn(rb.angvel() * dt, n);
        let start = last.unwrap_or_else(|| {
            // Back along rapier's integration: the centre of mass by `v·dt`, the rotation
            // by rapier's turn over the frame, `n·atan(ω·dt/n)`, about it.
            let rotation = end.rotation * Rotation::new(-w);
            let c0 = com - rb.linvel() * dt;
            Pose::from_parts(c0 - rotation.transform_vector(pivot), rotation)
        });
        let short = start.rotation.angle_between(&end.rotation);
        Self::new(start, end, pivot, unwrap_turn(short, w))
    }

    pub(super) fn new(start: Pose, end: Pose, pivot: Vec2, turn: f32) -> Self {
        let pivot = if pivot.is_finite() { pivot } else { Vec2::ZERO };
        let plain = pivot == Vec2::ZERO && turn == start.rotation.angle_between(&end.rotation);
        Self {
            start,
            end,
            pivot,
            turn,
            plain,
        }
    }

    /// The pose at fraction `t` of the frame (`end` exactly at `t = 1`).
    pub(super) fn at(&self, t: f32) -> Pose {
        if t == 1.0 {
            return self.end;
        }
        if self.plain {
            return self.start.lerp(&self.end, t);
        }
        let rotation = self.start.rotation * Rotation::new(self.turn * t);
        let c = self
            .start
            .transform_point(self.pivot)
            .lerp(self.end.transform_point(self.pivot), t);
        Pose::from_parts(c - rotation.transform_vector(self.pivot), rotation)
    }

    /// Whether the collider stays put.
    pub(super) fn still(&self) -> bool {
        self.start == self.end && self.turn == 0.0
    }

    /// How many sweeps of at most [`SWEEP_TURN`] a fraction `span` of the frame needs.
    pub(super) fn sweeps(&self, span: f32) -> u32 {
        Self::count((self.turn.abs() * span / SWEEP_TURN).ceil())
    }

    /// [`sweeps`](Self::sweeps), and as many more as keep the chord of a still point's
    /// motion relative to the collider within `tol` of its path when the collider both
    /// moves and turns. In the collider's frame such a point moves on a curve whose
    /// curvature has a Coriolis part `2ω·v` (turn rate `ω`, speed of the pivot `v`); over a
    /// sweep of duration `τ` its chord strays from it by up to `2ω·v·τ²/8 = δ·D/4`, for the
    /// sweep's turn `δ` and the pivot's travel `D` in it. With the frame's turn `θ` and
    /// travel `D_f`, `n` sweeps of a fraction `s` of the frame keep that below `tol` when
    /// `n ≥ s·√(θ·D_f/(4·tol))`.
    ///
    /// (Found by the random-scene tunnelling test: a thin box at 130 m/s turning 27.5 rad/s
    /// strays 16 mm from a substep's chord; a still particle's chord passed 2 mm beyond the
    /// box's tip where its path crossed the box.) A body at game speeds (2 m/s, 3 rad/s)
    /// strays 0.03 mm in a substep of 1/240 s and keeps one sweep.
    pub(super) fn sweeps_within(&self, span: f32, tol: f32) -> u32 {
        let travel = (self.end.transform_point(self.pivot)
            - self.start.transform_point(self.pivot))
        .length();
        let coriolis = span * (self.turn.abs() * travel / (4.0 * tol)).sqrt();
        let n = self.sweeps(span);
        if coriolis > n as f32 {
            n.max(Self::count(coriolis.ceil()))
        } else {
            n
        }
    }

    /// `n` (a whole number of sweeps, possibly NaN or infinite) as a count in
    /// `1..=MAX_SWEEPS`; NaN gives 1.
    fn count(n: f32) -> u32 {
        if n > 1.0 {
            (n.min(MAX_SWEEPS as f32) as u32).min(MAX_SWEEPS)
        } else {
            1
        }
    }

    /// A bound on how far any point within `radius` of the pivot moves over the frame.
    pub(super) fn travel(&self, radius: f32) -> f32 {
        let c = self.end.transform_point(self.pivot) - self.start.transform_point(self.pivot);
        if self.turn == 0.0 {
            c.length()
        } else {
            // A point at distance r turned by θ moves 2·r·sin(θ/2) ≤ r·min(θ, 2).
            c.length() + radius * self.turn.abs().min(2.0)
        }
    }
}

/// rapier's turn of a body over a frame of `n` substeps for `w = ω·dt`: each substep
/// turns it by `atan(ω·dt/n)` (its rotation is integrated linearised, then normalised), so
/// the frame by `n·atan(w/n)`, less than `n·π/2` whatever `ω`. `0` for `w = 0`, NaN for a
/// NaN `w`.
fn rapier_turn(w: f32, n: u32) -> f32 {
    let n = n.max(1) as f32;
    n * (w / n).atan()
}

/// The rotation of a body over a frame, from the shortest rotation `short` between its two
/// poses (in `[−π, π]`) and rapier's estimated turn `estimate` ([`rapier_turn`]): of the
/// rotations `short + 2πk` that lead from one pose to the other, the one nearest
/// `estimate` (a tie, `estimate − short` an odd multiple of `π`, rounds away from `short`). A kinematic body given its next pose has
/// `|estimate| ≤ |short| ≤ π` and keeps `short`. NaN for a non-finite `estimate` (the
/// collider is then skipped as [`SkipReason::NonFinitePose`](super::SkipReason::NonFinitePose)).
fn unwrap_turn(short: f32, estimate: f32) -> f32 {
    if !estimate.is_finite() {
        return f32::NAN;
    }
    let k = ((estimate - short) / TAU).round();
    if k == 0.0 {
        short
    } else {
        short + TAU * k
    }
}

/// The farthest point of `part` (at pose `local` in its collider's frame) from `pivot`.
pub(super) fn radius_about(part: &dyn Shape, local: &Pose, pivot: Vec2) -> f32 {
    let b = part.compute_aabb(local);
    let far = (b.mins - pivot).abs().max((b.maxs - pivot).abs());
    far.length()
}

/// The world box `part` (at pose `local` in its collider's frame) covers over the frame:
/// the boxes at poses at most [`SWEEP_TURN`] apart, grown by how far the arc between two
/// of them strays from their chord (`r·δ²/8` for a turn `δ` at radius `r`: a curve of
/// curvature `δ²·r` in the sweep's time strays at most an eighth of that from its chord).
/// A translation alone sweeps exactly the box of its two ends.
pub(super) fn swept_aabb(part: &dyn Shape, local: &Pose, motion: &Motion) -> Aabb {
    let end = part.compute_aabb(&(motion.end * *local));
    let mut b = if motion.start == motion.end {
        end
    } else {
        part.compute_aabb(&(motion.start * *local)).merged(&end)
    };
    let turn = motion.turn.abs();
    if turn == 0.0 || !(b.mins.is_finite() && b.maxs.is_finite()) {
        return b;
    }
    let r = radius_about(part, local, motion.pivot);
    if !r.is_finite() {
        return b;
    }
    if turn >= TAU {
        // At least a whole turn: the disc of radius `r` about every point of the pivot's
        // path.
        let c0 = motion.start.transform_point(motion.pivot);
        let c1 = motion.end.transform_point(motion.pivot);
        return b.merged(&Aabb::new(c0.min(c1), c0.max(c1)).loosened(r));
    }
    let n = motion.sweeps(1.0);
    for k in 1..n {
        b.merge(&part.compute_aabb(&(motion.at(k as f32 / n as f32) * *local)));
    }
    let delta = turn / n as f32;
    b.loosened(r * delta * delta / 8.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A body that moves and turns fast is cut into sweeps by the Coriolis bound as well as
    /// by its turn; one at game speeds is not.
    #[test]
    fn sweeps_within_bound_the_coriolis_chord() {
        let end = Pose::from_parts(Vec2::new(0.2, -2.16), Rotation::new(0.46));
        let fast = Motion::new(Pose::IDENTITY, end, Vec2::ZERO, 0.46);
        // A quarter of the frame: 0.25·√(0.46·2.169/(4·0.001)) = 3.95.
        assert_eq!(fast.sweeps(0.25), 1);
        assert_eq!(fast.sweeps_within(0.25, 0.001), 4);
        let slow_end = Pose::from_parts(Vec2::new(0.033, 0.0), Rotation::new(0.05));
        let slow = Motion::new(Pose::IDENTITY, slow_end, Vec2::ZERO, 0.05);
        assert_eq!(slow.sweeps_within(0.25, 0.001), 1);
        let nan = Motion::new(Pose::IDENTITY, end, Vec2::ZERO, f32::NAN);
        assert_eq!(nan.sweeps_within(0.25, 0.001), 1);
        assert_eq!(fast.sweeps_within(0.25, 0.0), MAX_SWEEPS);
    }

    /// The whole turns are those nearest rapier's turn `n·atan(ω·dt/n)`: none for a body
    /// turning less than half a turn away from its shortest rotation, and never the
    /// `ω·dt / 2π` turns of the angular velocity alone (rapier turns a body less).
    #[test]
    fn turns_unwrap_to_rapier_estimate() {
        assert_eq!(rapier_turn(0.0, 4), 0.0);
        assert!(rapier_turn(f32::NAN, 4).is_nan());
        assert!((rapier_turn(12.0, 4) - 4.0 * 3.0f32.atan()).abs() < 1e-6);
        // With 4 substeps a frame turns a body by less than a whole turn (to round-off).
        assert!(rapier_turn(1e9, 4) <= TAU && rapier_turn(-1e9, 4) >= -TAU);
        let short = -1.82f32;
        assert!((unwrap_turn(short, short + TAU + 3.0) - (short + TAU)).abs() < 1e-5);
        assert!((unwrap_turn(short, short + TAU - 3.0) - (short + TAU)).abs() < 1e-5);
        assert_eq!(unwrap_turn(0.5, 0.5), 0.5);
        assert_eq!(unwrap_turn(-0.5, -0.5), -0.5);
        assert_eq!(unwrap_turn(0.3, 0.0), 0.3);
        assert!(unwrap_turn(0.3, f32::NAN).is_nan());
        // A kinematic body turned 170° by its next pose: `ω·dt = short`, estimate below it.
        let k = 170f32.to_radians();
        assert_eq!(unwrap_turn(k, rapier_turn(k, 4)), k);
        assert_eq!(unwrap_turn(-k, rapier_turn(-k, 4)), -k);
        // ω·dt = 12 with 4 substeps: rapier turns the body 5.00 rad, not 12 − 2π·… .
        let real = rapier_turn(12.0, 4);
        let short = (real + PI).rem_euclid(TAU) - PI;
        assert!((unwrap_turn(short, real) - real).abs() < 1e-5);
        assert!((unwrap_turn(1.0, -20.0) - (1.0 - 3.0 * TAU)).abs() < 1e-4);
    }

    /// rapier (default 4 substeps, fast rotation allowed) turns a body spinning at
    /// `ω·dt = 12`, `20`, `40` by `4·atan(ω·dt/4)` (5.00, 5.49, 5.88 rad) in a frame: the
    /// motion the coupling builds from the body's two poses has that turn, and so does the
    /// one it builds for a collider new to the liquid, which starts at the body's last pose.
    #[test]
    fn motion_turn_matches_rapier_for_fast_spins() {
        use rapier2d::prelude::{ColliderBuilder, PhysicsWorld, RigidBodyBuilder};
        for w in [12.0f32, 20.0, 40.0, -12.0, -40.0] {
            let mut physics = PhysicsWorld::new();
            assert_eq!(physics.integration_parameters.num_solver_iterations, 4);
            let dt = physics.integration_parameters.dt;
            let b = physics.insert_body(
                RigidBodyBuilder::kinematic_velocity_based().allow_fast_rotation(true),
            );
            let c = physics.insert_collider(
                ColliderBuilder::segment(Vec2::ZERO, Vec2::new(0.5, 0.0)),
                Some(b),
            );
            physics.step();
            let last = *physics.colliders[c].position();
            physics.bodies[b].set_angvel(w / dt, true);
            physics.step();
            let collider = &physics.colliders[c];
            // Each substep turns the body by less than π/2 in the direction of ω, so the
            // frame by less than 2π: the poses tell the real turn.
            let short = last.rotation.angle_between(&collider.position().rotation);
            let real = if w > 0.0 {
                short.rem_euclid(TAU)
            } else {
                -(-short).rem_euclid(TAU)
            };
            assert!((real - 4.0 * (w / 4.0).atan()).abs() < 1e-3, "{w}: {real}");
            let m = Motion::of(collider, &physics.bodies, Some(last), dt, 4);
            let fresh = Motion::of(collider, &physics.bodies, None, dt, 4);
            // The rule before: the most whole turns within `ω·dt`.
            let before = short + TAU * ((w * 1.001 - short) / TAU).floor().max(0.0);
            eprintln!(
                "ω·dt = {w}: rapier turned {real}, the coupling assumes {} (before: {})",
                m.turn,
                if w > 0.0 { before } else { f32::NAN }
            );
            assert!((m.turn - real).abs() < 1e-4, "{w}: {} vs {real}", m.turn);
            assert!(
                (fresh.turn - real).abs() < 1e-4,
                "{w}: {} vs {real}",
                fresh.turn
            );
            let back = fresh.start.rotation.angle_between(&last.rotation);
            assert!(back.abs() < 1e-4, "{w}: the new collider starts {back} off");
        }
    }

    /// `at(1)` is the end pose exactly, on the plain and the pivoting path.
    #[test]
    fn motion_ends_exactly_at_its_end_pose() {
        let p = Pose::new(Vec2::new(1.0, 2.0), 0.3);
        let end = Pose::new(Vec2::new(1.7, -2.1), 2.9);
        for (pivot, turn) in [
            (Vec2::ZERO, p.rotation.angle_between(&end.rotation)),
            (Vec2::new(0.4, 0.1), 2.6 + TAU),
        ] {
            let m = Motion::new(p, end, pivot, turn);
            assert_eq!(m.at(1.0), end);
        }
    }

    /// A motion whose poses coincide stays put, with no NaN; one about an off-origin pivot
    /// ends at its end pose and keeps the pivot on the line between its two positions.
    #[test]
    fn motion_interpolates_about_its_pivot() {
        let p = Pose::new(Vec2::new(1.0, 2.0), 0.3);
        let still = Motion::new(p, p, Vec2::new(0.5, 0.0), 0.0);
        for t in [0.0, 0.5, 1.0] {
            let q = still.at(t);
            assert!(q.is_finite() && (q.translation - p.translation).length() < 1e-6);
        }
        let end = Pose::new(Vec2::new(1.0, 2.0), 0.3 + 3.0);
        let pivot = Vec2::new(0.4, 0.0);
        let m = Motion::new(p, end, pivot, 3.0);
        let q = m.at(1.0);
        assert!((q.translation - end.translation).length() < 1e-5);
        let c0 = p.transform_point(pivot);
        let c1 = end.transform_point(pivot);
        let mid = m.at(0.5).transform_point(pivot);
        assert!((mid - c0.lerp(c1, 0.5)).length() < 1e-5);
        // Its swept box covers the arc: the pose at a quarter turn sits inside it.
        let blade = parry2d::shape::Cuboid::new(Vec2::new(0.3, 0.01));
        let b = swept_aabb(&blade, &Pose::IDENTITY, &m);
        for k in 0..=32 {
            let a = blade.compute_aabb(&m.at(k as f32 / 32.0));
            assert!(b.contains(&a), "{k}");
        }
    }
}
