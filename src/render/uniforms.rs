//! The uniform blocks of the shaders, byte for byte (a test checks each against the WGSL
//! with naga).

use bytemuck::{Pod, Zeroable};

/// `SplatUniforms` in `shaders/splat.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Pod, Zeroable)]
pub struct SplatUniforms {
    /// World-space centre of the view.
    pub center: [f32; 2],
    /// World to clip scale per axis.
    pub scale: [f32; 2],
    /// Splat radius, world units.
    pub radius: f32,
    /// Padding to 16 bytes.
    pub pad: [f32; 3],
}

/// `CompositeUniforms` in `shaders/composite.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Pod, Zeroable)]
pub struct CompositeUniforms {
    /// Fill colour, linear RGBA.
    pub fill: [f32; 4],
    /// Rim colour, linear RGBA.
    pub rim: [f32; 4],
    /// Field value at the edge.
    pub threshold: f32,
    /// Rim fade range above the threshold.
    pub rim_width: f32,
    /// 0 fill colour, 1 splatted colours.
    pub mode: u32,
    /// Padding to 16 bytes.
    pub pad: f32,
}
