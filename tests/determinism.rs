//! Bitwise determinism: the same dam break, then the same resting pool, give the same state
//! hash on 1, 2 and 8 threads, with or without the `parallel` feature, on x86_64 (AVX2 or
//! baseline) and aarch64, and match a committed constant. The dam break rebuilds the
//! neighbour lists in every substep; the pool reuses them (the skin), so both paths are
//! covered. On x86_64, a rough scene (clumps, coincident particles) must also give the same
//! state on the baseline and AVX2 builds.

mod common;

use common::dam_break;
use sph2d::FluidParams;

/// State hash after [`FRAMES`] frames of the reference dam break, combined with that of a
/// resting pool after [`FRAMES`] frames.
///
/// If you changed the numerics on purpose, run
/// `cargo test --test determinism -- --nocapture`, check the behaviour is still right
/// (the other tests), and paste the printed hash here.
const EXPECTED_HASH: u64 = 0xd3ba71b7e4959ef3;
const FRAMES: usize = 200;

fn run() -> u64 {
    // Large enough for several work chunks, so threads really split the stages.
    let mut world = dam_break(FluidParams::default(), 1.8);
    assert!(world.particles().len() > 3 * 1024);
    for _ in 0..FRAMES {
        world.step(1.0 / 60.0).unwrap();
    }
    let dam = world.particles().state_hash();

    let mut pool = common::still_pool(FluidParams::default(), 7.0, 0.9, 2.0);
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

/// A rough scene: a random scatter with exact duplicates (coincident pairs, which take the
/// scalar path), a dense clump (long rows, up to the neighbour cap) and sparse spray (short
/// rows), so rows end on every length modulo eight, including tails that the portable build
/// skips half of.
#[cfg(target_arch = "x86_64")]
fn rough_run() -> (u64, usize, usize) {
    use sph2d::glam::Vec2;
    use sph2d::{Container, FluidWorld};
    let tank = Container::aabb(Vec2::ZERO, Vec2::new(3.0, 2.0)).unwrap();
    let mut world = FluidWorld::new(FluidParams::default(), tank).unwrap();
    let mut rng = common::Rng::new(7);
    let p = world.particles_mut();
    for k in 0..3000 {
        let at = match k % 3 {
            // The clump: 1000 particles in a 0.25 m square (about 8× the rest density).
            0 => Vec2::new(rng.range(1.0, 1.25), rng.range(0.5, 0.75)),
            _ => Vec2::new(rng.range(0.05, 2.95), rng.range(0.05, 1.95)),
        };
        let v = Vec2::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
        p.spawn(at, v).unwrap();
        if k % 50 == 0 {
            p.spawn(at, -v).unwrap();
        }
    }
    world.step(1.0 / 240.0).unwrap();
    let nb = world.neighbors();
    let rows = (0..nb.len()).map(|i| nb.of(i).len());
    let (longest, tails) = rows.fold((0, 0u8), |(m, t), n| (m.max(n), t | 1 << (n % 8)));
    for _ in 0..40 {
        world.step(1.0 / 60.0).unwrap();
    }
    (
        world.particles().state_hash(),
        longest,
        tails.count_ones() as usize,
    )
}

/// The baseline and AVX2 builds agree bit for bit on the rough scene (on a CPU without
/// AVX2 both runs take the baseline).
#[cfg(target_arch = "x86_64")]
#[test]
fn baseline_and_avx2_agree_on_clumps_and_coincident_particles() {
    sph2d::force_baseline_kernels(true);
    let (baseline, longest, tails) = rough_run();
    sph2d::force_baseline_kernels(false);
    let (dispatched, ..) = rough_run();
    assert!(
        longest > 64,
        "the clump should give long rows (longest {longest})"
    );
    assert_eq!(tails, 8, "rows should end on every length modulo 8");
    assert_eq!(
        baseline, dispatched,
        "the baseline and AVX2 builds of the pair loops disagree on the rough scene"
    );
}

/// With the walls' drag on (`Container::with_drag`, off in the reference scenes), the dam
/// break still gives the same state on 1, 2 and 8 threads.
#[cfg(feature = "parallel")]
#[test]
fn the_walls_drag_gives_the_same_state_on_1_2_and_8_threads() {
    let hashes: Vec<u64> = [1, 2, 8]
        .into_iter()
        .map(|threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut world = dam_break(FluidParams::default(), 1.8);
                let rough = world.container().clone().with_drag(0.02).unwrap();
                world.set_container(rough).unwrap();
                for _ in 0..60 {
                    world.step(1.0 / 60.0).unwrap();
                }
                world.particles().state_hash()
            })
        })
        .collect();
    assert!(
        hashes.iter().all(|h| *h == hashes[0]),
        "thread counts disagree with the drag on: {hashes:x?}"
    );
}
