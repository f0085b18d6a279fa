//! Every WGSL shader parses and validates with naga (no GPU needed), translates to GLSL ES
//! 3.00 (the Android / WebGL2 path), and its uniform blocks match the `#[repr(C)]` structs
//! byte for byte.
#![cfg(feature = "render")]

use std::mem::{align_of, offset_of, size_of};

use naga::back::glsl;
use naga::valid::{Capabilities, ValidationFlags, Validator};
use sph2d::render::uniforms::{CompositeUniforms, SplatUniforms};
#[cfg(feature = "debug-render")]
use sph2d::render::{ShapeUniforms, TextUniforms, SHAPES_WGSL, TEXT_WGSL};
use sph2d::render::{COMPOSITE_WGSL, SPLAT_WGSL};

fn load(name: &str, source: &str) -> (naga::Module, naga::valid::ModuleInfo) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    // No optional capabilities: what WebGL2 / GLES 3.0 gives.
    let info = Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    (module, info)
}

#[test]
fn every_shader_file_is_validated_here() {
    let dir = std::fs::read_dir(format!("{}/shaders", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let mut names: Vec<String> = dir
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["composite.wgsl", "shapes.wgsl", "splat.wgsl", "text.wgsl"],
        "a new shader needs its validation and layout tests here"
    );
}

#[test]
fn every_entry_point_translates_to_glsl_es_300() {
    for (name, source) in [
        ("splat", SPLAT_WGSL),
        ("composite", COMPOSITE_WGSL),
        #[cfg(feature = "debug-render")]
        ("text", TEXT_WGSL),
        #[cfg(feature = "debug-render")]
        ("shapes", SHAPES_WGSL),
    ] {
        let (module, info) = load(name, source);
        assert!(
            !module.entry_points.is_empty(),
            "{name} has no entry points"
        );
        for ep in &module.entry_points {
            let options = glsl::Options {
                version: glsl::Version::Embedded {
                    version: 300,
                    is_webgl: true,
                },
                ..Default::default()
            };
            let pipeline = glsl::PipelineOptions {
                shader_stage: ep.stage,
                entry_point: ep.name.clone(),
                multiview: None,
            };
            let mut out = String::new();
            let mut writer = glsl::Writer::new(
                &mut out,
                &module,
                &info,
                &options,
                &pipeline,
                naga::proc::BoundsCheckPolicies::default(),
            )
            .unwrap_or_else(|e| panic!("{name}::{}: {e}", ep.name));
            writer
                .write()
                .unwrap_or_else(|e| panic!("{name}::{}: {e}", ep.name));
            assert!(out.contains("#version 300 es"), "{name}::{}", ep.name);
        }
    }
}

/// Size, alignment and member offsets of the WGSL struct `name`.
fn wgsl_layout(source: &str, name: &str) -> (u32, u32, Vec<(String, u32)>) {
    let (module, _) = load(name, source);
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    let (handle, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no struct {name}"));
    let naga::TypeInner::Struct { members, span } = &ty.inner else {
        panic!("{name} is not a struct");
    };
    let offsets = members
        .iter()
        .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
        .collect();
    (*span, layouter[handle].alignment * 1, offsets)
}

/// Checks the WGSL struct `name` against the Rust struct `T` (size, alignment, padding to
/// 16 bytes, and each named member's offset).
fn assert_layout<T>(source: &str, name: &str, expect: &[(&str, usize)]) {
    let (size, align, offsets) = wgsl_layout(source, name);
    assert_eq!(size as usize, size_of::<T>(), "{name} size");
    assert_eq!(size % 16, 0, "uniform blocks are padded to 16 bytes");
    assert!(align as usize >= align_of::<T>(), "{name} alignment");
    for &(member, offset) in expect {
        let found = offsets
            .iter()
            .find(|(n, _)| n == member)
            .unwrap_or_else(|| panic!("{name} has no member {member}"));
        assert_eq!(found.1 as usize, offset, "{name}.{member}");
    }
}

#[test]
fn splat_uniforms_match_wgsl() {
    assert_layout::<SplatUniforms>(
        SPLAT_WGSL,
        "SplatUniforms",
        &[
            ("center", offset_of!(SplatUniforms, center)),
            ("scale", offset_of!(SplatUniforms, scale)),
            ("radius", offset_of!(SplatUniforms, radius)),
            ("_pad0", offset_of!(SplatUniforms, pad)),
        ],
    );
}

#[test]
fn composite_uniforms_match_wgsl() {
    assert_layout::<CompositeUniforms>(
        COMPOSITE_WGSL,
        "CompositeUniforms",
        &[
            ("fill", offset_of!(CompositeUniforms, fill)),
            ("rim", offset_of!(CompositeUniforms, rim)),
            ("threshold", offset_of!(CompositeUniforms, threshold)),
            ("rim_width", offset_of!(CompositeUniforms, rim_width)),
            ("mode", offset_of!(CompositeUniforms, mode)),
            ("_pad", offset_of!(CompositeUniforms, pad)),
        ],
    );
}

#[cfg(feature = "debug-render")]
#[test]
fn text_uniforms_match_wgsl() {
    assert_layout::<TextUniforms>(
        TEXT_WGSL,
        "TextUniforms",
        &[
            ("target_size", offset_of!(TextUniforms, target_size)),
            ("cell", offset_of!(TextUniforms, cell)),
            ("_pad", offset_of!(TextUniforms, pad)),
            ("color", offset_of!(TextUniforms, color)),
        ],
    );
}

#[cfg(feature = "debug-render")]
#[test]
fn shape_uniforms_match_wgsl() {
    assert_layout::<ShapeUniforms>(
        SHAPES_WGSL,
        "ShapeUniforms",
        &[
            ("center", offset_of!(ShapeUniforms, center)),
            ("scale", offset_of!(ShapeUniforms, scale)),
        ],
    );
}
