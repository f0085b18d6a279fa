//! The determinism test's scene (`tests/determinism.rs`) as a function exported from a
//! WebAssembly module: `.ci/wasm-determinism` builds this crate for
//! `wasm32-unknown-unknown` and runs [`determinism_hash`] under Node, which must give the
//! committed hash. No JavaScript glue: the module imports nothing.

// The scenes of the project's tests (the file allows its own unused helpers).
#[path = "../../tests/common/mod.rs"]
mod common;

use sph2d::FluidParams;

/// Frames of each scene, as in `tests/determinism.rs`.
const FRAMES: usize = 200;

/// The state hash after [`FRAMES`] frames of the reference dam break, combined with that
/// of a resting pool after [`FRAMES`] frames: the same computation as
/// `tests/determinism.rs`'s `run`. Traps (`unreachable`) if a step fails.
#[no_mangle]
pub extern "C" fn determinism_hash() -> u64 {
    let mut world = common::dam_break(FluidParams::default(), 1.8);
    for _ in 0..FRAMES {
        world.step(1.0 / 60.0).unwrap();
    }
    let dam = world.particles().state_hash();
    let mut pool = common::still_pool(FluidParams::default(), 7.0, 0.9, 2.0);
    for _ in 0..FRAMES {
        pool.step(1.0 / 60.0).unwrap();
    }
    dam ^ pool.particles().state_hash().rotate_left(1)
}

#[cfg(test)]
mod tests {
    /// The native build of the export gives the same hash as the determinism test.
    #[test]
    fn native_hash_is_the_committed_one() {
        let source = include_str!("../../tests/determinism.rs");
        let line = source
            .lines()
            .find(|l| l.starts_with("const EXPECTED_HASH: u64 = 0x"))
            .expect("tests/determinism.rs names EXPECTED_HASH");
        let hex = line.trim_start_matches("const EXPECTED_HASH: u64 = 0x");
        let expected = u64::from_str_radix(hex.trim_end_matches(';'), 16).unwrap();
        assert_eq!(super::determinism_hash(), expected);
    }
}
