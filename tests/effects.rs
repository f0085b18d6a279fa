//! The opt-in effects: each one's behaviour, switching on and off mid-run, combinations,
//! bad parameters, and that an effect that is off allocates nothing.

use sph2d::effects::{
    ColorMixing, Drain, Effects, Emitter, EmitterShape, Liquid, Springs, Stickiness, Temperature,
};
use sph2d::glam::Vec2;
use sph2d::{Container, Error, FluidParams, FluidWorld, HalfPlane};

const DT: f32 = 1.0 / 60.0;

fn tank(w: f32, h: f32) -> Container {
    Container::aabb(Vec2::ZERO, Vec2::new(w, h))
        .unwrap()
        .with_friction(0.2)
        .unwrap()
}

fn run(world: &mut FluidWorld, frames: usize) {
    for _ in 0..frames {
        world.step(DT).unwrap();
        assert!(world.particles().positions().iter().all(|p| p.is_finite()));
    }
}

/// Width / height of the bounding box of `points`.
fn aspect(points: &[Vec2]) -> f32 {
    let (lo, hi) = points.iter().fold(
        (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    (hi.x - lo.x) / (hi.y - lo.y)
}

/// A 0.4 m square blob dropped from 0.3 m onto the floor, with the given springs.
fn dropped_blob(springs: Option<Springs>) -> FluidWorld {
    let params = FluidParams {
        effects: Effects {
            springs,
            ..Effects::default()
        },
        ..FluidParams::default()
    };
    let s = params.rest_spacing();
    let mut w = FluidWorld::new(params, tank(2.0, 2.0)).unwrap();
    w.particles_mut()
        .spawn_block(Vec2::new(0.8, 0.3), Vec2::new(1.2, 0.7), s)
        .unwrap();
    w
}

#[test]
fn jelly_wobbles_back_to_its_shape() {
    let mut jelly = dropped_blob(Some(Springs::default()));
    let mut water = dropped_blob(None);
    // Springs form at the first step, at the lattice distances.
    jelly.step(DT).unwrap();
    assert!(jelly.particles().spring_count() > 5 * jelly.particles().len());
    let mut min_aspect = f32::MAX;
    for _ in 0..180 {
        jelly.step(DT).unwrap();
        min_aspect = min_aspect.min(aspect(jelly.particles().positions()));
    }
    run(&mut water, 180);
    let a_jelly = aspect(jelly.particles().positions());
    let a_water = aspect(water.particles().positions());
    eprintln!("aspect after 3 s: jelly {a_jelly:.2}, water {a_water:.2} (started 1.0)");
    // The water spreads into a puddle; the jelly lands, squashes and returns to a square.
    assert!(a_water > 4.0, "water should spread: {a_water}");
    assert!(
        (a_jelly - 1.0).abs() < 0.25,
        "jelly lost its shape: {a_jelly}"
    );
    assert!(jelly.particles().positions().iter().all(|p| p.y >= 0.0));
}

#[test]
fn plastic_dough_keeps_a_dent() {
    let springs = |plasticity| Springs {
        plasticity,
        yield_ratio: 0.05,
        ..Springs::default()
    };
    let dent_depth = |plasticity: f32| {
        let mut w = dropped_blob(Some(springs(plasticity)));
        w.particles_mut()
            .positions_mut()
            .iter_mut()
            .for_each(|p| p.y -= 0.3);
        run(&mut w, 30);
        // Press the middle of the top down hard for a moment.
        let top = w
            .particles()
            .positions()
            .iter()
            .map(|p| p.y)
            .fold(0.0, f32::max);
        for _ in 0..6 {
            let pos = w.particles().positions().to_vec();
            for (v, p) in w.particles_mut().velocities_mut().iter_mut().zip(pos) {
                if (p.x - 1.0).abs() < 0.08 && p.y > top - 0.15 {
                    *v = Vec2::new(0.0, -2.0);
                }
            }
            w.step(DT).unwrap();
        }
        run(&mut w, 120);
        let pos = w.particles().positions();
        let height = |x0: f32| {
            pos.iter()
                .filter(|p| (p.x - x0).abs() < 0.04)
                .map(|p| p.y)
                .fold(0.0, f32::max)
        };
        0.5 * (height(0.88) + height(1.12)) - height(1.0)
    };
    let jelly = dent_depth(0.0);
    let dough = dent_depth(60.0);
    eprintln!("dent after 2 s: jelly {jelly:.3} m, dough {dough:.3} m");
    // Measured: dough 0.021 m and jelly −0.001 m at 6 substeps of 2 iterations, dough
    // 0.018 m and jelly −0.001 m at the defaults of 4 × 3 (the same press in fewer, longer
    // substeps), dough 0.0136 m and jelly −0.001 m with the carried incompressibility
    // pressure (`step::PRESSURE_CARRY`).
    assert!(dough > 0.01, "dough should keep a dent: {dough}");
    assert!(dough > jelly + 0.01, "dough {dough} vs jelly {jelly}");
}

/// The thesis' scene: oil poured into water rises to the surface. A blob of oil (rest
/// density 0.55 of the water's) starts at the bottom of a pool.
#[test]
fn oil_rises_through_water_and_separates_into_layers() {
    let base = FluidParams::default();
    let water = Liquid::from_params(&base, [0.1, 0.3, 0.9, 1.0]);
    let oil = Liquid {
        rest_density: 0.55 * base.rest_density,
        color: [0.9, 0.7, 0.1, 1.0],
        ..water
    };
    let params = FluidParams {
        effects: Effects {
            liquids: Some(vec![water, oil]),
            ..Effects::default()
        },
        ..base
    };
    let s = params.rest_spacing();
    let mut w = FluidWorld::new(params, tank(1.0, 2.0)).unwrap();
    w.particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(1.0, 0.6), s)
        .unwrap();
    let pos = w.particles().positions().to_vec();
    for (k, p) in w.particles_mut().kinds_mut().iter_mut().zip(pos) {
        if (p - Vec2::new(0.5, 0.15)).length() < 0.15 {
            *k = 1;
        }
    }
    let heights = |w: &FluidWorld, kind: u8| -> Vec<f32> {
        let p = w.particles();
        let mut ys: Vec<f32> = p
            .positions()
            .iter()
            .zip(p.kinds().unwrap())
            .filter(|(_, k)| **k == kind)
            .map(|(x, _)| x.y)
            .collect();
        ys.sort_by(f32::total_cmp);
        ys
    };
    let mean = |ys: &[f32]| ys.iter().sum::<f32>() / ys.len() as f32;
    assert!(mean(&heights(&w, 1)) < mean(&heights(&w, 0)));
    run(&mut w, 600);
    let (oil, water) = (heights(&w, 1), heights(&w, 0));
    let water_median = water[water.len() / 2];
    let above = oil.iter().filter(|&&y| y > water_median).count() as f32 / oil.len() as f32;
    eprintln!(
        "after 10 s: mean oil height {:.3} m, water {:.3} m; {:.0}% of the oil above the water's median height",
        mean(&oil),
        mean(&water),
        100.0 * above
    );
    assert!(
        mean(&oil) > mean(&water) + 0.1,
        "oil should rise to the top"
    );
    // 85% measured: a few oil particles stay caught between water particles.
    assert!(
        above > 0.8,
        "the oil should form a layer above the water: {above}"
    );
}

fn heat_scene(diffusivity: f32) -> FluidWorld {
    let params = FluidParams {
        effects: Effects {
            temperature: Some(Temperature {
                diffusivity,
                expansion: 0.004,
                ..Temperature::default()
            }),
            ..Effects::default()
        },
        ..FluidParams::default()
    };
    let s = params.rest_spacing();
    let mut w = FluidWorld::new(params, tank(1.2, 2.0)).unwrap();
    w.particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(1.2, 0.8), s)
        .unwrap();
    run(&mut w, 60);
    // Heat a blob at the bottom centre by 100 K.
    let pos = w.particles().positions().to_vec();
    for (t, p) in w.particles_mut().temperatures_mut().iter_mut().zip(pos) {
        if (p - Vec2::new(0.6, 0.15)).length() < 0.12 {
            *t += 100.0;
        }
    }
    w
}

