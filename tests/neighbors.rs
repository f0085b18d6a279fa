//! The spatial hash and neighbour lists against brute force.

mod common;

use common::Rng;
use sph2d::glam::Vec2;
use sph2d::{Neighbors, SpatialHash, MAX_NEIGHBORS};

fn brute_force(pos: &[Vec2], h: f32) -> Vec<Vec<u32>> {
    let h2 = h * h;
    (0..pos.len())
        .map(|i| {
            (0..pos.len())
                .filter(|&j| {
                    let d = pos[j] - pos[i];
                    j != i && d.dot(d) < h2
                })
                .map(|j| j as u32)
                .collect()
        })
        .collect()
}

fn assert_matches_brute_force(pos: &[Vec2], h: f32, what: &str) {
    let mut grid = SpatialHash::new();
    grid.build(pos, h);
    let mut nb = Neighbors::new();
    nb.build(&grid, pos, h).unwrap();
    let expected = brute_force(pos, h);
    assert_eq!(nb.len(), pos.len());
    for (i, want) in expected.iter().enumerate() {
        let mut got = nb.of(i).to_vec();
        got.sort_unstable();
        if want.len() <= MAX_NEIGHBORS {
            assert_eq!(
                &got, want,
                "{what}: neighbours of particle {i} at {}",
                pos[i]
            );
        }
    }
}

#[test]
fn random_sets_match_brute_force() {
    let h = 0.1;
    let mut rng = Rng::new(1);
    for n in [0, 1, 2, 17, 300, 1500, 3000] {
        let pos: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(rng.range(-1.0, 1.0), rng.range(-0.5, 0.7)))
            .collect();
        assert_matches_brute_force(&pos, h, &format!("uniform n={n}"));
    }
}

#[test]
fn coincident_particles_and_cell_borders_match_brute_force() {
    let h = 0.25;
    let mut rng = Rng::new(2);
    let mut pos = Vec::new();
    // Points exactly on cell borders (multiples of h), negative and positive.
    for y in -4..4 {
        for x in -4..4 {
            pos.push(Vec2::new(x as f32 * h, y as f32 * h));
        }
    }
    // Clumps of coincident particles.
    for _ in 0..20 {
        let p = Vec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        for _ in 0..5 {
            pos.push(p);
        }
    }
    // Pairs at exactly h and just below h across a border.
    pos.push(Vec2::new(0.5 * h, 0.0));
    pos.push(Vec2::new(1.5 * h, 0.0));
    pos.push(Vec2::new(-h + 1e-6, 3.0 * h));
    pos.push(Vec2::new(-1e-7, 3.0 * h));
    assert_matches_brute_force(&pos, h, "borders and coincident");
}

#[test]
fn far_and_negative_coordinates_match_brute_force() {
    let h = 0.1;
    let mut rng = Rng::new(3);
    for origin in [
        Vec2::new(1e6 * h, 1e6 * h),
        Vec2::new(-1e6 * h, 1e6 * h),
        Vec2::new(-1e6 * h, -1e6 * h),
        Vec2::new(3e9, -3e9), // beyond i32 cell indices: wraps, still exact
    ] {
        let ulp = origin.abs().max_element() * f32::EPSILON;
        let spread = (10.0 * h).max(400.0 * ulp);
        let pos: Vec<Vec2> = (0..800)
            .map(|_| origin + Vec2::new(rng.range(-spread, spread), rng.range(-spread, spread)))
            .collect();
        assert_matches_brute_force(&pos, h.max(8.0 * ulp), &format!("around {origin}"));
    }
}

#[test]
fn every_particle_is_in_exactly_one_bucket() {
    let mut rng = Rng::new(4);
    let pos: Vec<Vec2> = (0..5000)
        .map(|_| Vec2::new(rng.range(-30.0, 30.0), rng.range(-3.0, 3.0)))
        .collect();
    let mut grid = SpatialHash::new();
    grid.build(&pos, 0.1);
    let mut seen = vec![0u32; pos.len()];
    for b in 0..grid.table_len() as u32 {
        for k in grid.bucket_range(b) {
            let i = grid.sorted()[k] as usize;
            seen[i] += 1;
            assert_eq!(grid.particle_cell(i), grid.cell_of(pos[i]));
            let (cx, cy) = grid.cell_of(pos[i]);
            assert_eq!(grid.bucket_of_cell(cx, cy), b);
        }
    }
    assert!(seen.iter().all(|&c| c == 1));
}

#[test]
fn a_3x3_neighbourhood_never_shares_a_bucket() {
    let mut grid = SpatialHash::new();
    grid.build(&[Vec2::ZERO], 1.0); // the smallest table: 64 buckets
    let mut rng = Rng::new(5);
    for _ in 0..20_000 {
        let cx = rng.next_u64() as i32;
        let cy = rng.next_u64() as i32;
        let mut b: Vec<u32> = (-1..=1)
            .flat_map(|dy| (-1..=1).map(move |dx| (dx, dy)))
            .map(|(dx, dy)| grid.bucket_of_cell(cx.wrapping_add(dx), cy.wrapping_add(dy)))
            .collect();
        b.sort_unstable();
        b.dedup();
        assert_eq!(b.len(), 9, "cells around ({cx}, {cy}) share a bucket");
    }
}

