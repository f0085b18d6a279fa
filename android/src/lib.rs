//! The sph2d demo as an Android app.
//!
//! Every line of scene, input and rendering code is the desktop demo's
//! (`examples/shared/`, included below); this crate only adds the entry point Android's
//! NativeActivity calls, the accelerometer, and a log sink for logcat. Build and run it
//! with Gradle and cargo-ndk: see `android/README.md`.

// On the host (the workspace builds every member) only `android_main` is missing: the
// shared code is then unused, not wrong.
#![cfg_attr(not(target_os = "android"), allow(dead_code))]

#[path = "../../examples/shared/mod.rs"]
mod shared;

#[cfg(target_os = "android")]
mod accelerometer;

/// Particles in the initial scene on a phone. The adaptive budget
/// ([`shared::input::Budget`]) then lets pours grow the liquid only as far as half a
/// 60 fps frame allows on the device at hand.
pub const PHONE_PARTICLES: usize = 2500;

/// The demo's options on a phone: a smaller scene, the accelerometer, the adaptive budget.
pub fn phone_options(accelerometer: Option<shared::app::Accelerometer>) -> shared::app::Options {
    shared::app::Options {
        particles: PHONE_PARTICLES,
        accelerometer,
        adaptive_budget: true,
        ..shared::app::Options::default()
    }
}

/// Entry point: Android's NativeActivity loads `libsph2d_android.so` and calls this on the
/// app's main thread.
#[cfg(target_os = "android")]
#[no_mangle]
fn android_main(app: winit::platform::android::activity::AndroidApp) {
    use winit::platform::android::EventLoopBuilderExtAndroid;

    android_logger::init_once(
        android_logger::Config::default()
            .with_max_level(log::LevelFilter::Info)
            .with_tag("sph2d"),
    );
    let sensor = accelerometer::Accelerometer::new(app.clone());
    let options = phone_options(sensor.map(|s| Box::new(s.into_reader()) as _));
    let event_loop = match winit::event_loop::EventLoop::builder()
        .with_android_app(app)
        .build()
    {
        Ok(l) => l,
        Err(e) => return log::error!("cannot create the event loop: {e}"),
    };
    let mut demo = match shared::app::App::new(options) {
        Ok(d) => d,
        Err(e) => return log::error!("cannot build the scene: {e}"),
    };
    if let Err(e) = event_loop.run_app(&mut demo) {
        log::error!("event loop: {e}");
    }
    if let Some(e) = demo.error {
        log::error!("{e}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::input::gravity_from_accelerometer;
    use shared::scene::{Action, Scene};

    #[test]
    fn the_phone_scene_builds_and_steps() {
        let options = phone_options(None);
        assert!(options.adaptive_budget);
        let mut scene = Scene::new(options.particles).unwrap();
        let n = scene.world.particles().len();
        assert!(
            (n as f32 / PHONE_PARTICLES as f32 - 1.0).abs() < 0.15,
            "{n}"
        );
        for _ in 0..30 {
            scene.update(1.0 / 60.0).unwrap();
        }
        assert!(scene
            .world
            .particles()
            .positions()
            .iter()
            .all(|p| p.is_finite()));
    }

    #[test]
    fn a_simulated_accelerometer_drives_the_scene_gravity() {
        let mut scene = Scene::new(500).unwrap();
        // Phone held in landscape, tilted: the reader's closure as the app calls it.
        let reader = || Some(([6.0, 2.0, 7.0], 1));
        let (reading, turns) = reader().unwrap();
        let g = gravity_from_accelerometer(reading, turns).unwrap();
        scene.apply(Action::SetGravityDirection(g)).unwrap();
        let gravity = scene.world.params().gravity;
        assert!(gravity.y < 0.0 && gravity.x > 0.0, "{gravity}");
    }
}
