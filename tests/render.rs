//! The renderer really renders: offscreen on whatever adapters this machine has (Mesa's
//! lavapipe for Vulkan and llvmpipe for GL on CI), read back and checked pixel by pixel
//! against a CPU evaluation of the same field and threshold.
//!
//! With `CI=true` a missing adapter fails the test; elsewhere the test prints why it is
//! skipped. Failed image comparisons write `actual`/`diff` PNGs under
//! `target/render-tests/`.
#![cfg(feature = "render")]

use std::path::PathBuf;
use std::sync::OnceLock;

#[allow(dead_code)]
#[path = "../examples/shared/golden.rs"]
mod golden;

use sph2d::glam::Vec2;
use sph2d::render::{
    self, create_target, read_texture_rgba8, Camera2d, ColorMode, FluidRenderer, RenderConfig,
};
use sph2d::{Error, FluidParams, Particles};

const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    name: String,
}

fn open(backends: wgpu::Backends) -> Result<Gpu, String> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    });
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        ..Default::default()
    }))
    .map_err(|e| format!("no {backends:?} adapter: {e}"))?;
    let info = adapter.get_info();
    FluidRenderer::check_support(&adapter).map_err(|e| format!("{}: {e}", info.name))?;
    // The renderer promises to run within WebGL2 / GLES 3.0 limits with no optional
    // features: ask for exactly that.
    let limits = wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits());
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("sph2d render tests"),
        required_features: wgpu::Features::empty(),
        required_limits: limits,
        ..Default::default()
    }))
    .map_err(|e| format!("{} ({:?}): no device: {e}", info.name, info.backend))?;
    let name = format!("{} ({:?})", info.name, info.backend);
    eprintln!("render tests on {name}");
    Ok(Gpu {
        device,
        queue,
        name,
    })
}

fn gpu_for(backends: wgpu::Backends) -> Option<&'static Gpu> {
    static VULKAN: OnceLock<Result<Gpu, String>> = OnceLock::new();
    static GL: OnceLock<Result<Gpu, String>> = OnceLock::new();
    let cell = if backends == wgpu::Backends::VULKAN {
        &VULKAN
    } else {
        &GL
    };
    match cell.get_or_init(|| open(backends)) {
        Ok(gpu) => Some(gpu),
        Err(why) if std::env::var("CI").is_ok_and(|v| v == "true") => {
            panic!("CI=true and the render tests cannot run: {why}. Install mesa-vulkan-drivers")
        }
        Err(why) => {
            eprintln!("skipping: {why}");
            None
        }
    }
}

/// The Vulkan adapter if there is one, else GL.
fn gpu() -> Option<&'static Gpu> {
    static ANY: OnceLock<bool> = OnceLock::new();
    let vulkan = *ANY.get_or_init(|| open(wgpu::Backends::VULKAN).is_ok());
    gpu_for(if vulkan {
        wgpu::Backends::VULKAN
    } else {
        wgpu::Backends::GL
    })
}

struct Image {
    width: u32,
    height: u32,
    rgba: Vec<u8>,
}

impl Image {
    fn alpha(&self, x: u32, y: u32) -> u8 {
        self.rgba[((y * self.width + x) * 4 + 3) as usize]
    }
    fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = ((y * self.width + x) * 4) as usize;
        self.rgba[i..i + 4].try_into().unwrap()
    }
    fn covered(&self, x: u32, y: u32) -> bool {
        self.alpha(x, y) >= 128
    }
    /// Radius in pixels of a disc with the covered area.
    fn disc_radius_px(&self) -> f32 {
        let covered = self.rgba.chunks(4).filter(|p| p[3] >= 128).count();
        (covered as f32 / std::f32::consts::PI).sqrt()
    }
    fn save(&self, path: &std::path::Path) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        let file = std::fs::File::create(path).unwrap();
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), self.width, self.height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        enc.write_header()
            .unwrap()
            .write_image_data(&self.rgba)
            .unwrap();
    }
    fn load(path: &std::path::Path) -> Option<Image> {
        let decoder = png::Decoder::new(std::fs::File::open(path).ok()?);
        let mut reader = decoder.read_info().ok()?;
        let mut rgba = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut rgba).ok()?;
        assert_eq!(info.color_type, png::ColorType::Rgba);
        rgba.truncate(info.buffer_size());
        Some(Image {
            width: info.width,
            height: info.height,
            rgba,
        })
    }
}

