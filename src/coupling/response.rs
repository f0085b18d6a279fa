//! How a dynamic body answers the liquid within a frame ([`Response`]): the impulses of
//! each substep change its velocity for the substeps that follow, and the frame ends with
//! the body where that motion left it.

use glam::Vec2;
use parry2d::math::{Pose, Rotation};
use rapier2d::dynamics::{RigidBody, RigidBodyHandle};

/// A dynamic body's motion relative to rapier's over the current frame (ours).
///
/// Rapier moves a body once per frame; the liquid then runs its substeps against that
/// motion. When the liquid's impulses were handed to the body only at the end of the frame,
/// the coupling was explicit at the frame rate: a light floating body rode a liquid spring
/// that answered a whole frame late, and buzzed at the frame rate (a box of half the
/// liquid's density at 0.1 m/s rms at the defaults, one of 0.3 at 0.3–0.6 m/s with 4 × 1 or
/// 8 × 3 substeps × iterations): the added-mass instability of an explicit partitioned
/// coupling of a light body with a dense fluid (Causin, Gerbeau & Nobile 2005). With the
/// response, the impulse of each
/// substep changes the body's velocity at once, by `J·m⁻¹` and `τ·I⁻¹` (rapier's
/// effective inverse mass and inertia, so locked axes stay locked), and every later
/// substep of the frame sees the body displaced by the integral of that change: the
/// coupling is semi-implicit at the substep rate. At the end of the frame the body is put
/// at that displaced pose and its velocity gets the frame's impulse, so rapier's next step
/// starts from the state the liquid saw. Gravity and contacts with other bodies stay
/// rapier's, once per frame.
#[derive(Debug, Clone, Copy)]
pub(super) struct Response {
    pub(super) body: RigidBodyHandle,
    inv_mass: Vec2,
    inv_inertia: f32,
    /// The distance from the centre of mass to the farthest point of the body's pieces'
    /// boxes: how far a turn of the body can move them, per radian.
    pub(super) radius: f32,
    /// Offset of the centre of mass from rapier's motion at the start and at the end of
    /// the current substep.
    shift: [Vec2; 2],
    /// Turn about the centre of mass relative to rapier's motion, likewise. Unit: rad.
    turn: [f32; 2],
    /// The body's share of the impulses summed so far this frame, and their torque.
    pub(super) impulse: Vec2,
    pub(super) torque: f32,
}

impl Response {
    /// No offset yet, for `rb` (its effective inverse mass and inertia).
    pub(super) fn new(body: RigidBodyHandle, rb: &RigidBody) -> Self {
        let m = rb.mass_properties();
        let finite = |v: f32| if v.is_finite() { v } else { 0.0 };
        Self {
            body,
            inv_mass: Vec2::new(
                finite(m.effective_inv_mass.x),
                finite(m.effective_inv_mass.y),
            ),
            inv_inertia: finite(m.effective_world_inv_inertia),
            radius: 0.0,
            shift: [Vec2::ZERO; 2],
            turn: [0.0; 2],
            impulse: Vec2::ZERO,
            torque: 0.0,
        }
    }

    /// Starts a substep of `dt` seconds: it begins where the last one ended, and ends
    /// moved by the velocity the impulses so far give.
    /// A non-finite impulse (which the coupling hands on to rapier as it is) does not
    /// move the body off rapier's motion.
    pub(super) fn advance(&mut self, dt: f32) {
        self.shift[0] = self.shift[1];
        self.turn[0] = self.turn[1];
        let shift = self.shift[0] + self.impulse * self.inv_mass * dt;
        let turn = self.turn[0] + self.torque * self.inv_inertia * dt;
        if shift.is_finite() && turn.is_finite() {
            self.shift[1] = shift;
            self.turn[1] = turn;
        }
    }

    /// How far this substep's offset can move a point of the body from rapier's motion,
    /// at most (the box growth the contact search needs).
    pub(super) fn slack(&self) -> f32 {
        let shift = self.shift[0].length().max(self.shift[1].length());
        let turn = self.turn[0].abs().max(self.turn[1].abs());
        shift + turn * self.radius
    }

    /// `pose` (a collider of the body, whose centre of mass is at `pivot` in the
    /// collider's frame) moved by the offset at fraction `f` of the current substep.
    pub(super) fn apply(&self, pose: Pose, pivot: Vec2, f: f32) -> Pose {
        let shift = self.shift[0].lerp(self.shift[1], f);
        let turn = self.turn[0] + (self.turn[1] - self.turn[0]) * f;
        offset(pose, pivot, shift, turn)
    }