#[test]
fn heat_diffusion_conserves_total_heat() {
    let mut w = heat_scene(5.0);
    let total = |w: &FluidWorld| {
        w.particles()
            .temperatures()
            .unwrap()
            .iter()
            .map(|&t| t as f64)
            .sum::<f64>()
    };
    let before = total(&w);
    let spread = |w: &FluidWorld| {
        let t = w.particles().temperatures().unwrap();
        t.iter().copied().fold(f32::MIN, f32::max) - t.iter().copied().fold(f32::MAX, f32::min)
    };
    let spread0 = spread(&w);
    run(&mut w, 300);
    let after = total(&w);
    let rel = ((after - before) / before).abs();
    eprintln!(
        "total heat drift over 300 frames: {rel:.2e}; spread {spread0:.1} K -> {:.1} K",
        spread(&w)
    );
    assert!(rel < 1e-5, "heat not conserved: {rel}");
    assert!(spread(&w) < 0.5 * spread0, "heat did not diffuse");
}

#[test]
fn a_hot_blob_rises() {
    let mut w = heat_scene(0.05);
    let hot_height = |w: &FluidWorld| {
        let p = w.particles();
        let (sum, n) = p
            .positions()
            .iter()
            .zip(p.temperatures().unwrap())
            .filter(|(_, t)| **t > 330.0)
            .fold((0.0, 0), |(s, n), (x, _)| (s + x.y, n + 1));
        sum / n.max(1) as f32
    };
    let start = hot_height(&w);
    run(&mut w, 300);
    let end = hot_height(&w);
    eprintln!("hot blob mean height: {start:.3} m -> {end:.3} m");
    assert!(
        end > start + 0.1,
        "hot liquid should rise: {start} -> {end}"
    );
}

