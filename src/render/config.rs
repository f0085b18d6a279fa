use crate::error::{check_color, check_range, Error};

/// How the liquid is coloured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ColorMode {
    /// One colour: [`RenderConfig::fill`].
    Fill,
    /// Blend from `slow` at rest to `fast` at `max_speed` and above (linear RGBA, speed in
    /// world units per second), from the particles' velocities.
    Speed {
        /// Colour at rest.
        slow: [f32; 4],
        /// Colour at `max_speed` and above.
        fast: [f32; 4],
        /// Speed that maps to `fast`, world units / s (> 0).
        max_speed: f32,
    },
    /// Colours given per particle to
    /// [`FluidRenderer::prepare_colored`](super::FluidRenderer::prepare_colored), averaged
    /// over the field with the splat weights.
    PerParticle,
}

/// The renderer's settings. Colours are linear RGBA in 0..=1 with straight alpha.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderConfig {
    /// Radius of each particle's splat, in world units: the support of the bump
    /// `w(s) = (1 − s²)³`, `s = distance / radius`. Default 0.1 (one interaction radius of
    /// the default [`FluidParams`](crate::FluidParams)). A lone particle draws a disc of
    /// [`disc_radius`](Self::disc_radius).
    pub radius: f32,
    /// Field value at the liquid's edge, in (0, 64]. Lower joins particles into a smoother,
    /// fatter surface; higher shows the particles. Default 0.35.
    pub threshold: f32,
    /// Resolution of the field relative to the target, in [0.1, 1]. Below 1 the splat
    /// pass fills fewer pixels (it dominates the cost on fill-rate-bound phones) and the
    /// composite pass upsamples with bilinear filtering. Default 1.
    pub resolution_scale: f32,
    /// Fill colour. Default: water blue `[0.1, 0.35, 0.8, 1.0]`.
    pub fill: [f32; 4],
    /// Rim colour just inside the edge; alpha 0 turns the rim off. Default
    /// `[0.6, 0.85, 1.0, 1.0]`.
    pub rim: [f32; 4],
    /// Field range above [`threshold`](Self::threshold) over which the rim fades into the
    /// fill, in [0, 64]. Default 0.25.
    pub rim_width: f32,
    /// Colour source. Default [`ColorMode::Fill`].
    pub color_mode: ColorMode,
    /// Clear colour for the target, or `None` to draw over what is there (premultiplied
    /// alpha blending). Default `None`.
    pub clear: Option<[f64; 4]>,
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self {
            radius: 0.1,
            threshold: 0.35,
            resolution_scale: 1.0,
            fill: [0.1, 0.35, 0.8, 1.0],
            rim: [0.6, 0.85, 1.0, 1.0],
            rim_width: 0.25,
            color_mode: ColorMode::Fill,
            clear: None,
        }
    }
}

impl RenderConfig {
    /// Radius of the disc a single particle draws: where `(1 − s²)³` equals the threshold,
    /// `radius · √(1 − threshold^⅓)` (0 when the threshold is ≥ 1).
    pub fn disc_radius(&self) -> f32 {
        self.radius * (1.0 - self.threshold.cbrt()).max(0.0).sqrt()
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<(), Error> {
        check_range(
            "radius",
            self.radius,
            0.0,
            false,
            1e12,
            "a finite radius > 0",
        )?;
        check_range(
            "threshold",
            self.threshold,
            0.0,
            false,
            64.0,
            "a value in (0, 64]",
        )?;
        check_range(
            "resolution_scale",
            self.resolution_scale,
            0.1,
            true,
            1.0,
            "a scale in [0.1, 1]",
        )?;
        check_range(
            "rim_width",
            self.rim_width,
            0.0,
            true,
            64.0,
            "a value in [0, 64]",
        )?;
        check_color("fill", self.fill)?;
        check_color("rim", self.rim)?;
        if let ColorMode::Speed {
            slow,
            fast,
            max_speed,
        } = self.color_mode
        {
            check_color("slow", slow)?;
            check_color("fast", fast)?;
            check_range(
                "max_speed",
                max_speed,
                0.0,
                false,
                1e12,
                "a finite speed > 0",
            )?;
        }
        if let Some(c) = self.clear {
            check_color("clear", c.map(|v| v as f32))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_radius_is_where_the_bump_equals_the_threshold() {
        let c = RenderConfig::default();
        let s = c.disc_radius() / c.radius;
        assert!(((1.0 - s * s).powi(3) - c.threshold).abs() < 1e-5);
        let above = RenderConfig {
            threshold: 2.0,
            ..c
        };
        assert_eq!(above.disc_radius(), 0.0);
    }

    #[test]
    fn validation_names_the_bad_field() {
        let bad = |c: RenderConfig| match c.validate() {
            Err(Error::InvalidParameter { name, .. }) => name,
            other => panic!("{other:?}"),
        };
        let d = RenderConfig::default();
        assert!(d.validate().is_ok());
        assert_eq!(bad(RenderConfig { radius: 0.0, ..d }), "radius");
        assert_eq!(
            bad(RenderConfig {
                threshold: f32::INFINITY,
                ..d
            }),
            "threshold"
        );
        assert_eq!(
            bad(RenderConfig {
                resolution_scale: 0.01,
                ..d
            }),
            "resolution_scale"
        );
        assert_eq!(
            bad(RenderConfig {
                fill: [2.0, 0.0, 0.0, 1.0],
                ..d
            }),
            "fill"
        );
        assert_eq!(
            bad(RenderConfig {
                clear: Some([0.0, -1.0, 0.0, 1.0]),
                ..d
            }),
            "clear"
        );
        let speed = ColorMode::Speed {
            slow: [0.0; 4],
            fast: [1.0; 4],
            max_speed: f32::NAN,
        };
        assert_eq!(
            bad(RenderConfig {
                color_mode: speed,
                ..d
            }),
            "max_speed"
        );
    }
}
