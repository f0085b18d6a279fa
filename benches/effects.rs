//! Criterion benchmark of each opt-in effect: one substep of a settled pool with the
//! effect on, against the same pool with every effect off, at 16k and 64k particles on one
//! thread. `cargo bench --bench effects`.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sph2d::effects::{ColorMixing, Effects, Liquid, Springs, Stickiness, Temperature};
use sph2d::FluidParams;

mod common;
use common::{settled_pool, substep_dt};

/// The scenes: a label and how to turn the effect on.
fn variants(base: &FluidParams) -> Vec<(&'static str, Effects)> {
    let water = Liquid::from_params(base, [0.1, 0.3, 0.9, 1.0]);
    let oil = Liquid {
        rest_density: 0.6 * base.rest_density,
        ..water
    };
    vec![
        ("off", Effects::default()),
        (
            "liquids",
            Effects {
                liquids: Some(vec![water, oil]),
                ..Effects::default()
            },
        ),
        (
            "temperature",
            Effects {
                temperature: Some(Temperature::default()),
                ..Effects::default()
            },
        ),
        (
            "springs",
            Effects {
                springs: Some(Springs::default()),
                ..Effects::default()
            },
        ),
        (
            "stickiness",
            Effects {
                stickiness: Some(Stickiness::default()),
                ..Effects::default()
            },
        ),
        (
            "color-mixing",
            Effects {
                color_mixing: Some(ColorMixing::default()),
                ..Effects::default()
            },
        ),
        (
            "all",
            Effects {
                liquids: Some(vec![water, oil]),
                temperature: Some(Temperature::default()),
                springs: Some(Springs::default()),
                stickiness: Some(Stickiness::default()),
                color_mixing: Some(ColorMixing::default()),
            },
        ),
    ]
}

fn effects(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut group = c.benchmark_group("effects");
    group.sample_size(10).warm_up_time(Duration::from_secs(1));
    for (n, label) in [(16_000, "16k"), (64_000, "64k")] {
        let settled = pool.install(|| settled_pool(n));
        group.throughput(Throughput::Elements(settled.particles().len() as u64));
        for (name, effects) in variants(settled.params()) {
            let mut w = settled.clone();
            w.set_params(FluidParams {
                effects,
                ..w.params().clone()
            })
            .unwrap();
            // Every other particle is the second liquid.
            if w.params().effects.liquids.is_some() {
                for (i, k) in w.particles_mut().kinds_mut().iter_mut().enumerate() {
                    *k = (i % 2) as u8;
                }
            }
            // Two colours in stripes, for the mixing to blend.
            if w.params().effects.color_mixing.is_some() {
                for (i, c) in w.particles_mut().colors_mut().iter_mut().enumerate() {
                    *c = if (i / 64) % 2 == 0 {
                        [255, 0, 0, 255]
                    } else {
                        [0, 0, 255, 255]
                    };
                }
            }
            // Let springs form and temperatures exist before measuring.
            pool.install(|| w.step(substep_dt()).unwrap());
            group.bench_function(BenchmarkId::new(label, name), |b| {
                pool.install(|| b.iter(|| w.step(substep_dt()).map(|_| ()).unwrap()))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, effects);
criterion_main!(benches);