#[test]
fn stickiness_holds_liquid_to_the_ceiling() {
    let on_ceiling = |stickiness: Option<Stickiness>| {
        let params = FluidParams {
            effects: Effects {
                stickiness,
                ..Effects::default()
            },
            ..FluidParams::default()
        };
        let s = params.rest_spacing();
        let mut w = FluidWorld::new(params, tank(1.0, 1.0)).unwrap();
        // A thin film under the ceiling.
        w.particles_mut()
            .spawn_block(Vec2::new(0.2, 1.0 - 2.0 * s), Vec2::new(0.8, 1.0), s)
            .unwrap();
        run(&mut w, 60);
        w.particles()
            .positions()
            .iter()
            .filter(|p| p.y > 0.9)
            .count()
    };
    let free = on_ceiling(None);
    let sticky = on_ceiling(Some(Stickiness::default()));
    eprintln!("particles still at the ceiling after 1 s: {free} without, {sticky} with stickiness");
    // A ceiling mirrors none of the liquid's tension unless the liquid is sticky (see
    // `step::WallSamples::tension_share`): without stickiness the whole film falls (it kept
    // 3 of 28 while ceilings mirrored the tension); stickiness holds most of it (20).
    assert!(free <= 1, "{free} particles cling without stickiness");
    assert!(
        sticky > 10 && sticky >= 4 * free,
        "{sticky} with, {free} without"
    );
}

#[test]
fn lifetimes_expire_and_are_reported() {
    let mut w = FluidWorld::new(FluidParams::default(), tank(1.0, 1.0)).unwrap();
    let s = w.params().rest_spacing();
    w.particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(0.3, 0.3), s)
        .unwrap();
    let forever = w.particles().len();
    w.particles_mut().template.lifetime = 0.5;
    w.particles_mut()
        .spawn_block(Vec2::new(0.5, 0.0), Vec2::new(0.8, 0.3), s)
        .unwrap();
    let mortal = w.particles().len() - forever;
    let mut expired = 0;
    for _ in 0..60 {
        expired += w.step(DT).unwrap().expired;
    }
    assert_eq!(expired, mortal);
    assert_eq!(w.particles().len(), forever);
    w.particles_mut().template.lifetime = 0.0;
    assert!(matches!(
        w.particles_mut().spawn(Vec2::splat(0.5), Vec2::ZERO),
        Err(Error::InvalidParameter {
            name: "template.lifetime",
            ..
        })
    ));
}

