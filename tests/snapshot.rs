//! Save and load (feature `serde`): a loaded world continues bitwise as the saved one, with
//! every effect and column in use, mid-flow and at rest; bad saved data is an error, never a
//! panic.
#![cfg(feature = "serde")]

mod common;

use sph2d::effects::{Drain, Emitter, EmitterShape, Liquid, Springs, Stickiness, Temperature};
use sph2d::glam::Vec2;
use sph2d::{FluidParams, FluidWorld};

fn save(world: &FluidWorld) -> String {
    serde_json::to_string(world).unwrap()
}

fn load(text: &str) -> Result<FluidWorld, serde_json::Error> {
    serde_json::from_str(text)
}

/// Steps `world` `frames` frames, saves it, loads the copy, steps both `frames` more and
/// asserts the same state hash.
fn continues_bitwise(mut world: FluidWorld, frames: usize) {
    for _ in 0..frames {
        world.step(1.0 / 60.0).unwrap();
    }
    let mut copy = load(&save(&world)).unwrap();
    assert_eq!(
        copy.particles().state_hash(),
        world.particles().state_hash()
    );
    for f in 0..frames {
        world.step(1.0 / 60.0).unwrap();
        copy.step(1.0 / 60.0).unwrap();
        assert_eq!(
            copy.particles().state_hash(),
            world.particles().state_hash(),
            "diverged {f} frames after loading"
        );
    }
    assert_eq!(copy.particles().len(), world.particles().len());
}

#[test]
fn a_loaded_dam_break_continues_bitwise() {
    // Mid-flow: the lists are rebuilt every substep.
    continues_bitwise(common::dam_break(FluidParams::default(), 1.0), 60);
}

#[test]
fn a_loaded_resting_pool_continues_bitwise() {
    // At rest the lists are reused across substeps and frames: the loaded world must
    // rebuild the very lists the saved one keeps.
    let mut pool = common::still_pool(FluidParams::default(), 2.0, 0.5, 1.0);
    for _ in 0..120 {
        pool.step(1.0 / 60.0).unwrap();
    }
    let rebuilds: u32 = (0..4)
        .map(|_| pool.step(1.0 / 60.0).unwrap().neighbor_rebuilds)
        .sum();
    assert!(
        rebuilds < 8,
        "the pool should reuse its lists ({rebuilds} rebuilds)"
    );
    continues_bitwise(pool, 40);
}

#[test]
fn a_loaded_world_with_every_effect_continues_bitwise() {
    let mut params = FluidParams::default();
    params.effects.liquids = Some(vec![
        Liquid::from_params(&params, [0.2, 0.4, 1.0, 1.0]),
        Liquid {
            rest_density: 2.4,
            ..Liquid::from_params(&params, [1.0, 0.5, 0.1, 1.0])
        },
    ]);
    params.effects.temperature = Some(Temperature::default());
    params.effects.springs = Some(Springs::default());
    params.effects.stickiness = Some(Stickiness::default());
    let mut world = common::dam_break(params, 0.8);
    let n = world.particles().len();
    {
        let p = world.particles_mut();
        for (i, k) in p.kinds_mut().iter_mut().enumerate() {
            *k = (i % 2) as u8;
        }
        for (i, t) in p.temperatures_mut().iter_mut().enumerate() {
            *t = 280.0 + (i % 40) as f32;
        }
        for (i, t) in p.tags_mut().iter_mut().enumerate() {
            *t = i as u32;
        }
        p.colors_mut()[0] = [1, 2, 3, 4];
        p.user_data_mut()[1] = u64::MAX;
        p.handle(3).unwrap();
        p.template.lifetime = 1.5;
        p.template.kind = 1;
    }
    assert_eq!(world.particles().len(), n);
    let jet = EmitterShape::Segment(Vec2::new(1.5, 1.6), Vec2::new(1.7, 1.6));
    world
        .add_emitter(Emitter::new(jet, Vec2::new(0.0, -1.0), 200.0).unwrap())
        .unwrap();
    world.add_drain(Drain::new(Vec2::new(3.0, 0.0), Vec2::new(3.2, 0.2)).unwrap());
    let tracked = world.particles_mut().handle(10).unwrap();
    let mut copy = load(&save(&world)).unwrap();
    assert_eq!(copy.particles().index_of(tracked), Some(10));
    assert_eq!(copy.particles().user_data().unwrap()[1], u64::MAX);
    copy.step(1.0 / 60.0).unwrap();
    continues_bitwise(world, 60);
}

