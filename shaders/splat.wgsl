// Pass 1 of the metaball renderer: every particle is an instanced quad that adds a smooth,
// compactly supported bump w(s) = (1 - s^2)^3 (s = distance / radius, zero for s >= 1)
// into an offscreen field with additive blending. With per-particle colour a second target
// accumulates w * colour, so the composite pass can divide by the field.
//
// GLES 3.0 / WebGL2 friendly: particle data comes in instance vertex buffers, the quad's
// corners from the vertex index; no storage buffers.

struct SplatUniforms {
    // World-space centre of the view.
    center: vec2<f32>,
    // World to clip scale per axis: clip = (world - center) * scale.
    scale: vec2<f32>,
    // Splat radius in world units.
    radius: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
};

@group(0) @binding(0) var<uniform> u: SplatUniforms;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    // Offset from the particle in radii, in [-1, 1]^2 over the quad.
    @location(0) local: vec2<f32>,
    @location(1) color: vec4<f32>,
};

fn corner(index: u32) -> vec2<f32> {
    // Two triangles: (0,1,2) and (2,1,3) over the corners of [-1, 1]^2.
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(-1.0, 1.0),
        vec2<f32>(-1.0, 1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
    );
    return corners[index];
}

fn place(index: u32, position: vec2<f32>) -> VertexOut {
    let c = corner(index);
    let world = position + c * u.radius;
    var out: VertexOut;
    out.clip = vec4<f32>((world - u.center) * u.scale, 0.0, 1.0);
    out.local = c;
    out.color = vec4<f32>(1.0);
    return out;
}

@vertex
fn vs_field(@builtin(vertex_index) index: u32, @location(0) position: vec2<f32>) -> VertexOut {
    return place(index, position);
}

@vertex
fn vs_color(
    @builtin(vertex_index) index: u32,
    @location(0) position: vec2<f32>,
    @location(1) color: vec4<f32>,
) -> VertexOut {
    var out = place(index, position);
    out.color = color;
    return out;
}

fn bump(local: vec2<f32>) -> f32 {
    let t = max(1.0 - dot(local, local), 0.0);
    return t * t * t;
}

@fragment
fn fs_field(v: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(bump(v.local), 0.0, 0.0, 0.0);
}

struct ColorTargets {
    @location(0) field: vec4<f32>,
    @location(1) color: vec4<f32>,
};

@fragment
fn fs_color(v: VertexOut) -> ColorTargets {
    let w = bump(v.local);
    var out: ColorTargets;
    out.field = vec4<f32>(w, 0.0, 0.0, 0.0);
    out.color = v.color * w;
    return out;
}