#[test]
fn emitters_spawn_at_their_rate_and_refuse_dense_spots() {
    // A 0.5 m segment has 12 slots a spacing apart; at 1 m/s it can place about
    // 12 / (0.039 s/m) = 300 particles a second at rest spacing.
    let mut w = FluidWorld::new(FluidParams::default(), tank(2.0, 2.0)).unwrap();
    w.add_emitter(
        Emitter::new(
            EmitterShape::Segment(Vec2::new(0.5, 1.5), Vec2::new(1.0, 1.5)),
            Vec2::new(0.0, -1.0),
            240.0,
        )
        .unwrap(),
    )
    .unwrap();
    let (mut emitted, mut skipped) = (0, 0);
    for _ in 0..60 {
        let s = w.step(DT).unwrap();
        emitted += s.emitted;
        skipped += s.emit_skipped;
    }
    assert!(
        (emitted + skipped).abs_diff(240) <= 1,
        "{emitted} + {skipped}"
    );
    assert_eq!(w.particles().len(), emitted);
    assert!(
        emitted > 225,
        "a free emitter should place nearly all: {emitted}"
    );
    // Buried in a pool, the emitter refuses to add pressure.
    let mut w = FluidWorld::new(FluidParams::default(), tank(1.0, 1.0)).unwrap();
    let s = w.params().rest_spacing();
    w.particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(1.0, 0.6), s)
        .unwrap();
    run(&mut w, 30);
    let n = w.particles().len();
    w.add_emitter(
        Emitter::new(EmitterShape::Point(Vec2::new(0.5, 0.2)), Vec2::ZERO, 300.0).unwrap(),
    )
    .unwrap();
    let mut skipped = 0;
    for _ in 0..30 {
        skipped += w.step(DT).unwrap().emit_skipped;
    }
    assert!(skipped >= 140, "a buried emitter should skip: {skipped}");
    assert!(w.particles().len() < n + 10);
    assert!(Emitter::new(EmitterShape::Point(Vec2::ZERO), Vec2::ZERO, -1.0).is_err());
    assert!(Emitter::new(EmitterShape::Point(Vec2::NAN), Vec2::ZERO, 1.0).is_err());
}

#[test]
fn drains_remove_and_count() {
    let mut w = FluidWorld::new(FluidParams::default(), tank(2.0, 1.0)).unwrap();
    let s = w.params().rest_spacing();
    w.particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(0.5, 0.8), s)
        .unwrap();
    let n = w.particles().len();
    w.add_drain(Drain::new(Vec2::new(1.6, 0.0), Vec2::new(2.0, 1.0)).unwrap());
    let mut drained = 0;
    for _ in 0..300 {
        drained += w.step(DT).unwrap().drained;
    }
    assert!(drained > 0);
    assert_eq!(w.particles().len() + drained, n);
    assert!(Drain::new(Vec2::ONE, Vec2::ZERO).is_err());
}

#[test]
fn effects_that_are_off_allocate_nothing() {
    let mut w = FluidWorld::new(FluidParams::default(), tank(1.0, 1.0)).unwrap();
    let s = w.params().rest_spacing();
    w.particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(0.5, 0.5), s)
        .unwrap();
    run(&mut w, 10);
    let p = w.particles();
    assert_eq!(p.attribute_bytes(), 0);
    assert!(p.kinds().is_none() && p.temperatures().is_none() && p.colors().is_none());
    assert!(p.lives().is_none() && p.tags().is_none());
    assert_eq!(p.spring_count(), 0);
}

#[test]
fn switching_effects_mid_run_and_combining_them_is_safe() {
    let base = FluidParams::default();
    let water = Liquid::from_params(&base, [0.1, 0.3, 0.9, 1.0]);
    let honey = Liquid {
        viscosity_linear: 50.0,
        viscosity_quadratic: 0.0,
        rest_density: 1.2 * base.rest_density,
        ..water
    };
    let all = Effects {
        liquids: Some(vec![water, honey]),
        temperature: Some(Temperature::default()),
        springs: Some(Springs {
            kind: Some(1),
            plasticity: 2.0,
            ..Springs::default()
        }),
        stickiness: Some(Stickiness::default()),
        color_mixing: Some(ColorMixing::default()),
    };
    let s = base.rest_spacing();
    let walls = tank(1.5, 1.5)
        .with_half_plane(HalfPlane::new(Vec2::new(0.0, 0.3), Vec2::new(1.0, 1.0)).unwrap());
    let mut w = FluidWorld::new(base.clone(), walls).unwrap();
    w.particles_mut()
        .spawn_block(Vec2::new(0.3, 0.3), Vec2::new(0.9, 0.9), s)
        .unwrap();
    w.particles_mut().template.kind = 1;
    w.particles_mut().template.temperature = 350.0;
    w.particles_mut().template.color = [200, 120, 20, 255];
    w.particles_mut().template.tag = 7;
    w.particles_mut()
        .spawn_block(Vec2::new(0.3, 0.9), Vec2::new(0.9, 1.3), s)
        .unwrap();
    let n = w.particles().len();
    for frame in 0..240 {
        let on = (frame / 20) % 2 == 0;
        let mut p = base.clone();
        if on {
            p.effects = all.clone();
        } else if frame % 40 == 25 {
            p.effects.springs = all.springs;
        }
        w.set_params(p).unwrap();
        w.step(DT).unwrap();
        let pt = w.particles();
        assert!(
            pt.positions().iter().all(|x| x.is_finite()),
            "frame {frame}"
        );
        assert!(pt.temperatures().unwrap().iter().all(|t| t.is_finite()));
        assert_eq!(pt.len(), n);
        if !on && frame % 40 != 25 {
            assert_eq!(pt.spring_count(), 0, "springs must be freed when off");
        }
    }
    let p = w.particles();
    assert_eq!(
        p.tags().unwrap().iter().filter(|&&t| t == 7).count(),
        p.kinds().unwrap().iter().filter(|&&k| k == 1).count()
    );
}