/// Renders `positions` (optionally coloured) into a `size × size` target cleared to
/// transparent black.
fn render_with(
    gpu: &Gpu,
    config: RenderConfig,
    size: u32,
    camera: &Camera2d,
    positions: &[Vec2],
    colors: Option<&[[u8; 4]]>,
) -> Image {
    let config = RenderConfig {
        clear: Some([0.0; 4]),
        ..config
    };
    let mut renderer = FluidRenderer::new(&gpu.device, &gpu.queue, FORMAT, config).unwrap();
    renderer.resize(size, size);
    match colors {
        Some(c) => renderer
            .prepare_colored(&gpu.queue, positions, c, camera)
            .unwrap(),
        None => {
            let mut p = Particles::new();
            for &x in positions {
                p.spawn(x, Vec2::ZERO).unwrap_or_else(|_| {
                    // Non-finite positions cannot be spawned; go through the coloured path.
                    panic!("use prepare_colored for non-finite positions")
                });
            }
            renderer.prepare(&gpu.queue, &p, camera).unwrap();
        }
    }
    draw(gpu, &mut renderer, size)
}

fn draw(gpu: &Gpu, renderer: &mut FluidRenderer, size: u32) -> Image {
    let texture = create_target(
        &gpu.device,
        "target",
        (size, size),
        FORMAT,
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
    );
    let view = texture.create_view(&Default::default());
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    renderer.render(&mut encoder, &view);
    gpu.queue.submit([encoder.finish()]);
    Image {
        width: size,
        height: size,
        rgba: read_texture_rgba8(&gpu.device, &gpu.queue, &texture).unwrap(),
    }
}

fn white() -> RenderConfig {
    RenderConfig {
        fill: [1.0; 4],
        rim: [0.0; 4],
        ..RenderConfig::default()
    }
}

/// The camera that shows `[-1, 1]²` on a square target.
fn unit_camera() -> Camera2d {
    Camera2d::default()
}

/// CPU evaluation of the splat field at the centre of pixel `(x, y)`.
fn cpu_field(
    config: &RenderConfig,
    camera: &Camera2d,
    size: u32,
    p: &[Vec2],
    x: u32,
    y: u32,
) -> f32 {
    let pixel = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
    let world = camera.screen_to_world(pixel, Vec2::splat(size as f32));
    p.iter()
        .map(|&q| {
            let s2 = (world - q).length_squared() / (config.radius * config.radius);
            (1.0 - s2).max(0.0).powi(3)
        })
        .sum()
}

/// A deterministic blob of particles: a block of liquid plus scattered droplets.
fn scene(n_block: usize, n_drops: usize) -> Vec<Vec2> {
    let mut out = Vec::new();
    let side = (n_block as f32).sqrt().ceil() as usize;
    for k in 0..n_block {
        let (i, j) = (k % side, k / side);
        out.push(Vec2::new(-0.7 + 0.04 * i as f32, -0.8 + 0.04 * j as f32));
    }
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    for _ in 0..n_drops {
        out.push(Vec2::new(next() * 1.8 - 0.9, next() * 1.8 - 0.9));
    }
    out
}

#[test]
fn empty_scene_renders_nothing() {
    let Some(gpu) = gpu() else { return };
    let img = render_with(gpu, white(), 64, &unit_camera(), &[], None);
    assert!(
        img.rgba.iter().all(|&b| b == 0),
        "{}: empty scene drew pixels",
        gpu.name
    );
}

