// Filled shapes in world space (the rigid bodies the liquid hits): plain triangles with a
// premultiplied colour per vertex, mapped to clip space by the fluid renderer's camera.
// GLES 3.0 friendly: one vertex buffer, one uniform block.

struct ShapeUniforms {
    // World point at the centre of the view.
    center: vec2<f32>,
    // World-to-clip scale per axis.
    scale: vec2<f32>,
};

@group(0) @binding(0) var<uniform> u: ShapeUniforms;

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn vs_main(@location(0) world: vec2<f32>, @location(1) color: vec4<f32>) -> VertexOut {
    var out: VertexOut;
    out.position = vec4<f32>((world - u.center) * u.scale, 0.0, 1.0);
    out.color = color;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    return in.color;
}
