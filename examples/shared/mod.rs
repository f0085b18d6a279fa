//! Code shared by the desktop demo and the Android app (`android/` includes this module).

pub mod app;
pub mod input;
pub mod scene;