#[test]
fn one_particle_draws_a_disc_of_the_documented_radius() {
    let Some(gpu) = gpu() else { return };
    let size = 128;
    let config = RenderConfig {
        radius: 0.5,
        ..white()
    };
    let img = render_with(gpu, config, size, &unit_camera(), &[Vec2::ZERO], None);
    let expected_r = config.disc_radius() * size as f32 / 2.0;
    let measured_r = img.disc_radius_px();
    eprintln!("disc radius {measured_r:.2} px, expected {expected_r:.2} px");
    assert!(
        (measured_r - expected_r).abs() < 1.0,
        "{}: disc radius {measured_r} px, expected {expected_r} px",
        gpu.name
    );
    // Centred: the centre is covered, the corners are not.
    assert!(img.covered(size / 2, size / 2) && !img.covered(0, 0));
    assert_eq!(img.pixel(size / 2, size / 2), [255; 4]);
}

#[test]
fn coverage_matches_cpu_field_and_threshold() {
    let Some(gpu) = gpu() else { return };
    let size = 160;
    let config = RenderConfig {
        radius: 0.09,
        ..white()
    };
    let camera = unit_camera();
    let particles = scene(300, 60);
    let img = render_with(gpu, config, size, &camera, &particles, None);
    let (mut agree, mut union, mut union_agree) = (0usize, 0usize, 0usize);
    for y in 0..size {
        for x in 0..size {
            let cpu = cpu_field(&config, &camera, size, &particles, x, y) >= config.threshold;
            let gpu_covered = img.covered(x, y);
            agree += (cpu == gpu_covered) as usize;
            if cpu || gpu_covered {
                union += 1;
                union_agree += (cpu == gpu_covered) as usize;
            }
        }
    }
    let total = (size * size) as f64;
    assert!(
        union as f64 > 0.2 * total,
        "scene too sparse to test: {union} px"
    );
    let all = agree as f64 / total;
    let inside = union_agree as f64 / union as f64;
    eprintln!(
        "{}: CPU agreement {all:.4} overall, {inside:.4} on covered pixels",
        gpu.name
    );
    assert!(
        all >= 0.99 && inside >= 0.98,
        "{}: agreement {all:.4} overall, {inside:.4} on covered pixels",
        gpu.name
    );
}

#[test]
fn lower_resolution_field_keeps_the_shape() {
    let Some(gpu) = gpu() else { return };
    let size = 128;
    let config = RenderConfig {
        radius: 0.5,
        resolution_scale: 0.5,
        ..white()
    };
    let img = render_with(gpu, config, size, &unit_camera(), &[Vec2::ZERO], None);
    let expected_r = config.disc_radius() * size as f32 / 2.0;
    let measured_r = img.disc_radius_px();
    eprintln!("disc radius {measured_r:.2} px, expected {expected_r:.2} px");
    assert!(
        (measured_r - expected_r).abs() < 2.0,
        "{measured_r} vs {expected_r}"
    );
}

#[test]
fn non_finite_positions_are_not_drawn() {
    let Some(gpu) = gpu() else { return };
    let finite = scene(100, 10);
    let mut with_bad = finite.clone();
    with_bad.insert(5, Vec2::new(f32::NAN, 0.0));
    with_bad.push(Vec2::new(0.0, f32::INFINITY));
    with_bad.push(Vec2::splat(f32::NEG_INFINITY));
    let colors_bad = vec![[255u8; 4]; with_bad.len()];
    let colors = vec![[255u8; 4]; finite.len()];
    let a = render_with(
        gpu,
        white(),
        96,
        &unit_camera(),
        &with_bad,
        Some(&colors_bad),
    );
    let b = render_with(gpu, white(), 96, &unit_camera(), &finite, Some(&colors));
    assert_eq!(a.rgba, b.rgba, "non-finite positions changed the image");
}