/// A file of the first format (no carried pressure) still loads, and the world goes on
/// from it as it would from a pressure of zero: close to the saved world, not bitwise.
#[test]
fn a_version_1_file_loads_without_carried_pressure() {
    let mut old = saved_value();
    old["version"] = 1.into();
    let carried = old["particles"]
        .as_object_mut()
        .unwrap()
        .remove("carried_pressure")
        .unwrap();
    assert!(
        carried
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p.as_f64() != Some(0.0)),
        "the case needs a pressure to lose"
    );
    let mut loaded: FluidWorld = serde_json::from_value(old).unwrap();
    let mut saved: FluidWorld = serde_json::from_value(saved_value()).unwrap();
    for _ in 0..30 {
        loaded.step(1.0 / 60.0).unwrap();
        saved.step(1.0 / 60.0).unwrap();
    }
    let (a, b) = (
        loaded.particles().positions(),
        saved.particles().positions(),
    );
    assert_eq!(a.len(), b.len());
    let worst = a
        .iter()
        .zip(b)
        .map(|(x, y)| x.distance(*y))
        .fold(0.0, f32::max);
    assert!(worst > 0.0, "a lost pressure must change something");
    assert!(worst < 0.5, "moved {worst} m from the saved world's path");
}

/// The walls' drag is saved (a world whose floor slows its surge continues bitwise), and a
/// file of version 2, written before the drag existed, loads with walls without drag.
#[test]
fn the_walls_drag_is_saved_and_a_version_2_file_loads_without_it() {
    let mut world = common::dam_break(FluidParams::default(), 0.6);
    let rough = world.container().clone().with_drag(0.02).unwrap();
    world.set_container(rough).unwrap();
    let copy = load(&save(&world)).unwrap();
    assert_eq!(copy.container().drag(), 0.02);
    let mut old = serde_json::to_value(&world).unwrap();
    continues_bitwise(world, 30);

    // The same file as version 2 wrote it: no drag, which loads as none (not as the 0.02
    // this world had).
    old["version"] = 2.into();
    let drag = old["container"].as_object_mut().unwrap().remove("drag");
    assert_eq!(drag.and_then(|d| d.as_f64()), Some(0.02f32 as f64));
    let loaded: FluidWorld = serde_json::from_value(old).unwrap();
    assert_eq!(loaded.container().drag(), 0.0);
}

/// A way to corrupt saved data.
type Corruption = Box<dyn Fn(&mut serde_json::Value)>;

/// The saved JSON of a small dam break, as a value to corrupt.
fn saved_value() -> serde_json::Value {
    let mut world = common::dam_break(FluidParams::default(), 0.4);
    world.step(1.0 / 60.0).unwrap();
    serde_json::to_value(&world).unwrap()
}