#[test]
fn neighbourhoods_denser_than_the_gather_buffer_match_brute_force() {
    // 700 particles in one cell: the 3×3 neighbourhoods around it hold more candidates than
    // the build gathers into contiguous arrays (512), so their rows are filtered straight
    // from the hash. Probes at the far side of the cell beside it see a thin slice of the
    // dense cell (under the cap). Sparse particles elsewhere, before and after them in
    // index order, take the gathered path in the same blocks, so blocks switch between
    // the two paths.
    let h = 0.1;
    let mut rng = Rng::new(4);
    let sparse = |rng: &mut Rng| Vec2::new(rng.range(1.0, 2.0), rng.range(1.0, 2.0));
    let mut pos: Vec<Vec2> = (0..100).map(|_| sparse(&mut rng)).collect();
    pos.extend((0..700).map(|_| Vec2::new(rng.range(1.0, 1.999) * h, rng.range(0.0, 0.999) * h)));
    let probes = pos.len()..pos.len() + 40;
    pos.extend(
        probes
            .clone()
            .map(|_| Vec2::new(rng.range(0.0, 0.1) * h, rng.range(0.0, 0.999) * h)),
    );
    pos.extend((0..100).map(|_| sparse(&mut rng)));
    assert_matches_brute_force(&pos, h, "dense cell");
    let mut grid = SpatialHash::new();
    grid.build(&pos, h);
    let mut nb = Neighbors::new();
    nb.build(&grid, &pos, h).unwrap();
    assert_eq!(
        nb.capped(),
        700,
        "every particle of the dense cell is capped"
    );
    for i in probes {
        let n = nb.of(i).len();
        assert!(n > 0 && n < MAX_NEIGHBORS, "probe {i}: {n} neighbours");
    }
}

#[test]
fn a_clump_at_one_point_is_capped_and_counted() {
    let pos = vec![Vec2::new(0.3, 0.3); 400];
    let mut grid = SpatialHash::new();
    grid.build(&pos, 0.1);
    let mut nb = Neighbors::new();
    nb.build(&grid, &pos, 0.1).unwrap();
    assert_eq!(nb.capped(), 400);
    assert!((0..400).all(|i| nb.of(i).len() == MAX_NEIGHBORS));
}

#[test]
fn rebuilding_reuses_memory() {
    let mut rng = Rng::new(6);
    let pos: Vec<Vec2> = (0..4000)
        .map(|_| Vec2::new(rng.range(0.0, 3.0), rng.range(0.0, 3.0)))
        .collect();
    let mut grid = SpatialHash::new();
    let mut nb = Neighbors::new();
    grid.build(&pos, 0.1);
    nb.build(&grid, &pos, 0.1).unwrap();
    let (g, n) = (grid.heap_bytes(), nb.heap_bytes());
    for _ in 0..5 {
        grid.build(&pos, 0.1);
        nb.build(&grid, &pos, 0.1).unwrap();
    }
    assert_eq!((grid.heap_bytes(), nb.heap_bytes()), (g, n));
}

/// The reused (Verlet) lists never miss a pair: after every substep of a violent dam break,
/// every pair within `h` of the positions that substep started from (saved as the previous
/// positions, in the indexing the lists refer to, reorders included) is in the lists it
/// used. Checked with the default skin and with large ones.
#[test]
fn reused_lists_hold_every_pair_within_h() {
    for skin in [0.1, 0.5, 1.0] {
        let params = sph2d::FluidParams {
            substeps: 1,
            neighbor_skin: skin,
            reorder_interval: 3,
            ..Default::default()
        };
        let h = params.interaction_radius;
        let mut world = common::dam_break(params, 0.4);
        let (mut rebuilds, mut substeps) = (0, 0);
        for step in 0..900 {
            let stats = world.step(1.0 / 240.0).unwrap();
            rebuilds += stats.neighbor_rebuilds;
            substeps += stats.substeps;
            let start = world.particles().previous_positions();
            let nb = world.neighbors();
            for (i, want) in brute_force(start, h).iter().enumerate() {
                let row = nb.of(i);
                for j in want {
                    assert!(
                        row.contains(j),
                        "skin {skin}, step {step}: pair ({i}, {j}) at distance {} missing",
                        (start[*j as usize] - start[i]).length() / h
                    );
                }
            }
        }
        // The lists were reused, or this test would check nothing.
        eprintln!("skin {skin}: {rebuilds} rebuilds in {substeps} substeps");
        assert!(
            rebuilds < substeps * 9 / 10,
            "skin {skin}: {rebuilds} rebuilds in {substeps}"
        );
    }
}