#[test]
fn per_particle_colours_reach_the_screen() {
    let Some(gpu) = gpu() else { return };
    let config = RenderConfig {
        radius: 0.4,
        color_mode: ColorMode::PerParticle,
        ..white()
    };
    let size = 64;
    let positions = [Vec2::new(-0.5, 0.0), Vec2::new(0.5, 0.0)];
    let colors = [[255, 0, 0, 255], [0, 255, 0, 255]];
    let img = render_with(gpu, config, size, &unit_camera(), &positions, Some(&colors));
    // Left particle at pixel x = 16, right at 48, both at y = 32.
    let left = img.pixel(16, 32);
    let right = img.pixel(48, 32);
    assert!(
        left[0] > 240 && left[1] < 15 && left[3] == 255,
        "left {left:?}"
    );
    assert!(
        right[1] > 240 && right[0] < 15 && right[3] == 255,
        "right {right:?}"
    );
}

#[test]
fn zero_size_target_skips_the_frame() {
    let Some(gpu) = gpu() else { return };
    let mut renderer = FluidRenderer::new(&gpu.device, &gpu.queue, FORMAT, white()).unwrap();
    renderer.resize(0, 0);
    let mut p = Particles::new();
    p.spawn(Vec2::ZERO, Vec2::ZERO).unwrap();
    renderer.prepare(&gpu.queue, &p, &unit_camera()).unwrap();
    let view = create_target(
        &gpu.device,
        "1x1",
        (1, 1),
        FORMAT,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
    )
    .create_view(&Default::default());
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    renderer.render(&mut encoder, &view);
    gpu.queue.submit([encoder.finish()]);
    // And it recovers once the window has a size again.
    renderer.resize(32, 32);
    let img = draw(gpu, &mut renderer, 32);
    assert!(img.covered(16, 16));
}

#[test]
fn upload_scales_with_particles_and_buffers_are_reused() {
    let Some(gpu) = gpu() else { return };
    let mut renderer = FluidRenderer::new(&gpu.device, &gpu.queue, FORMAT, white()).unwrap();
    let uniforms = std::mem::size_of::<render::uniforms::SplatUniforms>()
        + std::mem::size_of::<render::uniforms::CompositeUniforms>();
    let mut p = Particles::new();
    for n in [0usize, 1, 1000, 3000, 10] {
        p.clear();
        p.spawn_block(
            Vec2::ZERO,
            Vec2::new(4.0, 4.0),
            4.0 / (n as f32).sqrt().max(1.0),
        )
        .unwrap();
        p.remove_where(|i, _, _| i >= n);
        renderer.prepare(&gpu.queue, &p, &unit_camera()).unwrap();
        assert_eq!(renderer.instance_count() as usize, p.len());
        assert_eq!(renderer.uploaded_bytes(), 8 * p.len() + uniforms, "n = {n}");
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let Some(gpu) = gpu() else { return };
    let bad = RenderConfig {
        radius: f32::NAN,
        ..RenderConfig::default()
    };
    assert!(matches!(
        FluidRenderer::new(&gpu.device, &gpu.queue, FORMAT, bad),
        Err(Error::InvalidParameter { name: "radius", .. })
    ));
    let mut renderer = FluidRenderer::new(&gpu.device, &gpu.queue, FORMAT, white()).unwrap();
    let camera = Camera2d {
        zoom: 0.0,
        ..Camera2d::default()
    };
    let p = Particles::new();
    assert!(matches!(
        renderer.prepare(&gpu.queue, &p, &camera),
        Err(Error::InvalidParameter { name: "zoom", .. })
    ));
    assert!(matches!(
        renderer.prepare_colored(&gpu.queue, &[Vec2::ZERO], &[], &Camera2d::default()),
        Err(Error::LengthMismatch {
            name: "colors",
            expected: 1,
            actual: 0
        })
    ));
}

/// Per-channel difference above which a pixel counts as different.
const PIXEL_TOLERANCE: u8 = golden::PIXEL_TOLERANCE;

fn compare(a: &Image, b: &Image) -> (f64, Image) {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut differ = 0;
    let mut diff = Vec::with_capacity(a.rgba.len());
    for (pa, pb) in a.rgba.chunks(4).zip(b.rgba.chunks(4)) {
        let d = pa
            .iter()
            .zip(pb)
            .map(|(x, y)| x.abs_diff(*y))
            .max()
            .unwrap();
        differ += (d > PIXEL_TOLERANCE) as usize;
        let v = d.saturating_mul(4);
        diff.extend_from_slice(&[v, v, v, 255]);
    }
    let frac = differ as f64 / (a.width * a.height) as f64;
    (
        frac,
        Image {
            width: a.width,
            height: a.height,
            rgba: diff,
        },
    )
}

fn out_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/render-tests")
}

