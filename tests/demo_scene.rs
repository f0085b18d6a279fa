//! The demo's shared scene and input actions (`examples/shared/scene.rs`, used by the
//! desktop demo and the Android app), tested on the host without a window.
#![cfg(feature = "rapier")]

#[path = "../examples/shared/scene.rs"]
#[allow(dead_code)]
mod scene;

use scene::{Action, BodyShape, Scene, GRAVITY, MAX_BODIES, TANK};
use sph2d::glam::Vec2;
use sph2d::Relaxation;

fn inside(s: &Scene) -> bool {
    s.world
        .particles()
        .positions()
        .iter()
        .all(|p| p.is_finite() && p.x >= 0.0 && p.y >= 0.0 && p.x <= TANK.x && p.y <= TANK.y)
}

#[test]
fn initial_column_has_the_requested_particles() {
    for n in [500, 2000, 6000] {
        let s = Scene::new(n).unwrap();
        let len = s.world.particles().len() as f32;
        assert!((len / n as f32 - 1.0).abs() < 0.1, "{n}: {len}");
        assert!(inside(&s));
    }
}

#[test]
fn pouring_adds_particles_up_to_the_budget_and_stays_inside() {
    let mut s = Scene::new(500).unwrap();
    let before = s.world.particles().len();
    s.apply(Action::Pour(Vec2::new(1.5, 1.5))).unwrap();
    assert!(s.world.particles().len() > before);
    // A point outside the tank pours just inside it.
    s.apply(Action::Pour(Vec2::new(-10.0, 50.0))).unwrap();
    assert!(inside(&s));
    for _ in 0..2000 {
        s.apply(Action::Pour(Vec2::new(1.5, 1.0))).unwrap();
    }
    assert_eq!(s.world.particles().len(), s.max_particles);
    for _ in 0..30 {
        s.update(1.0 / 60.0).unwrap();
    }
    assert!(inside(&s));
}

#[test]
fn push_drives_particles_away_from_the_point() {
    let mut s = Scene::new(2000).unwrap();
    let at = Vec2::new(0.4, 0.4);
    s.apply(Action::Push(at)).unwrap();
    let p = s.world.particles();
    let mut outward = 0.0;
    let mut count = 0;
    for (x, v) in p.positions().iter().zip(p.velocities()) {
        let d = *x - at;
        if d.length() < scene::PUSH_RADIUS {
            outward += v.dot(d.normalize_or_zero());
            count += 1;
        }
    }
    assert!(
        count > 50 && outward / count as f32 > 0.5,
        "{count} {outward}"
    );
}

#[test]
fn gravity_follows_tilt_and_accelerometer_and_ignores_a_zero_vector() {
    let mut s = Scene::new(500).unwrap();
    s.apply(Action::SetGravityDirection(Vec2::new(3.0, 0.0)))
        .unwrap();
    assert!((s.world.params().gravity - Vec2::new(GRAVITY, 0.0)).length() < 1e-4);
    s.apply(Action::SetGravityDirection(Vec2::ZERO)).unwrap();
    s.apply(Action::SetGravityDirection(Vec2::new(f32::NAN, 1.0)))
        .unwrap();
    assert!((s.world.params().gravity - Vec2::new(GRAVITY, 0.0)).length() < 1e-4);
    s.apply(Action::Tilt(std::f32::consts::FRAC_PI_2)).unwrap();
    assert!((s.world.params().gravity - Vec2::new(0.0, GRAVITY)).length() < 1e-3);
    s.apply(Action::Reset).unwrap();
    assert!((s.world.params().gravity - Vec2::new(0.0, -GRAVITY)).length() < 1e-4);
}

#[test]
fn pause_reset_and_toggles() {
    let mut s = Scene::new(500).unwrap();
    let n = s.world.particles().len();
    s.apply(Action::TogglePause).unwrap();
    let before = s.world.particles().positions().to_vec();
    s.update(1.0 / 60.0).unwrap();
    assert_eq!(before, s.world.particles().positions());
    s.apply(Action::TogglePause).unwrap();
    s.update(1.0 / 60.0).unwrap();
    assert_ne!(before, s.world.particles().positions());
    s.apply(Action::Pour(Vec2::new(2.0, 1.5))).unwrap();
    s.apply(Action::Reset).unwrap();
    assert_eq!(s.world.particles().len(), n);
    assert_eq!(s.world.params().relaxation, Relaxation::Jacobi);
    s.apply(Action::Toggle(2)).unwrap();
    assert_eq!(s.world.params().relaxation, Relaxation::GaussSeidel);
    let colour = s.color_by_speed;
    s.apply(Action::Toggle(1)).unwrap();
    assert_ne!(colour, s.color_by_speed);
    s.apply(Action::Toggle(9)).unwrap();
    // A long frame is clamped, not simulated in one go.
    s.update(5.0).unwrap();
    assert!(inside(&s));
}

