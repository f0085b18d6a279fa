// The web page's defaults, shared by the page (`lib.rs`) and the native hash tool
// (`hash.rs`) so that both step the same scene.

/// Particles in the initial column: fewer than the desktop's 6000, since the page runs the
/// step on one thread (no threads on `wasm32-unknown-unknown`).
pub const PARTICLES: usize = 3000;