/// The golden scene (`examples/shared/golden.rs`, shared with the web page's golden mode).
fn golden_scene(gpu: &Gpu) -> Image {
    let world = golden::world();
    let mut renderer =
        FluidRenderer::new(&gpu.device, &gpu.queue, golden::FORMAT, golden::config()).unwrap();
    renderer.resize(golden::SIZE, golden::SIZE);
    renderer
        .prepare(&gpu.queue, world.particles(), &golden::camera())
        .unwrap();
    draw(gpu, &mut renderer, golden::SIZE)
}

#[test]
fn golden_image() {
    let Some(gpu) = gpu() else { return };
    let actual = golden_scene(gpu);
    let golden_path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/dam_break.png");
    if std::env::var("SPH2D_BLESS").is_ok() {
        actual.save(&golden_path);
        eprintln!("wrote {}", golden_path.display());
        return;
    }
    let golden = Image::load(&golden_path).unwrap_or_else(|| {
        panic!(
            "missing {}: run with SPH2D_BLESS=1 to create it",
            golden_path.display()
        )
    });
    let (frac, diff) = compare(&actual, &golden);
    eprintln!(
        "{}: {:.3}% of pixels differ from the golden image",
        gpu.name,
        frac * 100.0
    );
    if frac > golden::MAX_DIFFERING {
        actual.save(&out_dir().join("dam_break.actual.png"));
        diff.save(&out_dir().join("dam_break.diff.png"));
        panic!(
            "{}: {:.2}% of pixels differ from the golden image by more than {PIXEL_TOLERANCE}; \
             see target/render-tests/dam_break.{{actual,diff}}.png. If the change is intended, \
             rerun with SPH2D_BLESS=1 and commit tests/golden/dam_break.png",
            gpu.name,
            frac * 100.0
        );
    }
}

#[test]
fn vulkan_and_gl_agree() {
    let (Some(vk), Some(gl)) = (gpu_for(wgpu::Backends::VULKAN), gpu_for(wgpu::Backends::GL))
    else {
        return;
    };
    let a = golden_scene(vk);
    let b = golden_scene(gl);
    let (frac, diff) = compare(&a, &b);
    eprintln!(
        "Vulkan vs GL: {:.3}% of pixels differ by more than {PIXEL_TOLERANCE}",
        frac * 100.0
    );
    if frac > 0.005 {
        a.save(&out_dir().join("backends.vulkan.png"));
        b.save(&out_dir().join("backends.gl.png"));
        diff.save(&out_dir().join("backends.diff.png"));
        panic!(
            "{} and {}: {:.2}% of pixels differ",
            vk.name,
            gl.name,
            frac * 100.0
        );
    }
}

