// Debug text overlay: every lit cell of a 5x7 bitmap glyph is an instanced square given in
// pixels (top-left origin); the vertex stage maps it to clip space. GLES 3.0 friendly.

struct TextUniforms {
    // Target size in pixels.
    target_size: vec2<f32>,
    // Side of one glyph cell in pixels.
    cell: f32,
    _pad: f32,
    color: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: TextUniforms;

@vertex
fn vs_main(@builtin(vertex_index) index: u32, @location(0) origin: vec2<f32>) -> @builtin(position) vec4<f32> {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 0.0), vec2<f32>(0.0, 1.0),
        vec2<f32>(0.0, 1.0), vec2<f32>(1.0, 0.0), vec2<f32>(1.0, 1.0),
    );
    let pixel = origin + corners[index] * u.cell;
    let clip = vec2<f32>(pixel.x / u.target_size.x * 2.0 - 1.0, 1.0 - pixel.y / u.target_size.y * 2.0);
    return vec4<f32>(clip, 0.0, 1.0);
}

@fragment
fn fs_main() -> @location(0) vec4<f32> {
    return vec4<f32>(u.color.rgb * u.color.a, u.color.a);
}