#[test]
fn bad_effect_parameters_are_errors() {
    let with = |effects: Effects| FluidParams {
        effects,
        ..FluidParams::default()
    };
    let bad = [
        with(Effects {
            springs: Some(Springs {
                stiffness: -1.0,
                ..Springs::default()
            }),
            ..Effects::default()
        }),
        with(Effects {
            springs: Some(Springs {
                yield_ratio: 1.0,
                ..Springs::default()
            }),
            ..Effects::default()
        }),
        with(Effects {
            springs: Some(Springs {
                plasticity: f32::NAN,
                ..Springs::default()
            }),
            ..Effects::default()
        }),
        with(Effects {
            liquids: Some(vec![]),
            ..Effects::default()
        }),
        with(Effects {
            liquids: Some(vec![Liquid {
                rest_density: 0.0,
                ..Liquid::from_params(&FluidParams::default(), [1.0; 4])
            }]),
            ..Effects::default()
        }),
        with(Effects {
            temperature: Some(Temperature {
                expansion: -0.1,
                ..Temperature::default()
            }),
            ..Effects::default()
        }),
        with(Effects {
            stickiness: Some(Stickiness {
                distance: 0.0,
                ..Stickiness::default()
            }),
            ..Effects::default()
        }),
    ];
    for p in bad {
        let e = p.validate().unwrap_err();
        assert!(matches!(e, Error::InvalidParameter { .. }), "{e}");
        assert!(FluidWorld::new(p, tank(1.0, 1.0)).is_err());
    }
}

/// Regression (review): an emitter made invalid through `emitters_mut` used to turn its
/// carried fraction into NaN and stay silent for good.
#[test]
fn an_emitter_made_invalid_emits_nothing_and_recovers() {
    let mut w = FluidWorld::new(FluidParams::default(), tank(2.0, 2.0)).unwrap();
    w.add_emitter(
        Emitter::new(
            EmitterShape::Point(Vec2::new(1.0, 1.5)),
            Vec2::new(0.0, -1.0),
            60.0,
        )
        .unwrap(),
    )
    .unwrap();
    w.emitters_mut()[0].rate = f32::NAN;
    for _ in 0..10 {
        let s = w.step(DT).unwrap();
        assert_eq!(s.emitted, 0);
    }
    w.emitters_mut()[0].rate = 60.0;
    let mut emitted = 0;
    for _ in 0..30 {
        emitted += w.step(DT).unwrap().emitted;
    }
    assert!(emitted >= 25, "{emitted}");
    // Beyond the state range: refused up front, not at spawn time.
    assert!(Emitter::new(EmitterShape::Point(Vec2::splat(1e13)), Vec2::ZERO, 1.0).is_err());
}

#[test]
fn springs_born_at_h_need_plasticity() {
    let bad = Springs {
        rest: sph2d::effects::SpringRest::InteractionRadius,
        plasticity: 0.0,
        ..Springs::default()
    };
    assert!(bad.validate().is_err());
    let ok = Springs {
        plasticity: 1.0,
        ..bad
    };
    ok.validate().unwrap();
}

/// A pool 2 m wide: the left half red, the right half blue, with colour mixing at `mixing`.
fn two_colours(mixing: Option<ColorMixing>) -> FluidWorld {
    let mut params = FluidParams::default();
    params.effects.color_mixing = mixing;
    let s = params.rest_spacing();
    let mut world = FluidWorld::new(params, tank(2.0, 1.0)).unwrap();
    let p = world.particles_mut();
    p.template.color = [255, 0, 0, 255];
    p.spawn_block(Vec2::ZERO, Vec2::new(1.0, 0.3), s).unwrap();
    p.template.color = [0, 0, 255, 255];
    p.spawn_block(Vec2::new(1.0, 0.0), Vec2::new(2.0, 0.3), s)
        .unwrap();
    world
}

