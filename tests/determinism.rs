//! Bitwise determinism: the same dam break, then the same resting pool, give the same state
//! hash on 1, 2 and 8 threads, with or without the `parallel` feature, on x86_64 (AVX2 or
//! baseline) and aarch64, and match a committed constant. The dam break rebuilds the
//! neighbour lists in every substep; the pool reuses them (the skin), so both paths are
//! covered.

mod common;

use common::dam_break;
use sph2d::FluidParams;

/// State hash after [`FRAMES`] frames of the reference dam break, combined with that of a
/// resting pool after [`FRAMES`] frames.
///
/// If you changed the numerics on purpose, run
/// `cargo test --test determinism -- --nocapture`, check the behaviour is still right
/// (the other tests), and paste the printed hash here.
const EXPECTED_HASH: u64 = 0xcfd2b9fcdc5b2efd;
const FRAMES: usize = 300;

fn run() -> u64 {
    // Large enough for several work chunks, so threads really split the stages.
    let mut world = dam_break(FluidParams::default(), 1.6);
    assert!(world.particles().len() > 3 * 1024);
    for _ in 0..FRAMES {
        world.step(1.0 / 60.0).unwrap();
    }
    let dam = world.particles().state_hash();

    let mut pool = common::still_pool(FluidParams::default(), 6.0, 0.9, 2.0);
    assert!(pool.particles().len() > 3 * 1024);
    let (mut rebuilds, mut substeps) = (0, 0);
    for _ in 0..FRAMES {
        let stats = pool.step(1.0 / 60.0).unwrap();
        rebuilds += stats.neighbor_rebuilds;
        substeps += stats.substeps;
    }
    assert!(
        rebuilds < substeps / 2,
        "{rebuilds} rebuilds in {substeps} substeps"
    );
    dam ^ pool.particles().state_hash().rotate_left(1)
}

fn check(hash: u64, what: &str) {
    println!("{what}: state hash 0x{hash:016x}");
    assert_eq!(
        hash, EXPECTED_HASH,
        "{what}: the dam-break state hash changed (got 0x{hash:016x}). If the numerics changed \
         on purpose, set EXPECTED_HASH in tests/determinism.rs to 0x{hash:016x}; if not, \
         something made the step nondeterministic or changed its results."
    );
}

#[cfg(feature = "parallel")]
#[test]
fn same_hash_on_1_2_and_8_threads() {
    for threads in [1, 2, 8] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let hash = pool.install(run);
        check(hash, &format!("{threads} threads"));
    }
}

#[cfg(not(feature = "parallel"))]
#[test]
fn same_hash_without_the_parallel_feature() {
    check(run(), "parallel feature off");
}

/// The pair loops are compiled twice on x86_64 (baseline and AVX2, picked at run time);
/// both must give the committed hash. (On a CPU without AVX2 both runs take the baseline.)
/// Other targets have only the portable build (glam's NEON vectors on aarch64, the Android
/// target), and it must give the same committed hash as x86_64: CI runs this test for
/// aarch64 Linux under QEMU.
#[test]
fn every_instruction_set_gives_the_committed_hash() {
    #[cfg(target_arch = "x86_64")]
    {
        sph2d::force_baseline_kernels(true);
        let baseline = run();
        sph2d::force_baseline_kernels(false);
        check(baseline, "baseline instruction set");
    }
    let build = if cfg!(target_arch = "x86_64") {
        "run-time dispatch (AVX2 where the CPU has it)"
    } else {
        "portable build"
    };
    check(run(), &format!("{build} on {}", std::env::consts::ARCH));
}
