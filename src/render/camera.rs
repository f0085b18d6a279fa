use glam::Vec2;

use crate::error::{check_finite_vec, check_range, Error};

/// Maps world coordinates to the screen: `clip = (world − center) · (zoom / aspect, zoom)`.
///
/// `zoom` is in clip units per world unit: the view shows `2 / zoom` world units vertically
/// and `2·aspect / zoom` horizontally. `aspect` is the target's width / height. Clip space
/// has y up, like the simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera2d {
    /// World point at the centre of the target. Default: the origin.
    pub center: Vec2,
    /// Clip units per world unit (1 shows 2 world units vertically). Default: 1.
    pub zoom: f32,
    /// Width / height of the target. Default: 1.
    pub aspect: f32,
}

impl Default for Camera2d {
    fn default() -> Self {
        Self {
            center: Vec2::ZERO,
            zoom: 1.0,
            aspect: 1.0,
        }
    }
}

impl Camera2d {
    /// The camera that shows the box `min..max` whole, centred, on a target of the given
    /// aspect ratio (width / height), with `margin` (a fraction of the box, ≥ 0) around it.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for non-finite corners, an empty box, a non-positive
    /// aspect or a negative margin.
    pub fn fit(min: Vec2, max: Vec2, aspect: f32, margin: f32) -> Result<Self, Error> {
        check_finite_vec("min", min)?;
        check_finite_vec("max", max)?;
        check_range(
            "aspect",
            aspect,
            0.0,
            false,
            1e6,
            "a finite width/height > 0",
        )?;
        check_range("margin", margin, 0.0, true, 100.0, "a fraction in [0, 100]")?;
        let size = (max - min) * (1.0 + 2.0 * margin);
        check_range(
            "max - min",
            size.min_element(),
            0.0,
            false,
            f32::MAX,
            "max > min",
        )?;
        // Half extents that must fit: vertically size.y/2, horizontally size.x/2.
        let zoom = (2.0 / size.y).min(2.0 * aspect / size.x);
        Ok(Self {
            center: 0.5 * (min + max),
            zoom,
            aspect,
        })
    }

    /// World to clip scale per axis.
    pub fn scale(&self) -> Vec2 {
        Vec2::new(self.zoom / self.aspect, self.zoom)
    }

    /// The clip-space point (−1..1, y up) of world point `p`.
    pub fn world_to_clip(&self, p: Vec2) -> Vec2 {
        (p - self.center) * self.scale()
    }

    /// The world point under pixel `pixel` (origin top-left, y down, as window events give
    /// it) of a target `size` pixels large.
    pub fn screen_to_world(&self, pixel: Vec2, size: Vec2) -> Vec2 {
        let clip = Vec2::new(
            2.0 * pixel.x / size.x.max(1.0) - 1.0,
            1.0 - 2.0 * pixel.y / size.y.max(1.0),
        );
        self.center + clip / self.scale()
    }

    /// Checks that the camera maps to a finite, non-degenerate view.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the bad field.
    pub fn validate(&self) -> Result<(), Error> {
        check_finite_vec("center", self.center)?;
        check_range("zoom", self.zoom, 0.0, false, 1e12, "a finite value > 0")?;
        check_range(
            "aspect",
            self.aspect,
            0.0,
            false,
            1e6,
            "a finite width/height > 0",
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_shows_the_whole_box_and_maps_corners_inside_clip_space() {
        let (min, max) = (Vec2::new(-1.0, 2.0), Vec2::new(5.0, 4.0));
        for aspect in [0.5, 1.0, 3.0, 10.0] {
            let c = Camera2d::fit(min, max, aspect, 0.0).unwrap();
            let a = c.world_to_clip(min);
            let b = c.world_to_clip(max);
            assert!(
                a.cmpge(Vec2::splat(-1.0 - 1e-5)).all() && b.cmple(Vec2::splat(1.0 + 1e-5)).all()
            );
            // One axis fills the view exactly.
            assert!(
                ((b - a).max_element() - 2.0).abs() < 1e-4,
                "{aspect}: {a} {b}"
            );
        }
        assert!(Camera2d::fit(min, min, 1.0, 0.0).is_err());
        assert!(Camera2d::fit(min, max, 0.0, 0.0).is_err());
    }

    #[test]
    fn screen_to_world_inverts_world_to_clip() {
        let c = Camera2d {
            center: Vec2::new(3.0, -1.0),
            zoom: 0.25,
            aspect: 1.5,
        };
        let size = Vec2::new(600.0, 400.0);
        // Top-left pixel corner is clip (-1, 1); bottom-right is (1, -1).
        assert!(
            (c.world_to_clip(c.screen_to_world(Vec2::ZERO, size)) - Vec2::new(-1.0, 1.0)).length()
                < 1e-5
        );
        assert!(
            (c.world_to_clip(c.screen_to_world(size, size)) - Vec2::new(1.0, -1.0)).length() < 1e-5
        );
        assert!((c.screen_to_world(size / 2.0, size) - c.center).length() < 1e-5);
    }
}