    /// `pose` moved by the offset at the end of the frame.
    pub(super) fn at_end(&self, pose: Pose, pivot: Vec2) -> Pose {
        offset(pose, pivot, self.shift[1], self.turn[1])
    }

    /// Whether the body moved off rapier's motion this frame.
    pub(super) fn moved(&self) -> bool {
        self.shift[1] != Vec2::ZERO || self.turn[1] != 0.0
    }
}

/// `pose` turned by `turn` about the point `pivot` of its frame, which then moves by
/// `shift`.
fn offset(pose: Pose, pivot: Vec2, shift: Vec2, turn: f32) -> Pose {
    if shift == Vec2::ZERO && turn == 0.0 {
        return pose;
    }
    let com = pose.transform_point(pivot);
    let rotation = Rotation::new(turn) * pose.rotation;
    Pose::from_parts(com + shift - rotation.transform_vector(pivot), rotation)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier2d::prelude::*;

    fn body(locked: bool) -> (RigidBodySet, RigidBodyHandle) {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut b = RigidBodyBuilder::dynamic();
        if locked {
            b = b.lock_rotations();
        }
        let h = bodies.insert(b);
        colliders.insert_with_parent(
            ColliderBuilder::cuboid(0.5, 0.5).density(2.0),
            h,
            &mut bodies,
        );
        (bodies, h)
    }

    /// An impulse moves the body from the substep after it, by `J/m·dt` per substep.
    #[test]
    fn an_impulse_moves_the_body_from_the_next_substep() {
        let (bodies, h) = body(true);
        let mut r = Response::new(h, &bodies[h]);
        let dt = 0.01;
        r.advance(dt);
        assert_eq!(r.shift, [Vec2::ZERO; 2]);
        // A 1 kg·m/s impulse on a 2 kg body (1 m × 1 m at density 2): 0.5 m/s.
        r.impulse = Vec2::new(1.0, 0.0);
        r.torque = 3.0;
        r.advance(dt);
        assert_eq!(r.shift[0], Vec2::ZERO);
        assert!((r.shift[1].x - 0.005).abs() < 1e-7, "{:?}", r.shift);
        assert_eq!(r.turn, [0.0; 2], "rotations are locked");
        r.advance(dt);
        assert!((r.shift[1].x - 0.01).abs() < 1e-7);
        let p = r.apply(Pose::IDENTITY, Vec2::ZERO, 0.5);
        assert!((p.translation.x - 0.0075).abs() < 1e-7);
        assert!(r.moved() && r.slack() > 0.0099);
    }

    /// A torque turns the body about its centre of mass, and a collider off the centre
    /// swings with it.
    #[test]
    fn a_torque_turns_the_body_about_its_centre_of_mass() {
        let (bodies, h) = body(false);
        let mut r = Response::new(h, &bodies[h]);
        r.torque = 1.0;
        r.advance(0.1);
        assert!(r.turn[1] > 0.0);
        // A collider whose frame is 1 m left of the centre of mass (pivot at +1 in x).
        let pose = Pose::from_parts(Vec2::new(-1.0, 0.0), Rotation::IDENTITY);
        let moved = r.at_end(pose, Vec2::new(1.0, 0.0));
        assert!(
            moved
                .transform_point(Vec2::new(1.0, 0.0))
                .abs_diff_eq(Vec2::ZERO, 1e-6),
            "the centre of mass stays put"
        );
        assert!(moved.translation.y < 0.0, "the collider swings: {moved:?}");
    }

    /// A NaN impulse leaves the body where its last finite offset put it.
    #[test]
    fn a_nan_impulse_does_not_move_the_body() {
        let (bodies, h) = body(false);
        let mut r = Response::new(h, &bodies[h]);
        r.impulse = Vec2::new(1.0, 0.0);
        r.advance(0.01);
        r.impulse = Vec2::new(f32::NAN, 0.0);
        r.torque = f32::INFINITY;
        r.advance(0.01);
        r.advance(0.01);
        assert!(r.shift[1].is_finite() && r.turn[1].is_finite() && r.slack().is_finite());
        assert_eq!(r.shift[0], r.shift[1]);
    }

    /// No impulse: every pose is rapier's, bit for bit.
    #[test]
    fn without_impulses_the_poses_are_rapiers() {
        let (bodies, h) = body(false);
        let mut r = Response::new(h, &bodies[h]);
        r.advance(0.01);
        let pose = Pose::from_parts(Vec2::new(0.3, -2.0), Rotation::new(0.7));
        assert_eq!(r.apply(pose, Vec2::new(0.1, 0.2), 0.5), pose);
        assert!(!r.moved());
    }
}
