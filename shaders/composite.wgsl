// Pass 2 of the metaball renderer: a full-screen triangle thresholds the field from the
// splat pass into liquid. The edge is antialiased over one pixel using the field's
// screen-space derivative; just above the threshold an optional rim colour blends into the
// fill. Output is premultiplied alpha, blended over the caller's target.

struct CompositeUniforms {
    // Fill colour (linear RGBA, straight alpha).
    fill: vec4<f32>,
    // Rim colour (linear RGBA); alpha 0 disables the rim.
    rim: vec4<f32>,
    // Field value at the liquid's edge.
    threshold: f32,
    // Field range above the threshold over which the rim fades into the fill.
    rim_width: f32,
    // 0: fill colour; 1: colour from the splatted per-particle colours.
    mode: u32,
    _pad: f32,
};

@group(0) @binding(0) var<uniform> u: CompositeUniforms;
@group(0) @binding(1) var field_tex: texture_2d<f32>;
@group(0) @binding(2) var color_tex: texture_2d<f32>;
@group(0) @binding(3) var field_sampler: sampler;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOut {
    // One triangle covering the screen: (-1,-1), (3,-1), (-1,3).
    let x = f32((index << 1u) & 2u);
    let y = f32(index & 2u);
    var out: VertexOut;
    out.clip = vec4<f32>(x * 2.0 - 1.0, y * 2.0 - 1.0, 0.0, 1.0);
    out.uv = vec2<f32>(x, 1.0 - y);
    return out;
}

@fragment
fn fs_main(v: VertexOut) -> @location(0) vec4<f32> {
    let f = textureSampleLevel(field_tex, field_sampler, v.uv, 0.0).r;
    // Coverage: 0.5 exactly at the threshold, ramping over about one pixel.
    let width = max(fwidth(f), 1e-4);
    let coverage = clamp((f - u.threshold) / width + 0.5, 0.0, 1.0);
    var base = u.fill;
    if (u.mode == 1u) {
        let c = textureSampleLevel(color_tex, field_sampler, v.uv, 0.0);
        base = c / max(f, 1e-4);
    }
    let rim_amount = (1.0 - smoothstep(u.threshold, u.threshold + max(u.rim_width, 1e-6), f)) * u.rim.a;
    let rgb = mix(base.rgb, u.rim.rgb, rim_amount);
    let alpha = mix(base.a, 1.0, rim_amount) * coverage;
    return vec4<f32>(rgb * alpha, alpha);
}
