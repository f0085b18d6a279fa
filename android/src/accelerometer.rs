//! The accelerometer through the NDK's sensor API (`ASensorManager`), read once per frame.

use std::ptr::NonNull;

use ndk_sys as ffi;
use winit::platform::android::activity::AndroidApp;

/// `ASENSOR_TYPE_ACCELEROMETER`.
const ACCELEROMETER: i32 = 1;
/// Looper ident of the event queue (events are drained by polling, not by the looper).
const LOOPER_IDENT: i32 = 3;
/// Sampling period asked for: 60 Hz. Unit: µs.
const PERIOD_US: i32 = 16_667;

/// An enabled accelerometer event queue.
pub struct Accelerometer {
    app: AndroidApp,
    queue: NonNull<ffi::ASensorEventQueue>,
    last: Option<[f32; 3]>,
}

impl Accelerometer {
    /// The device's default accelerometer, or `None` if it has none (the TILT button then
    /// does nothing). Must be called on the thread that runs the event loop (it uses that
    /// thread's looper).
    pub fn new(app: AndroidApp) -> Option<Self> {
        // SAFETY: plain NDK calls; every returned pointer is checked before use, and the
        // queue is destroyed in `Drop`.
        unsafe {
            let manager = NonNull::new(ffi::ASensorManager_getInstance())?;
            let sensor = ffi::ASensorManager_getDefaultSensor(manager.as_ptr(), ACCELEROMETER);
            if sensor.is_null() {
                log::warn!("no accelerometer: tilt disabled");
                return None;
            }
            let looper = NonNull::new(ffi::ALooper_forThread())?;
            let queue = NonNull::new(ffi::ASensorManager_createEventQueue(
                manager.as_ptr(),
                looper.as_ptr(),
                LOOPER_IDENT,
                None,
                std::ptr::null_mut(),
            ))?;
            ffi::ASensorEventQueue_enableSensor(queue.as_ptr(), sensor);
            ffi::ASensorEventQueue_setEventRate(queue.as_ptr(), sensor, PERIOD_US);
            Some(Self {
                app,
                queue,
                last: None,
            })
        }
    }

    /// Drains the queue; returns the latest reading (m/s², device axes) and the display's
    /// quarter turns from portrait.
    fn read(&mut self) -> Option<([f32; 3], u32)> {
        let mut events: [ffi::ASensorEvent; 8] = unsafe { std::mem::zeroed() };
        loop {
            // SAFETY: the queue is valid while `self` lives; `events` has room for 8.
            let n = unsafe {
                ffi::ASensorEventQueue_getEvents(self.queue.as_ptr(), events.as_mut_ptr(), 8)
            };
            if n <= 0 {
                break;
            }
            let e = &events[n as usize - 1];
            // SAFETY: accelerometer events carry their vector in the `acceleration` arm.
            let v = unsafe { e.__bindgen_anon_1.__bindgen_anon_1.acceleration };
            // SAFETY: the vector's `v` arm is the three components.
            let v = unsafe { v.__bindgen_anon_1.v };
            self.last = Some(v);
        }
        // The NDK configuration tells portrait from landscape but not which way round;
        // landscape is taken as the top edge to the left (the usual one).
        let turns = match self.app.config().orientation() {
            ndk::configuration::Orientation::Land => 1,
            _ => 0,
        };
        self.last.map(|r| (r, turns))
    }

    /// A reader for [`shared::app::Options::accelerometer`](crate::shared::app::Options).
    pub fn into_reader(mut self) -> impl FnMut() -> Option<([f32; 3], u32)> {
        move || self.read()
    }
}

impl Drop for Accelerometer {
    fn drop(&mut self) {
        // SAFETY: destroys the queue created in `new`, once.
        unsafe {
            if let Some(manager) = NonNull::new(ffi::ASensorManager_getInstance()) {
                ffi::ASensorManager_destroyEventQueue(manager.as_ptr(), self.queue.as_ptr());
            }
        }
    }
}