/// With no skin the lists are rebuilt every substep; with the default skin a resting
/// liquid reuses them most of the time.
#[test]
fn skin_sets_how_often_lists_are_rebuilt() {
    let rebuilds = |skin: f32| {
        let params = sph2d::FluidParams {
            neighbor_skin: skin,
            ..Default::default()
        };
        let mut world = common::still_pool(params, 1.0, 0.3, 1.0);
        for _ in 0..120 {
            world.step(1.0 / 60.0).unwrap();
        }
        let mut count = 0;
        for _ in 0..60 {
            count += world.step(1.0 / 60.0).unwrap().neighbor_rebuilds;
        }
        count
    };
    let substeps = 60 * sph2d::FluidParams::default().substeps;
    assert_eq!(rebuilds(0.0), substeps);
    let calm = rebuilds(0.1);
    eprintln!("resting pool, skin 0.1: {calm} rebuilds in {substeps} substeps");
    assert!(calm < substeps / 2, "{calm}");
}

/// An obstacle hook finds every particle through the hash in every substep, also when the
/// neighbour lists are reused (the hash is rebuilt for it at the positions the substep
/// starts from), and also when the same world is stepped without the hook in between.
#[test]
fn obstacles_see_a_current_hash_when_lists_are_reused() {
    struct Probe {
        substeps: usize,
        missed: usize,
    }
    impl sph2d::Obstacles for Probe {
        fn collide(&mut self, s: sph2d::SubstepView<'_>) {
            self.substeps += 1;
            for (i, &p) in s.previous.iter().enumerate() {
                let mut found = false;
                s.grid.for_each_in_rect(p, p, |k| found |= k == i);
                self.missed += !found as usize;
            }
        }
    }
    let mut world = common::still_pool(sph2d::FluidParams::default(), 1.0, 0.3, 1.0);
    let mut probe = Probe {
        substeps: 0,
        missed: 0,
    };
    let mut rebuilds = 0;
    for frame in 0..120 {
        let stats = if frame % 2 == 0 {
            world.step_with(1.0 / 60.0, &mut probe).unwrap()
        } else {
            world.step(1.0 / 60.0).unwrap()
        };
        rebuilds += stats.neighbor_rebuilds;
    }
    // Half of 120 frames with the hook.
    let substeps = 60 * sph2d::FluidParams::default().substeps;
    assert_eq!(probe.substeps as u32, substeps);
    assert!(
        rebuilds < 2 * substeps,
        "the lists were never reused: {rebuilds}"
    );
    assert_eq!(probe.missed, 0, "particles the hash did not find");
}

/// Rows longer than the build's candidate buffer (a clump of 700 with a cap of 1000, so
/// its rows come from the spill) in groups that mix them with ordinary rows, and isolated
/// particles whose whole group of eight has no neighbours: every row is exactly the brute
/// force set, and `Row`'s `len`, `get`, `iter`, `contains` and `to_vec` agree.
#[test]
fn long_rows_mixed_groups_and_empty_groups_match_brute_force() {
    let h = 0.1;
    let mut rng = Rng::new(7);
    let mut pos = Vec::new();
    // Isolated particles first (whole empty groups), then the clump interleaved with
    // sparse particles (mixed groups), and a short last group.
    pos.extend((0..16).map(|k| Vec2::new(10.0 + k as f32, 10.0)));
    for k in 0..700 {
        pos.push(Vec2::new(0.5, 0.5) + Vec2::new(rng.range(0.0, 0.01), rng.range(0.0, 0.01)));
        if k % 7 == 0 {
            pos.push(Vec2::new(rng.range(0.8, 2.0), rng.range(0.8, 2.0)));
        }
    }
    pos.extend((0..3).map(|k| Vec2::new(-5.0 - k as f32, 0.0)));
    assert_ne!(pos.len() % 8, 0, "a short last group");
    let mut grid = SpatialHash::new();
    grid.build(&pos, h);
    let mut nb = Neighbors::new();
    nb.build_capped(&grid, &pos, h, 1000).unwrap();
    assert_eq!(nb.capped(), 0);
    let expected = brute_force(&pos, h);
    assert!(
        expected.iter().any(|r| r.len() > 512),
        "rows longer than the buffer"
    );
    let mut pairs = 0;
    for (i, want) in expected.iter().enumerate() {
        let row = nb.of(i);
        let mut got = row.to_vec();
        assert_eq!(row.len(), got.len());
        assert_eq!(row.is_empty(), got.is_empty());
        assert_eq!(row.iter().count(), got.len());
        for (k, &j) in got.iter().enumerate() {
            assert_eq!(row.get(k), Some(j));
            assert!(row.contains(&j));
        }
        assert_eq!(row.get(got.len()), None);
        assert_eq!(row.get(usize::MAX), None);
        assert_eq!(format!("{row:?}"), format!("{got:?}"));
        got.sort_unstable();
        assert_eq!(&got, want, "neighbours of particle {i} at {}", pos[i]);
        pairs += want.len();
    }
    assert_eq!(nb.pair_count(), pairs);
}