#[cfg(feature = "debug-render")]
#[test]
fn shapes_cover_their_area_in_world_space() {
    let Some(gpu) = gpu() else { return };
    let size = 64;
    let mut shapes = render::ShapeRenderer::new(&gpu.device, FORMAT);
    // A 1 × 0.5 rectangle in the lower left and a circle of radius 0.25 in the upper right.
    shapes.polygon(
        &[
            Vec2::new(-0.75, -0.75),
            Vec2::new(0.25, -0.75),
            Vec2::new(0.25, -0.25),
            Vec2::new(-0.75, -0.25),
        ],
        [1.0; 4],
    );
    shapes.circle(Vec2::new(0.5, 0.5), 0.25, [1.0; 4]);
    // Bad input is skipped, not drawn and not a panic.
    shapes.circle(Vec2::new(f32::NAN, 0.0), 0.25, [1.0; 4]);
    shapes.line(Vec2::ZERO, Vec2::ZERO, 0.1, [1.0; 4]);
    shapes.polygon(&[Vec2::ZERO, Vec2::X], [1.0; 4]);
    shapes.prepare(&gpu.queue, &unit_camera()).unwrap();
    let texture = create_target(
        &gpu.device,
        "target",
        (size, size),
        FORMAT,
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
    );
    let view = texture.create_view(&Default::default());
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    // Clear first: shapes draw over what is there.
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: None,
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: &view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                store: wgpu::StoreOp::Store,
            },
        })],
        ..Default::default()
    });
    shapes.render(&mut encoder, &view);
    gpu.queue.submit([encoder.finish()]);
    let img = Image {
        width: size,
        height: size,
        rgba: read_texture_rgba8(&gpu.device, &gpu.queue, &texture).unwrap(),
    };
    // World y is up, image y is down: the rectangle is at the bottom left.
    let px = |x: f32, y: f32| {
        (
            ((x + 1.0) * 0.5 * size as f32) as u32,
            ((1.0 - y) * 0.5 * size as f32) as u32,
        )
    };
    let (x, y) = px(-0.25, -0.5);
    assert!(img.covered(x, y), "rectangle centre not drawn");
    let (x, y) = px(0.5, 0.5);
    assert!(img.covered(x, y), "circle centre not drawn");
    let (x, y) = px(-0.25, 0.5);
    assert!(!img.covered(x, y), "drawn where nothing is");
    let covered = img.rgba.chunks(4).filter(|p| p[3] >= 128).count() as f32;
    let scale = (size as f32 / 2.0).powi(2);
    let expected = (0.5 + std::f32::consts::PI * 0.0625) * scale;
    eprintln!("shapes: {covered} px covered, {expected:.0} expected");
    assert!(
        (covered - expected).abs() < 0.03 * expected,
        "{covered} px covered, {expected} expected"
    );
}

#[test]
fn each_liquid_is_drawn_in_its_own_colour() {
    use sph2d::effects::{Effects, Liquid};
    let Some(gpu) = gpu() else { return };
    let base = FluidParams::default();
    let water = Liquid::from_params(&base, [0.0, 0.2, 1.0, 1.0]);
    let oil = Liquid {
        color: [1.0, 0.8, 0.0, 1.0],
        ..water
    };
    let effects = Effects {
        liquids: Some(vec![water, oil]),
        ..Effects::default()
    };
    let mut p = Particles::new();
    let s = 0.08;
    p.spawn_block(Vec2::new(-0.9, -0.3), Vec2::new(-0.1, 0.3), s)
        .unwrap();
    p.template.kind = 1;
    p.spawn_block(Vec2::new(0.1, -0.3), Vec2::new(0.9, 0.3), s)
        .unwrap();
    let mut colors = Vec::new();
    effects.particle_colors(&p, &mut colors);
    assert_eq!(colors.len(), p.len());
    let config = RenderConfig {
        radius: 2.0 * s,
        color_mode: ColorMode::PerParticle,
        ..white()
    };
    let img = render_with(
        gpu,
        config,
        64,
        &unit_camera(),
        p.positions(),
        Some(&colors),
    );
    let (left, right) = (img.pixel(16, 32), img.pixel(48, 32));
    assert!(
        left[2] > 200 && left[0] < 40,
        "water should be blue: {left:?}"
    );
    assert!(
        right[0] > 200 && right[2] < 40,
        "oil should be yellow: {right:?}"
    );
}
