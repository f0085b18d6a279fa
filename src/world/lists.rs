//! Verlet neighbour lists: whether the lists built at some earlier positions still hold
//! every pair within `h` (see [`FluidParams::neighbor_skin`](crate::FluidParams::neighbor_skin)),
//! and when the particle arrays are due for a reorder by cell.

use glam::Vec2;

use crate::exec;

/// Slack, as a fraction of `h`, taken off the distance a particle may move before the
/// neighbour lists are rebuilt (`skin·h/2`): the triangle inequality that makes reuse safe
/// holds for exact distances, and this covers their f32 round-off near `h`. A pair it could
/// still miss lies at `h` within round-off, where its kernel weight `(1 − r/h)` is zero.
const LIST_MARGIN: f32 = 1e-5;

/// Entries kept per neighbour-list row with the given skin: [`MAX_NEIGHBORS`](crate::MAX_NEIGHBORS) scaled by
/// the area of the list radius, so the skin does not make pathological clumps hit the cap
/// sooner than pairs within `h` alone would.
pub(crate) fn list_cap(skin: f32) -> usize {
    (crate::MAX_NEIGHBORS as f32 * (1.0 + skin) * (1.0 + skin)).ceil() as usize
}

/// What the step remembers of its neighbour lists between substeps: the positions and the
/// `(h, skin)` of the last build, and the substeps since the last reorder.
#[derive(Debug, Clone, Default)]
pub(crate) struct VerletLists {
    /// Positions at the last rebuild (empty before the first).
    pub(crate) positions: Vec<Vec2>,
    /// Interaction radius of the last build; 0 until the first.
    pub(crate) h: f32,
    /// Skin of the last build.
    pub(crate) skin: f32,
    /// Substeps since the particle arrays were last reordered.
    pub(crate) since_reorder: u64,
}

impl VerletLists {
    /// Whether the lists still hold for particles at `pos` with radius `h` and `skin`: they
    /// were built with the same `h` and skin for as many particles, and no particle has
    /// moved more than `skin·h/2` (less [`LIST_MARGIN`]) since. A NaN distance (a position
    /// made non-finite by a hook) is not `<=`, so it asks for a rebuild.
    pub(crate) fn still_hold(&self, pos: &[Vec2], h: f32, skin: f32) -> bool {
        let allowed = (0.5 * self.skin - LIST_MARGIN).max(0.0) * h;
        self.h == h
            && self.skin == skin
            && self.positions.len() == pos.len()
            && exec::max_map(&self.positions, |i, p| pos[i].distance_squared(*p))
                <= allowed * allowed
    }

    /// Whether a rebuild in this substep should also reorder the particle arrays: every
    /// `interval` substeps (never for 0).
    pub(crate) fn reorder_due(&self, interval: u32) -> bool {
        interval > 0 && self.since_reorder >= interval as u64
    }

    /// Records a reorder of the particle arrays.
    pub(crate) fn reordered(&mut self) {
        self.since_reorder = 0;
    }

    /// Records a rebuild at `pos` with radius `h` and `skin`.
    pub(crate) fn rebuilt(&mut self, pos: &[Vec2], h: f32, skin: f32) {
        self.positions.clear();
        self.positions.extend_from_slice(pos);
        self.h = h;
        self.skin = skin;
    }

    /// Counts a substep towards the next reorder.
    pub(crate) fn substep_done(&mut self) {
        self.since_reorder = self.since_reorder.saturating_add(1);
    }

    /// Heap bytes held (capacities).
    pub(crate) fn heap_bytes(&self) -> usize {
        self.positions.capacity() * std::mem::size_of::<Vec2>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lattice() -> Vec<Vec2> {
        (0..40)
            .map(|k| Vec2::new((k % 8) as f32 * 0.05, (k / 8) as f32 * 0.05))
            .collect()
    }

    #[test]
    fn nothing_holds_before_the_first_build() {
        let l = VerletLists::default();
        assert!(!l.still_hold(&lattice(), 0.1, 0.1));
        assert!(!l.still_hold(&[], 0.1, 0.0), "h = 0 until the first build");
    }

    #[test]
    fn lists_hold_until_a_particle_moves_half_the_skin() {
        let (h, skin) = (0.1, 0.2);
        let mut pos = lattice();
        let mut l = VerletLists::default();
        l.rebuilt(&pos, h, skin);
        assert!(l.still_hold(&pos, h, skin));
        // Half the skin is 0.01 m; within it (less the margin) the lists hold.
        pos[7].x += 0.0099;
        assert!(l.still_hold(&pos, h, skin));
        pos[7].x += 0.0002;
        assert!(!l.still_hold(&pos, h, skin));
    }

    #[test]
    fn another_radius_skin_or_count_asks_for_a_rebuild() {
        let pos = lattice();
        let mut l = VerletLists::default();
        l.rebuilt(&pos, 0.1, 0.1);
        assert!(!l.still_hold(&pos, 0.05, 0.1));
        assert!(!l.still_hold(&pos, 0.1, 0.2));
        assert!(!l.still_hold(&pos[1..], 0.1, 0.1));
    }

    #[test]
    fn without_skin_every_motion_rebuilds() {
        let mut pos = lattice();
        let mut l = VerletLists::default();
        l.rebuilt(&pos, 0.1, 0.0);
        // A skin of 0 allows no motion at all: even the positions of the build rebuild
        // only if something moved.
        assert!(l.still_hold(&pos, 0.1, 0.0));
        pos[0].y += 1e-6;
        assert!(!l.still_hold(&pos, 0.1, 0.0));
    }

    #[test]
    fn a_nan_position_asks_for_a_rebuild() {
        let mut pos = lattice();
        let mut l = VerletLists::default();
        l.rebuilt(&pos, 0.1, 0.5);
        pos[3] = Vec2::new(f32::NAN, 0.0);
        assert!(!l.still_hold(&pos, 0.1, 0.5));
    }

    #[test]
    fn reorders_come_every_interval_substeps() {
        let mut l = VerletLists::default();
        let mut due = Vec::new();
        for _ in 0..7 {
            if l.reorder_due(3) {
                l.reordered();
                due.push(true);
            } else {
                due.push(false);
            }
            l.substep_done();
        }
        assert_eq!(due, [false, false, false, true, false, false, true]);
        assert!(!l.reorder_due(0), "interval 0 never reorders");
        l.since_reorder = u64::MAX;
        l.substep_done();
        assert_eq!(l.since_reorder, u64::MAX, "the count saturates");
    }
}