fn channel_sums(world: &FluidWorld) -> [u64; 4] {
    let mut sum = [0u64; 4];
    for c in world.particles().colors().unwrap() {
        for k in 0..4 {
            sum[k] += c[k] as u64;
        }
    }
    sum
}

#[test]
fn touching_colours_blend_and_the_total_is_kept() {
    let mut world = two_colours(Some(ColorMixing { rate: 4.0 }));
    let before = channel_sums(&world);
    run(&mut world, 120);
    let p = world.particles();
    let (pos, col) = (p.positions(), p.colors().unwrap());
    // At the interface both colours are present; far from it each side keeps its own.
    let mixed = (0..p.len())
        .filter(|&i| (pos[i].x - 1.0).abs() < 0.05)
        .filter(|&i| col[i][0] > 40 && col[i][2] > 40)
        .count();
    assert!(mixed > 5, "{mixed} mixed particles at the interface");
    let far_red = (0..p.len())
        .filter(|&i| pos[i].x < 0.3)
        .all(|i| col[i][0] > 200 && col[i][2] < 55);
    assert!(far_red, "the far left should stay red");
    // Antisymmetric pair terms: the totals move only by rounding.
    let after = channel_sums(&world);
    for k in 0..3 {
        let (b, a) = (before[k] as f64, after[k] as f64);
        assert!(
            (a - b).abs() <= 0.01 * b.max(1.0),
            "channel {k}: {b} -> {a}"
        );
    }
    assert_eq!(after[3], before[3], "equal alphas stay equal");
}

#[test]
fn colours_do_not_mix_without_the_effect_or_at_rate_zero() {
    for mixing in [None, Some(ColorMixing { rate: 0.0 })] {
        let mut world = two_colours(mixing);
        let before = world.particles().colors().unwrap().to_vec();
        let tags: Vec<bool> = before.iter().map(|c| c[0] == 255).collect();
        run(&mut world, 30);
        // The same multiset of colours (particles may reorder, colours follow them).
        let reds = world
            .particles()
            .colors()
            .unwrap()
            .iter()
            .filter(|c| **c == [255, 0, 0, 255]);
        assert_eq!(
            reds.count(),
            tags.iter().filter(|t| **t).count(),
            "{mixing:?}"
        );
        let mut others = world.particles().colors().unwrap().iter();
        assert!(others.all(|c| *c == [255, 0, 0, 255] || *c == [0, 0, 255, 255]));
    }
}

#[test]
fn colour_mixing_is_the_same_on_any_thread_count() {
    let run_on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut world = two_colours(Some(ColorMixing::default()));
            run(&mut world, 40);
            world.particles().colors().unwrap().to_vec()
        })
    };
    assert_eq!(run_on(1), run_on(2));
    let bad = ColorMixing { rate: -1.0 };
    assert!(bad.validate().is_err());
}

#[test]
fn touching_colours_meet_in_the_middle() {
    // Changes of less than a colour level a frame still add up (stochastic rounding).
    let mut params = FluidParams::default();
    params.effects.color_mixing = Some(ColorMixing { rate: 2.0 });
    let s = params.rest_spacing();
    let mut world = FluidWorld::new(params, tank(0.4, 0.4)).unwrap();
    let p = world.particles_mut();
    p.template.color = [255, 0, 0, 255];
    p.spawn_block(Vec2::ZERO, Vec2::new(0.2, 0.15), s).unwrap();
    p.template.color = [0, 0, 255, 255];
    p.spawn_block(Vec2::new(0.2, 0.0), Vec2::new(0.4, 0.15), s)
        .unwrap();
    run(&mut world, 900);
    let reds: Vec<u8> = world
        .particles()
        .colors()
        .unwrap()
        .iter()
        .map(|c| c[0])
        .collect();
    let (lo, hi) = (reds.iter().min().unwrap(), reds.iter().max().unwrap());
    assert!(hi - lo < 60, "red levels still span {lo}..{hi}");
    let mean = reds.iter().map(|&r| r as f32).sum::<f32>() / reds.len() as f32;
    eprintln!("red levels {lo}..{hi}, mean {mean}");
    // The rounding is salted with the frame: salted by the position alone, a resting
    // particle rounded the same way every frame and the mean drifted to 110.
    assert!((mean - 127.5).abs() < 15.0, "mean red {mean}");
}
