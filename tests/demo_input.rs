//! The shared demo's window-free input and app-state logic (`examples/shared/input.rs`),
//! used by the desktop demo and the Android app: touch gestures, buttons, gravity from a
//! simulated accelerometer, suspend/resume, the particle budget.
#![cfg(feature = "rapier")]

#[path = "../examples/shared/scene.rs"]
#[allow(dead_code)]
mod scene;

#[path = "../examples/shared/input.rs"]
#[allow(dead_code)]
mod input;

use input::{Budget, ButtonAction, Gesture, Lifecycle, Phase, Touches};
use scene::{Action, Scene, GRAVITY};
use sph2d::glam::Vec2;

#[test]
fn one_finger_pours_two_fingers_push_at_their_centroid() {
    let mut t = Touches::default();
    assert_eq!(t.gesture(), Gesture::None);
    t.update(7, Phase::Started, Vec2::new(100.0, 50.0));
    assert_eq!(t.gesture(), Gesture::Pour(Vec2::new(100.0, 50.0)));
    t.update(7, Phase::Moved, Vec2::new(110.0, 60.0));
    assert_eq!(t.gesture(), Gesture::Pour(Vec2::new(110.0, 60.0)));
    t.update(9, Phase::Started, Vec2::new(130.0, 80.0));
    assert_eq!(t.gesture(), Gesture::Push(Vec2::new(120.0, 70.0)));
    t.update(7, Phase::Ended, Vec2::ZERO);
    assert_eq!(t.gesture(), Gesture::Pour(Vec2::new(130.0, 80.0)));
    // An unknown finger lifting is ignored; a cancelled one is gone.
    t.update(42, Phase::Ended, Vec2::ZERO);
    t.update(9, Phase::Cancelled, Vec2::ZERO);
    assert_eq!(t.gesture(), Gesture::None);
    t.update(1, Phase::Started, Vec2::ONE);
    t.clear();
    assert_eq!(t.gesture(), Gesture::None);
    // A finger that pressed a button never pours, even when it moves, until it lifts.
    t.ignore(5);
    t.update(5, Phase::Moved, Vec2::new(3.0, 3.0));
    assert_eq!(t.gesture(), Gesture::None);
    t.update(5, Phase::Ended, Vec2::ZERO);
    t.update(5, Phase::Started, Vec2::new(4.0, 4.0));
    assert_eq!(t.gesture(), Gesture::Pour(Vec2::new(4.0, 4.0)));
}

#[test]
fn buttons_are_hit_where_they_are_drawn() {
    let size = Vec2::new(1080.0, 2000.0);
    let b = input::buttons(size, 3.0);
    for button in &b {
        assert!(button.max.x <= size.x && button.min.x >= 0.0);
        let centre = 0.5 * (button.min + button.max);
        assert_eq!(input::hit(&b, centre), Some(button.action));
    }
    assert_eq!(input::hit(&b, Vec2::new(5.0, size.y - 5.0)), None);
    assert_eq!(b[0].action.scene_action(), Some(Action::Reset));
    assert_eq!(ButtonAction::ToggleTilt.scene_action(), None);
}

#[test]
fn accelerometer_tilts_gravity_like_the_thesis_app() {
    // Upright in portrait: the sensor reads +g along y, gravity points down the screen.
    let g = input::gravity_from_accelerometer([0.0, 9.81, 0.0], 0).unwrap();
    assert!((g - Vec2::NEG_Y).length() < 1e-6);
    // Tilted right: gravity gains +x.
    let g = input::gravity_from_accelerometer([-4.0, 8.0, 2.0], 0).unwrap();
    assert!(g.x > 0.4 && g.y < 0.0 && (g.length() - 1.0).abs() < 1e-6);
    // Landscape (a quarter turn counter-clockwise): the device's x axis points up.
    let g = input::gravity_from_accelerometer([9.81, 0.0, 0.0], 1).unwrap();
    assert!((g - Vec2::NEG_Y).length() < 1e-5, "{g}");
    // Flat on a table or broken readings: no change.
    assert_eq!(input::gravity_from_accelerometer([0.1, 0.2, 9.8], 0), None);
    assert_eq!(
        input::gravity_from_accelerometer([f32::NAN, 9.8, 0.0], 0),
        None
    );
    // Through the scene: scaled to 9.81 m/s².
    let mut s = Scene::new(500).unwrap();
    let g = input::gravity_from_accelerometer([-5.0, 5.0, 0.0], 0).unwrap();
    s.apply(Action::SetGravityDirection(g)).unwrap();
    assert!((s.world.params().gravity.length() - GRAVITY).abs() < 1e-4);
    assert!((s.physics.gravity - s.world.params().gravity).length() < 1e-4);
}

#[test]
fn suspend_and_resume_keep_the_scene_and_skip_the_time_away() {
    let mut scene = Scene::new(500).unwrap();
    let mut life = Lifecycle::default();
    for _ in 0..10 {
        assert!(life.running());
        let dt = life.frame_dt(1.0 / 60.0, 1.0 / 60.0);
        scene.update(dt).unwrap();
    }
    let before = scene.world.particles().state_hash();
    life.suspend();
    assert!(!life.running());
    // Frames do not run while suspended: the app checks `running` first.
    life.resume();
    assert!(life.running());
    assert_eq!(scene.world.particles().state_hash(), before, "state kept");
    // The first frame after the resume simulates one nominal frame, not the 30 s away.
    assert_eq!(life.frame_dt(30.0, 1.0 / 60.0), 1.0 / 60.0);
    assert_eq!(life.frame_dt(0.02, 1.0 / 60.0), 0.02);
    // Resuming without a suspend (the first `resumed`) is not a resume from background.
    let mut fresh = Lifecycle::default();
    fresh.resume();
    assert_eq!(fresh.frame_dt(0.5, 1.0 / 60.0), 0.5);
}

#[test]
fn the_budget_fits_half_a_frame_and_moves_slowly() {
    let mut b = Budget::new(60.0, 0.5);
    // 1 µs per particle: half a 60 fps frame fits about 8,300 particles.
    let mut budget = 20_000;
    for _ in 0..5000 {
        budget = b.update(0.004, 4000, budget, 4000);
    }
    assert!((budget as f32 - 8333.0).abs() < 200.0, "{budget}");
    // A hiccup moves it by at most 0.16% in one frame.
    let after = b.update(0.1, 4000, budget, 4000);
    assert!(budget - after <= budget / 500 + 1, "{budget} -> {after}");
    // Never below the initial scene.
    let mut slow = Budget::new(60.0, 0.5);
    let mut budget = 5000;
    for _ in 0..5000 {
        budget = slow.update(0.05, 5000, budget, 5000);
    }
    assert_eq!(budget, 5000);
    // Bad timings leave it alone.
    assert_eq!(slow.update(f32::NAN, 5000, 6000, 5000), 6000);
}