#[test]
fn bad_saved_data_is_an_error() {
    let good = saved_value();
    assert!(serde_json::from_value::<FluidWorld>(good.clone()).is_ok());
    let n = good["particles"]["pos"].as_array().unwrap().len();
    let cases: Vec<(&str, Corruption)> = vec![
        ("version", Box::new(|v| v["version"] = 4.into())),
        ("version 0", Box::new(|v| v["version"] = 0.into())),
        (
            "negative drag",
            Box::new(|v| v["container"]["drag"] = serde_json::json!(-0.1)),
        ),
        (
            "short carried pressure",
            Box::new(|v| {
                v["particles"]["carried_pressure"]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            }),
        ),
        (
            "negative carried pressure",
            Box::new(|v| v["particles"]["carried_pressure"][0] = serde_json::json!(-1.0)),
        ),
        (
            "a current file without carried pressure",
            Box::new(|v| {
                v["particles"]
                    .as_object_mut()
                    .unwrap()
                    .remove("carried_pressure");
            }),
        ),
        (
            "short column",
            Box::new(|v| {
                v["particles"]["vel"].as_array_mut().unwrap().pop();
            }),
        ),
        (
            "huge position",
            Box::new(|v| v["particles"]["pos"][0] = serde_json::json!([1e30, 0.0])),
        ),
        (
            "NaN as null",
            Box::new(|v| v["particles"]["vel"][3] = serde_json::json!([null, 0.0])),
        ),
        (
            "non-unit wall normal",
            Box::new(|v| v["container"]["planes"][0]["normal"] = serde_json::json!([0.0, 10.0])),
        ),
        (
            "friction",
            Box::new(|v| v["container"]["friction"] = serde_json::json!(-1.0)),
        ),
        (
            "rest density",
            Box::new(|v| v["params"]["rest_density"] = serde_json::json!(-2.0)),
        ),
        (
            "substeps",
            Box::new(|v| v["params"]["substeps"] = serde_json::json!(0)),
        ),
        (
            "list positions",
            Box::new(|v| {
                v["lists"]["positions"].as_array_mut().unwrap().pop();
            }),
        ),
        (
            "list skin",
            Box::new(|v| v["lists"]["skin"] = serde_json::json!(7.0)),
        ),
        (
            "spring to a missing particle",
            Box::new(move |v| {
                v["particles"]["springs"] = serde_json::json!([[[0, n + 5]], [0.1]]);
            }),
        ),
        (
            "springs out of order",
            Box::new(|v| {
                v["particles"]["springs"] = serde_json::json!([[[2, 3], [0, 1]], [0.1, 0.1]]);
            }),
        ),
        (
            "spring rest lengths",
            Box::new(|v| v["particles"]["springs"] = serde_json::json!([[[0, 1]], []])),
        ),
        (
            "handle table",
            Box::new(|v| v["particles"]["handles"] = serde_json::json!([[0, 0], [0], []])),
        ),
        (
            "tag column",
            Box::new(|v| v["particles"]["tag"] = serde_json::json!([1, 2])),
        ),
        (
            "emitter rate",
            Box::new(|v| {
                v["emitters"] = serde_json::json!([{
                    "shape": {"Point": [0.5, 0.5]}, "velocity": [0.0, 0.0], "rate": -5.0,
                    "max_density": 0.5, "enabled": true, "carry": 0.0, "slot": 0
                }])
            }),
        ),
        (
            "inverted drain",
            Box::new(|v| v["drains"] = serde_json::json!([{"min": [1.0, 1.0], "max": [0.0, 0.0]}])),
        ),
        (
            "missing field",
            Box::new(|v| {
                v.as_object_mut().unwrap().remove("lists");
            }),
        ),
    ];
    for (name, corrupt) in cases {
        let mut v = good.clone();
        corrupt(&mut v);
        let r = serde_json::from_value::<FluidWorld>(v);
        assert!(r.is_err(), "{name}: loaded");
        eprintln!("{name}: {}", r.err().unwrap());
    }
}

#[test]
fn mangled_saved_text_never_panics() {
    let text = serde_json::to_string(&saved_value()).unwrap();
    let bytes = text.as_bytes();
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let (mut loaded, mut refused) = (0, 0);
    for _ in 0..400 {
        let mut b = bytes.to_vec();
        // A few digits, signs or separators replaced: numbers change, structure breaks.
        for _ in 0..(1 + next() % 3) {
            let at = (next() % b.len() as u64) as usize;
            b[at] = b"0123456789-.e,]"[(next() % 15) as usize];
        }
        let Ok(s) = std::str::from_utf8(&b) else {
            continue;
        };
        match load(s) {
            Ok(mut w) => {
                loaded += 1;
                // A world that loads steps without panicking (an error is fine).
                for _ in 0..2 {
                    let _ = w.step(1.0 / 60.0);
                }
            }
            Err(_) => refused += 1,
        }
    }
    assert!(
        loaded > 0 && refused > 0,
        "{loaded} loaded, {refused} refused"
    );
}