#[test]
fn bodies_float_sink_and_stay_in_the_tank() {
    let mut s = Scene::new(3000).unwrap();
    let start = s.body_count();
    assert!(start >= 3);
    for _ in 0..240 {
        s.update(1.0 / 60.0).unwrap();
    }
    assert!(inside(&s));
    let bodies = s.drawn_bodies();
    // Wood floats above the floor, the stone rests near it, all stay in the tank.
    let centre = |b: &scene::DrawnBody| match &b.shape {
        BodyShape::Polygon(p) => p.iter().copied().sum::<Vec2>() / p.len() as f32,
        BodyShape::Circle(c, _) => *c,
    };
    for b in &bodies {
        let c = centre(b);
        assert!(
            c.x > 0.0 && c.x < TANK.x && c.y > 0.0 && c.y < TANK.y,
            "{b:?}"
        );
    }
    let wood: Vec<f32> = bodies
        .iter()
        .filter(|b| !b.kinematic && b.density < 1000.0)
        .map(|b| centre(b).y)
        .collect();
    let stone: Vec<f32> = bodies
        .iter()
        .filter(|b| b.density > 1000.0)
        .map(|b| centre(b).y)
        .collect();
    assert!(!wood.is_empty() && !stone.is_empty());
    let lowest_wood = wood.iter().copied().fold(f32::MAX, f32::min);
    let highest_stone = stone.iter().copied().fold(f32::MIN, f32::max);
    assert!(
        lowest_wood > highest_stone,
        "wood at {wood:?} should float above the stone at {stone:?}"
    );
    assert_eq!(
        bodies.iter().filter(|b| b.kinematic).count(),
        1,
        "one paddle"
    );
}

#[test]
fn dropping_bodies_is_bounded_and_reset_restores_the_scene() {
    let mut s = Scene::new(500).unwrap();
    let start = s.body_count();
    s.apply(Action::DropBody(Vec2::new(1.5, 1.5))).unwrap();
    assert_eq!(s.body_count(), start + 1);
    // Outside the tank: dropped just inside; NaN: ignored.
    s.apply(Action::DropBody(Vec2::new(-5.0, 9.0))).unwrap();
    s.apply(Action::DropBody(Vec2::new(f32::NAN, 1.0))).unwrap();
    assert_eq!(s.body_count(), start + 2);
    for k in 0..40 {
        s.apply(Action::DropBody(Vec2::new(0.3 + 0.06 * k as f32, 1.8)))
            .unwrap();
    }
    assert_eq!(s.body_count(), MAX_BODIES);
    for _ in 0..30 {
        s.update(1.0 / 60.0).unwrap();
    }
    assert!(inside(&s));
    s.apply(Action::Reset).unwrap();
    assert_eq!(s.body_count(), start);
    // The paddle and two-way toggles.
    assert!(s.paddle_on);
    s.apply(Action::Toggle(4)).unwrap();
    assert!(!s.paddle_on);
    assert!(s.coupling.params().two_way);
    s.apply(Action::Toggle(5)).unwrap();
    assert!(!s.coupling.params().two_way);
}

#[test]
fn every_scene_preset_runs_and_colours_its_particles() {
    let mut s = Scene::new(1500).unwrap();
    let mut colors = Vec::new();
    for preset in scene::Preset::ALL {
        assert_eq!(s.preset, preset);
        for _ in 0..60 {
            s.update(1.0 / 60.0).unwrap();
        }
        assert!(inside(&s), "{preset:?} left the tank");
        let colored = s.particle_colors(&mut colors);
        match preset {
            scene::Preset::OilAndWater | scene::Preset::LavaLamp => {
                assert!(colored, "{preset:?}");
                assert_eq!(colors.len(), s.world.particles().len());
            }
            _ => assert!(!colored, "{preset:?}"),
        }
        let e = &s.world.params().effects;
        // Each preset enables only its own effect.
        let on = [
            e.springs.is_some(),
            e.liquids.is_some(),
            e.stickiness.is_some(),
            e.temperature.is_some(),
        ];
        let expected = match preset {
            scene::Preset::Jelly => [true, false, false, false],
            scene::Preset::OilAndWater => [false, true, false, false],
            scene::Preset::StickyWall => [false, false, true, false],
            scene::Preset::LavaLamp => [false, false, false, true],
            _ => [false; 4],
        };
        assert_eq!(on, expected, "{preset:?}");
        s.apply(Action::NextScene).unwrap();
    }
    assert_eq!(s.preset, scene::Preset::Water);
}
