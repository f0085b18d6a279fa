//! Criterion benchmark of the metaball renderer (feature `render`): prepare, both passes
//! and GPU completion for 1k, 16k and 64k particles at 960×640, on whatever adapter wgpu
//! picks (Mesa's software lavapipe on CI machines: compare figures only with each other).
//! Also prints the bytes uploaded per frame.
//!
//! `cargo bench --features render --bench render`

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sph2d::glam::Vec2;
use sph2d::render::{create_target, Camera2d, FluidRenderer, RenderConfig};
use sph2d::Particles;

const SIZE: (u32, u32) = (960, 640);

fn device() -> Option<(wgpu::Device, wgpu::Queue, String)> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
    let adapter = pollster::block_on(instance.request_adapter(&Default::default())).ok()?;
    let info = adapter.get_info();
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        required_limits:
            wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits()),
        ..Default::default()
    }))
    .ok()?;
    Some((device, queue, format!("{} ({:?})", info.name, info.backend)))
}

/// A pool of `n` particles filling the lower half of a 3 × 2 view at two particles per
/// splat radius.
fn pool(n: usize) -> (Particles, f32) {
    let (w, h) = (3.0f32, 1.0f32);
    let spacing = (w * h / n as f32).sqrt();
    let mut p = Particles::new();
    p.spawn_block(Vec2::ZERO, Vec2::new(w, h), spacing).unwrap();
    (p, 2.0 * spacing)
}

fn render(c: &mut Criterion) {
    let Some((device, queue, name)) = device() else {
        eprintln!("render bench skipped: no wgpu adapter");
        return;
    };
    eprintln!("render bench on {name}");
    let format = wgpu::TextureFormat::Rgba8UnormSrgb;
    let target = create_target(
        &device,
        "bench target",
        SIZE,
        format,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
    );
    let view = target.create_view(&Default::default());
    let camera = Camera2d::fit(Vec2::ZERO, Vec2::new(3.0, 2.0), 1.5, 0.0).unwrap();
    let mut group = c.benchmark_group("render-960x640");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(4));
    for (n, label) in [(1_000, "1k"), (16_000, "16k"), (64_000, "64k")] {
        let (particles, radius) = pool(n);
        for scale in [1.0f32, 0.5] {
            let config = RenderConfig {
                radius,
                resolution_scale: scale,
                clear: Some([0.0, 0.0, 0.0, 1.0]),
                ..RenderConfig::default()
            };
            let mut renderer = FluidRenderer::new(&device, &queue, format, config).unwrap();
            renderer.resize(SIZE.0, SIZE.1);
            renderer.prepare(&queue, &particles, &camera).unwrap();
            eprintln!(
                "  {label} (scale {scale}): {} bytes uploaded per frame",
                renderer.uploaded_bytes()
            );
            group.throughput(Throughput::Elements(particles.len() as u64));
            group.bench_function(BenchmarkId::new(label, format!("scale{scale}")), |b| {
                b.iter(|| {
                    renderer.prepare(&queue, &particles, &camera).unwrap();
                    let mut encoder = device.create_command_encoder(&Default::default());
                    renderer.render(&mut encoder, &view);
                    queue.submit([encoder.finish()]);
                    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, render);
criterion_main!(benches);
