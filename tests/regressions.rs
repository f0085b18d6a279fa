//! One test per fixed bug, named after it; and the index of every regression test in the
//! repository: the ones in this file, and those that live beside the feature they pin
//! (other files in `tests/`, unit tests in `src/`). A new fix adds its test here, or adds
//! a line below pointing to where its test lives.
//!
//! # Issue 22: the break-it campaign
//!
//! | class | what broke | pinned by |
//! |---|---|---|
//! | 1 | accepted input turned into NaN after an `Ok` step | here: `hand_made_half_planes_are_refused_by_the_world`, `walls_beyond_the_state_limit_are_refused`, `a_container_far_from_the_liquid_never_gives_nan`, `temperatures_beyond_the_limit_are_refused`, `discs_beyond_the_state_limit_are_refused` |
//! | 2 | public helpers panicked | here: `grid_and_neighbour_helpers_never_panic`, `parameter_helpers_are_total`, `particle_colors_with_an_empty_liquid_list` |
//! | 3 | fast and turning bodies passed through the liquid | `tests/tunnelling.rs`: `fast_paddle_leaves_no_particle_behind`, `fast_ball_leaves_no_particle_inside`, `blade_turned_up_to_170_degrees_in_a_frame_leaves_no_particle_behind`, `blade_spun_several_turns_in_a_frame_leaves_no_particle_behind`, `paddle_on_an_arm_swung_up_to_170_degrees_leaves_no_particle_behind`, and the property test `no_particle_ends_inside_a_solid_or_beyond_a_thin_wall` |
//! | 4 | first-frame emitters tunnelled | `tests/tunnelling.rs`: `first_frame_emission_into_an_empty_world_does_not_cross_a_thin_floor`, `fast_jet_does_not_cross_a_thin_wall_beyond_the_liquid_box` |
//! | 5 | the broad-phase path was not the full scan | `tests/tunnelling.rs`: `broad_phase_matches_the_scan_for_a_body_crossing_the_liquid_in_one_frame`, `broad_phase_matches_the_scan_for_a_body_leaving_the_pool_fast`, `broad_phase_matches_the_scan_on_a_busy_scene` |
//! | 6 | stickiness pushed particles out of the container | `tests/tunnelling.rs`: `strong_stickiness_keeps_particles_inside_obtuse_corners_and_polygons` (and the guard `strong_body_stickiness_keeps_particles_inside_a_polyline_polygon`) |
//! | 7 | a zero-width `spawn_block` did not return | here: `zero_width_blocks_return_at_once` |
//! | 8 | an emitter at its maximum rate was quadratic in its burst | here: `an_emitter_at_the_maximum_rate_spawns_its_whole_burst`; the unit test `burst_cells_match_the_pairwise_check` (`src/effects/emitters.rs`); the `emitter-burst` bench |
//!
//! # Every regression test, by class
//!
//! `file::test` — the bug it pins (or, for a guard, what it keeps from breaking). Files are
//! in `tests/`; `src/...` entries are unit tests (`cargo test --lib`).
//!
//! ## Bad input that became NaN, overflow or a changed state
//!
//! - `regressions.rs::fuzz_d75c748d_huge_coordinates_and_viscosity_gave_nan` — cargo-fuzz crash: a disc near y = 6e34 and a viscosity of 8e34 were accepted and the viscosity impulse overflowed to NaN.
//! - `regressions.rs::hand_made_half_planes_are_refused_by_the_world` — a hand-made `HalfPlane` with a non-unit normal or a huge offset was accepted and stepped into NaN (issue 22, class 1).
//! - `regressions.rs::walls_beyond_the_state_limit_are_refused` — `HalfPlane::new` through a huge point gave an infinite offset; `Container::aabb` near 1e37 threw particles there.
//! - `regressions.rs::a_container_far_from_the_liquid_never_gives_nan` — a far container threw particles far in one substep; a step must be finite or refused, never `Ok` with NaN.
//! - `regressions.rs::temperatures_beyond_the_limit_are_refused` — temperatures near `f32::MAX` passed the state check and the diffusion overflowed to NaN.
//! - `regressions.rs::discs_beyond_the_state_limit_are_refused` — `spawn_disc` returned `Ok` with particles beyond the state limit, and the next step failed.
//! - `hard_cases.rs::far_stale_list_entry_adds_nothing_to_viscosity` — a list entry 1e12 away with a huge relative velocity squared to ∞ in the octet viscosity pass and `0·∞` gave NaN.
//! - `effects.rs::an_emitter_made_invalid_emits_nothing_and_recovers` — an emitter made invalid through `emitters_mut` turned its carried fraction into NaN and stayed silent for good.
//! - `hard_cases.rs::a_non_finite_value_injected` and `errors.rs::a_non_finite_particle_is_named_and_the_state_is_untouched` — a NaN written into the state is refused by the step, named, and leaves the state untouched.
//! - `errors.rs::spawning_rejects_bad_input_and_overflow_before_allocating` — bad spawn arguments are named, and a block of 1e18 particles is `TooManyParticles` before anything is allocated, not an abort.
//! - `properties.rs::random_invalid_parameters_are_errors`, `properties.rs::random_frame_times_are_checked` — guards: random bad parameters and frame times are errors, never a panic.
//!
//! ## Panics and hangs in the public API
//!
//! - `regressions.rs::grid_and_neighbour_helpers_never_panic` — `for_each_in_rect` overflowed, `bucket_range` indexed out of bounds, `Neighbors::build` with a grid of other positions indexed past the ends.
//! - `regressions.rs::parameter_helpers_are_total` — parameter helpers panicked on extreme arguments, among them `substeps_for` with `substeps` above `MAX_SUBSTEPS` (`u32::clamp` with min > max).
//! - `regressions.rs::particle_colors_with_an_empty_liquid_list` — `Effects::particle_colors` indexed an empty palette.
//! - `regressions.rs::zero_width_blocks_return_at_once` — a zero-width `spawn_block` with a tiny spacing looped about 2⁶⁴ times.
//! - `regressions.rs::an_emitter_at_the_maximum_rate_spawns_its_whole_burst` — the crowding check of a burst was quadratic (19.8 s for one frame at the maximum rate).
//! - `queries.rs::far_rays_end_and_hit` — `ray_cast_surface` looped forever once the hit was about 1 km away, and both casts stopped advancing along rays millions of metres long.
//! - `queries.rs::bad_query_shapes_find_nothing`, `queries.rs::ray_cast_edge_cases`, `queries.rs::queries_see_positions_changed_after_the_last_query` — guards: NaN, inverted, negative or infinite query shapes and bad rays find nothing (no panic), and a query after positions change (by hand or by a step) sees the new ones.
//! - `snapshot.rs::bad_saved_data_is_an_error` — corrupt saves (version, column lengths, state beyond the limit, bad walls or parameters, list positions or skin, spring, handle, tag, emitter and drain data) are errors; a load once rebuilt the saved lists at any saved radius, so a crafted file could ask for one giant cell.
//! - `snapshot.rs::mangled_saved_text_never_panics` — guard: randomly mangled save text is an error, never a panic.
//! - `render.rs::bad_input_is_an_error_not_a_panic` — a NaN radius, a zero zoom or a colour slice of the wrong length is an `Error`, not a panic.
//! - `coupling.rs::bad_colliders_are_skipped_and_reported`, `coupling.rs::a_body_removed_mid_simulation_is_tolerated` — non-finite poses and degenerate shapes are skipped and reported; a body removed mid-run is no panic.
//! - `src/coupling/` unit test `rapier_substeps_is_validated` — an out-of-range `rapier_substeps` is refused.
//!
//! ## Neighbour lists, hash and reuse
//!
//! - `regressions.rs::nan_from_a_hook_forces_a_list_rebuild` — a NaN written by a hook passed the reuse check (`f32::max` drops NaN): NaN spread, and the repaired particle was missing from the reused lists.
//! - `src/exec.rs::max_map_keeps_nan_and_the_maximum`, `src/world/lists.rs::a_nan_position_asks_for_a_rebuild` — the same fix at unit level: the reuse maximum keeps a NaN in any chunk.
//! - `neighbors.rs::reused_lists_hold_every_pair_within_h` — guard: fails if the reuse bound (`skin·h/2`, `LIST_MARGIN`) is loosened, reorders included.
//! - `neighbors.rs::obstacles_see_a_current_hash_when_lists_are_reused` — a hook must find every particle through the hash in every substep, also while the lists are reused.
//! - `neighbors.rs::neighbourhoods_denser_than_the_gather_buffer_match_brute_force` — rows over the 512-candidate gather buffer take the direct path; fails if a refill after a direct row is skipped.
//! - `neighbors.rs::a_clump_at_one_point_is_capped_and_counted` — guard: rows are capped at `MAX_NEIGHBORS` and the capped particles counted.
//! - `src/grid.rs::renumbering_equals_a_rebuild_of_the_reordered_particles`, `src/grid.rs::floor_matches_f64_floor` — guards of the reorder's renumbering and of the cell coordinate.
//!
//! ## Solver stability: the hard cases (`tests/hard_cases.rs`)
//!
//! Every case asserts after every step: no NaN, no particle lost or outside the container,
//! kinetic energy below what the scene can supply. The fixes they forced (commit "Fixes
//! found by the hard cases") are pinned by:
//! - `a_sharp_wedge_does_not_leak` — particles leaked through an acute corner of two walls; extraction now alternates between them and falls back to the previous position.
//! - `very_high_viscosity` — σ = β = 1e4: the case that forced the viscosity stability limiter (explicit impulses overshoot).
//! - `gauss_seidel_at_high_stiffness` — the case that forced Gauss–Seidel's stability limiter.
//! - `all_particles_spawned_at_one_point` — a clump at one point must open into a bounded burst and settle: the `MAX_DISPLACEMENT` clamp.
//! - `one_particle` — a lone particle must end on the floor, less than a tenth of a spacing above it (the contact extracts onto the wall instead of undoing the normal motion, which left particles hovering).
//! - `two_coincident_particles` — coincident particles separate (deterministic direction, no NaN); also `invariants.rs::coincident_particles_separate_without_nan`.
//!
//! The others are guards of the same invariants at extremes: `a_column_200_particles_deep_at_default_settings`, `a_tenth_of_a_second_per_frame`, `very_high_stiffness`, `thrown_at_100_h_per_second_into_a_wall`, `zero_particles`, `far_from_the_origin_positive`, `far_from_the_origin_negative`, `a_drop_from_great_height`, `near_zero_gravity`, `a_sudden_gravity_flip`, `removing_half_the_particles_mid_run`, `spawning_into_an_already_compressed_region`, `pixel_units`, `most_substeps_and_iterations`, `zero_stiffness_is_a_gas_of_points`; and `far_stale_list_entry_adds_nothing_to_viscosity` (listed above).
//!
//! ## Rest state and accuracy
//!
//! - `density.rs::settled_density` — a settled pool sat at 0.80 ρ₀ before the rest tension and incompressibility pressure; now within 1%.
//! - `validation.rs::released_block_stays_at_rest_density_at_every_preset` — Clavet's always-repulsive near-pressure made a block spawned at ρ₀ expand; it must not rise.
//! - `coupling.rs::a_floating_body_at_rest_stays_at_rest` — a body at rest must not drift or gain energy from its contacts.
//! - `memory.rs::a_settled_world_allocates_nothing_per_step` — guard: no allocation per step once warm.
//!
//! ## The rapier coupling
//!
//! Issue 22, classes 3 to 6: see the table above (`tests/tunnelling.rs`). Besides:
//! - `coupling.rs::long_frames_do_not_miss_a_floor_below_the_liquid` — the liquid's box ignored gravity and the relaxation, so with long frames a floor more than `h` below the liquid was skipped and the liquid fell through.
//! - `tunnelling.rs::fast_spin_with_default_rapier_substeps_sweeps_only_the_real_turn` — the coupling swept `ω·dt` (whole turns) where rapier turned the body only `n·atan(ω·dt/n)`.
//! - `src/coupling/` unit tests `turns_unwrap_to_rapier_estimate`, `motion_turn_matches_rapier_for_fast_spins`, `motion_ends_exactly_at_its_end_pose` — the same turn at unit level; `Motion::at(1)` is exactly the end pose.
//! - `coupling.rs::thin_walls_stop_particles_faster_than_h_per_substep`, `coupling.rs::sharp_corner_of_a_segment_container_does_not_leak`, `coupling.rs::every_shape_kind_keeps_liquid_out` — guards: thin shapes and segment corners hold particles moving several `h` per substep.
//! - `coupling.rs::light_floating_box_rests_at_every_preset` — the impulses reached a body once per frame, an explicit coupling at the frame rate: a light floating box buzzed at 0.1–0.6 m/s at every preset (and never came to rest away from the defaults); bodies now answer within the frame (`src/coupling/response.rs`, whose unit tests pin the motion).
//! - `coupling.rs::broad_phase_path_matches_the_full_scan`, `coupling.rs::coupled_steps_are_identical_on_any_thread_count` — guards: the broad-phase path and the thread count change no bit.
//!
//! ## Effects
//!
//! - `effects.rs::springs_born_at_h_need_plasticity` — springs born at rest length `h` without plasticity were accepted; they are refused.
//! - `effects.rs::touching_colours_meet_in_the_middle` — colour mixing rounded each frame's change to a whole level, so colours stopped about 30 levels apart.
//! - `src/effects/emitters.rs::burst_spots_are_a_spacing_apart_even_without_velocity` — a burst from a point emitter without velocity put every particle on one spot.
//! - `src/effects/emitters.rs::burst_cells_match_the_pairwise_check` — the hashed crowding check (class 8) agrees with the pairwise one.
//! - `effects.rs::effects_that_are_off_allocate_nothing`, `effects.rs::colours_do_not_mix_without_the_effect_or_at_rate_zero`, `effects.rs::colour_mixing_is_the_same_on_any_thread_count` — guards: an effect that is off costs and changes nothing; mixing is deterministic.
//!
//! ## Determinism across threads and instruction sets
//!
//! - `determinism.rs::same_hash_on_1_2_and_8_threads`, `determinism.rs::same_hash_without_the_parallel_feature`, `determinism.rs::every_instruction_set_gives_the_committed_hash` — the committed `EXPECTED_HASH` on every thread count and build; CI runs it for aarch64 (QEMU), with glam's `scalar-math` (which did not compile before issue 19's fix) and, through `wasm-check`, for wasm32 with and without SIMD128 (whose row-sum order once differed).
//! - `determinism.rs::baseline_and_avx2_agree_on_clumps_and_coincident_particles` — the baseline and AVX2 builds agree on clumps, coincident pairs and every row length mod 8.
//! - `src/lanes.rs::builds_agree_bit_for_bit`, `sums_agree_on_awkward_values`, `first_sets_the_lanes_below_n`, `octets_pad_the_last_with_the_particle`, `row_sums_agree_on_both_builds_at_every_length`; `src/neighbors.rs::avx2_accept_matches_scalar` — the lane ops, masks, padding and row sums of both builds, op by op.
//!
//! ## Rendering
//!
//! - `render.rs::non_finite_positions_are_not_drawn`, `render.rs::zero_size_target_skips_the_frame` — a NaN or infinite particle and a zero-size target draw nothing instead of failing.
//! - `shaders.rs::every_entry_point_translates_to_glsl_es_300`, `render.rs::vulkan_and_gl_agree` — guards of the WebGL2 / GLES 3 path: every shader translates to GLSL ES 3.00, and GL draws what Vulkan draws.
//!
//! ## Walls
//!
//! - `regressions.rs::drops_do_not_hang_from_a_ceiling`, `regressions.rs::drops_do_not_hang_in_a_top_corner` — a ceiling mirrored the liquid's tension like a floor, and held a lone particle or a splashed drop of 16 against itself indefinitely (a line of liquid on the lid of a dam-break tank); with the share taken for a corner's two walls together, a top corner still held three particles.
//! - `src/step/boundary.rs::a_push_too_small_to_have_a_length_gives_no_nan` — the wall friction took a push of about 1e-24 m, whose length underflows, as `push / 0`, and a resting particle became NaN (found with the carried incompressibility pressure).
//!
//! ## The demo's input
//!
//! - `demo_input.rs::one_finger_pours_two_fingers_push_at_their_centroid` — a finger that pressed a button must not pour, even when it moves, until it lifts.

mod common;

use sph2d::glam::Vec2;
use sph2d::{Container, Error, FluidParams, FluidWorld};

/// cargo-fuzz crash d75c748d: a disc spawned around y = 6e34 and a linear viscosity of
/// 8e34 were accepted; the viscosity impulse overflowed f32 and the next step produced NaN.
/// Now both are rejected (positions beyond MAX_STATE_MAGNITUDE, viscosity beyond 1e9) and
/// the step stays finite.
#[test]
fn fuzz_d75c748d_huge_coordinates_and_viscosity_gave_nan() {
    let walls = Container::aabb(Vec2::splat(-1.0), Vec2::splat(1.0))
        .unwrap()
        .with_friction(0.3)
        .unwrap();
    let mut world = FluidWorld::new(FluidParams::default(), walls).unwrap();
    let p = world.particles_mut();
    p.spawn_disc(Vec2::new(0.9736213, 0.7470588), 0.7470588, 0.7783088)
        .unwrap();
    assert!(p.spawn_disc(Vec2::splat(f32::NAN), 0.747, 0.747).is_err());
    assert!(matches!(
        p.spawn_disc(
            Vec2::new(0.7470588, 6.206322e34),
            8.0959105e34,
            8.0959105e34
        ),
        Err(Error::InvalidParameter { name: "center", .. })
    ));
    let mut params = world.params().clone();
    params.viscosity_linear = 8.0959105e34;
    assert!(matches!(
        world.set_params(params),
        Err(Error::InvalidParameter {
            name: "viscosity_linear",
            ..
        })
    ));
    world.step(0.8568627).unwrap();
    assert!(world.particles().positions().iter().all(|x| x.is_finite()));
    // Huge values written directly are caught by the step, which then changes nothing.
    world.particles_mut().velocities_mut()[0] = Vec2::new(3e30, 0.0);
    assert!(matches!(
        world.step(1.0 / 60.0),
        Err(Error::StateOutOfRange {
            particle: 0,
            field: "velocity",
            ..
        })
    ));
}

/// Review of the Verlet lists: a NaN written by an obstacle hook passed the reuse check
/// (`f32::max` drops NaN), so the lists kept pointing at the NaN particle (NaN spread to
/// its neighbours within the step) and, once the user repaired the position, the repaired
/// particle was missing from the reused lists.
#[test]
fn nan_from_a_hook_forces_a_list_rebuild() {
    struct Poison(bool);
    impl sph2d::Obstacles for Poison {
        fn collide(&mut self, s: sph2d::SubstepView<'_>) {
            if self.0 && s.index == 1 {
                s.positions[0] = Vec2::NAN;
                self.0 = false;
            }
        }
    }
    let params = FluidParams::default();
    let h = params.interaction_radius;
    let mut world = common::still_pool(params, 1.0, 0.3, 1.0);
    for _ in 0..120 {
        world.step(1.0 / 60.0).unwrap();
    }
    let safe = world.particles().positions()[0];
    world.step_with(1.0 / 60.0, &mut Poison(true)).unwrap();
    let bad = |w: &FluidWorld| {
        w.particles()
            .positions()
            .iter()
            .filter(|p| !p.is_finite())
            .count()
    };
    assert_eq!(bad(&world), 1, "NaN spread within the step");
    assert!(world.step(1.0 / 60.0).is_err());
    world.particles_mut().positions_mut()[0] = safe;
    world.particles_mut().velocities_mut()[0] = Vec2::ZERO;
    for _ in 0..10 {
        world.step(1.0 / 60.0).unwrap();
        assert_eq!(bad(&world), 0);
        let start = world.particles().previous_positions();
        for (i, &p) in start.iter().enumerate() {
            for (j, &q) in start.iter().enumerate() {
                if i != j && p.distance(q) < h {
                    assert!(
                        world.neighbors().of(i).contains(&(j as u32)),
                        "pair ({i}, {j}) missing after the repair"
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Issue 22, "Break it on purpose". Each class, its tests; the coupling's classes (fast and
// rotating bodies, first-frame emitters, the broad-phase path, stickiness) are pinned in
// `tests/tunnelling.rs`, the random rapier scenes in its property test.
// ---------------------------------------------------------------------------------------

fn unit_box() -> Container {
    Container::aabb(Vec2::splat(-1.0), Vec2::splat(1.0)).unwrap()
}

/// Steps `world` for `frames` frames and asserts what the README promises: every step
/// either returns `Ok` with every particle finite, or returns an error and leaves the
/// state as it was.
fn step_never_nan(world: &mut FluidWorld, frames: usize) -> usize {
    let mut errors = 0;
    for frame in 0..frames {
        let before = world.particles().state_hash();
        match world.step(1.0 / 60.0) {
            Ok(_) => {
                let p = world.particles();
                assert!(
                    p.positions()
                        .iter()
                        .chain(p.velocities())
                        .all(|v| v.is_finite()),
                    "frame {frame}: Ok step left a non-finite state"
                );
                if let Some(t) = p.temperatures() {
                    assert!(
                        t.iter().all(|t| t.is_finite()),
                        "frame {frame}: temperature"
                    );
                }
            }
            Err(_) => {
                errors += 1;
                assert_eq!(
                    world.particles().state_hash(),
                    before,
                    "a failed step moved"
                );
            }
        }
    }
    errors
}

/// Class 1: a hand-made `HalfPlane` (its fields are public) with a non-unit or non-finite
/// normal, or an offset beyond the state limit, was accepted by `with_half_plane` and the
/// world stepped into NaN. The world now refuses such a container, at `new` and at
/// `set_container` (which keeps the old walls).
#[test]
fn hand_made_half_planes_are_refused_by_the_world() {
    use sph2d::HalfPlane;
    let bad = [
        HalfPlane {
            normal: Vec2::new(0.0, 10.0),
            offset: 0.0,
        },
        HalfPlane {
            normal: Vec2::new(0.0, 0.5),
            offset: 0.0,
        },
        HalfPlane {
            normal: Vec2::ZERO,
            offset: 0.0,
        },
        HalfPlane {
            normal: Vec2::new(f32::NAN, 1.0),
            offset: 0.0,
        },
        HalfPlane {
            normal: Vec2::Y,
            offset: f32::INFINITY,
        },
        HalfPlane {
            normal: Vec2::Y,
            offset: -1e13,
        },
        HalfPlane {
            normal: Vec2::Y,
            offset: f32::NAN,
        },
    ];
    let mut world = FluidWorld::new(FluidParams::default(), unit_box()).unwrap();
    world
        .particles_mut()
        .spawn_block(Vec2::splat(-0.5), Vec2::splat(0.5), 0.05)
        .unwrap();
    for plane in bad {
        let walls = unit_box().with_half_plane(plane);
        assert!(
            matches!(
                FluidWorld::new(FluidParams::default(), walls.clone()),
                Err(Error::InvalidParameter { .. })
            ),
            "{plane:?} accepted by new"
        );
        assert!(
            world.set_container(walls).is_err(),
            "{plane:?} accepted by set_container"
        );
        assert_eq!(world.container(), &unit_box(), "the old walls must stay");
    }
    // A slightly tilted hand-made unit normal is fine.
    let n = Vec2::new(0.1, 1.0).normalize();
    let ok = unit_box().with_half_plane(HalfPlane {
        normal: n,
        offset: -0.9,
    });
    world.set_container(ok).unwrap();
    assert_eq!(step_never_nan(&mut world, 10), 0);
}

/// Class 1: `HalfPlane::new` through a huge but finite point made an offset of ∞ (and
/// `Container::aabb` with corners near 1e37 walls the particles were thrown to). Points
/// and corners beyond the state limit are now refused; at the limit the offset is finite.
#[test]
fn walls_beyond_the_state_limit_are_refused() {
    use sph2d::HalfPlane;
    for m in [2e12f32, 1e20, 1e37, f32::MAX] {
        assert!(HalfPlane::new(Vec2::new(m, m), Vec2::ONE).is_err(), "{m}");
        assert!(HalfPlane::new(Vec2::new(-m, 0.0), Vec2::X).is_err(), "{m}");
        assert!(
            Container::aabb(Vec2::new(m, 0.0), Vec2::new(2.0 * m, 1.0)).is_err(),
            "{m}"
        );
        assert!(
            Container::aabb(Vec2::new(-m, 0.0), Vec2::new(1.0, 1.0)).is_err(),
            "{m}"
        );
    }
    let w = HalfPlane::new(Vec2::splat(1e12), Vec2::ONE).unwrap();
    assert!(w.offset.is_finite());
    assert!(unit_box().with_half_plane(w).validate().is_ok());
}

/// Class 1: a container far from the particles (within the state limit) throws them a
/// long way in one substep. Each step either stays finite or is refused; never an `Ok`
/// step with NaN. Distances from a few metres to the limit, on both sides and both axes.
#[test]
fn a_container_far_from_the_liquid_never_gives_nan() {
    for d in [5.0f32, 1e3, 1e6, 1e9, 1e11, 9e11] {
        for (min, max) in [
            (Vec2::new(d, 0.0), Vec2::new(1.1 * d, 1.0)),
            (Vec2::new(-1.1 * d, -1.1 * d), Vec2::new(-d, -d)),
            (Vec2::new(0.0, d), Vec2::new(1.0, 1.1 * d)),
        ] {
            let walls = Container::aabb(min, max).unwrap();
            let mut world = FluidWorld::new(FluidParams::default(), walls).unwrap();
            world
                .particles_mut()
                .spawn_block(Vec2::ZERO, Vec2::splat(0.5), 0.04)
                .unwrap();
            step_never_nan(&mut world, 6);
        }
    }
}

/// Class 1: temperatures near `f32::MAX` written through `temperatures_mut` passed the
/// step's finiteness check, and the diffusion's differences overflowed to NaN. The step
/// now refuses temperatures beyond `MAX_TEMPERATURE_MAGNITUDE` (1e9 K) and changes
/// nothing; at the limit it stays finite.
#[test]
fn temperatures_beyond_the_limit_are_refused() {
    let mut params = FluidParams::default();
    params.effects.temperature = Some(Default::default());
    for (value, refused) in [
        (f32::MAX, true),
        (-3e38, true),
        (1e10, true),
        (f32::INFINITY, true),
        (f32::NAN, true),
        (sph2d::MAX_TEMPERATURE_MAGNITUDE, false),
        (-sph2d::MAX_TEMPERATURE_MAGNITUDE, false),
    ] {
        let mut world = FluidWorld::new(params.clone(), unit_box()).unwrap();
        let p = world.particles_mut();
        p.spawn_block(Vec2::splat(-0.5), Vec2::splat(0.0), 0.04)
            .unwrap();
        let t = p.temperatures_mut();
        t[0] = value;
        t[1] = -value;
        let result = world.step(1.0 / 60.0);
        assert_eq!(result.is_err(), refused, "{value}: {result:?}");
        if refused {
            let e = result.unwrap_err();
            assert!(
                matches!(
                    e,
                    Error::StateOutOfRange {
                        field: "temperature",
                        ..
                    } | Error::NonFiniteState {
                        field: "temperature",
                        ..
                    }
                ),
                "{value}: {e:?}"
            );
            assert!(e.to_string().contains("temperature"), "{e}");
        } else {
            assert_eq!(step_never_nan(&mut world, 20), 0, "{value}");
        }
    }
}

/// Class 1: `spawn_disc` returned `Ok` with particles beyond the state limit (a centre
/// within it plus a radius that took the disc past it), and the next step failed. Such a
/// disc is now refused, on every side; at the limit the step runs.
#[test]
fn discs_beyond_the_state_limit_are_refused() {
    let m = sph2d::MAX_STATE_MAGNITUDE;
    let mut world = FluidWorld::new(FluidParams::default(), Container::unbounded()).unwrap();
    for center in [
        Vec2::new(0.9 * m, 0.0),
        Vec2::new(0.0, -0.9 * m),
        Vec2::new(-0.95 * m, 0.95 * m),
    ] {
        let r = world.particles_mut().spawn_disc(center, 0.2 * m, 0.05 * m);
        assert!(
            matches!(r, Err(Error::InvalidParameter { name: "radius", .. })),
            "{r:?}"
        );
    }
    assert_eq!(world.particles().len(), 0);
    world
        .particles_mut()
        .spawn_disc(Vec2::new(0.5 * m, 0.0), 0.4 * m, 0.1 * m)
        .unwrap();
    assert!(!world.particles().is_empty());
    world.step(1.0 / 60.0).unwrap();
}

/// Class 7: a zero-width `spawn_block` with a tiny spacing did not return (its particle
/// count was 0, so the size check passed, while the other axis saturated and its empty
/// loop ran ~2⁶⁴ times). Blocks thinner than one spacing on either axis now return an
/// empty range at once, however large the other axis's count.
#[test]
fn zero_width_blocks_return_at_once() {
    let mut world = FluidWorld::new(FluidParams::default(), unit_box()).unwrap();
    let p = world.particles_mut();
    for spacing in [1e-30f32, 1e-20, 1e-9, f32::MIN_POSITIVE] {
        for (min, max) in [
            (Vec2::ZERO, Vec2::new(0.0, 1.0)),
            (Vec2::ZERO, Vec2::new(1.0, 0.0)),
            (Vec2::new(-1e12, 0.0), Vec2::new(1e12, 0.0)),
            (Vec2::new(0.0, -1e12), Vec2::new(spacing * 0.5, 1e12)),
        ] {
            let r = p.spawn_block(min, max, spacing);
            assert!(
                matches!(&r, Ok(r) if r.is_empty()),
                "{min} {max} {spacing}: {r:?}"
            );
        }
        // A thin block that does hold lattice points is still refused by its count.
        assert!(matches!(
            p.spawn_block(Vec2::ZERO, Vec2::new(spacing * 2.0, 1.0), spacing),
            Err(Error::TooManyParticles { .. })
        ));
    }
    assert!(p.is_empty());
}

/// Class 8: an emitter at its documented maximum rate (1e7 per second: 166,666 particles in
/// one 1/60 s frame) checked each spot against every particle spawned earlier in the frame,
/// quadratic in the burst (19.8 s for that frame). The check is now hashed (linear; the
/// `emitter_burst` bench in `benches/step.rs` times it); here: the whole burst is
/// accounted for, and no two of its particles are closer than the crowding radius.
#[test]
fn an_emitter_at_the_maximum_rate_spawns_its_whole_burst() {
    use sph2d::effects::{Emitter, EmitterShape};
    let params = FluidParams::default();
    let spacing = params.rest_spacing();
    let mut world = FluidWorld::new(params, Container::unbounded()).unwrap();
    world
        .add_emitter(
            Emitter::new(EmitterShape::Point(Vec2::ZERO), Vec2::new(0.0, -2.0), 1e7).unwrap(),
        )
        .unwrap();
    // A second emitter whose segment slots repeat within the frame: most of its burst
    // lands on spots taken earlier in the same frame and must be refused.
    world
        .add_emitter(
            Emitter::new(
                EmitterShape::Segment(Vec2::new(5.0, 0.0), Vec2::new(5.0 + 10.5 * spacing, 0.0)),
                Vec2::ZERO,
                6000.0,
            )
            .unwrap(),
        )
        .unwrap();
    let stats = world.step(1.0 / 60.0).unwrap().clone();
    assert_eq!(stats.emitted + stats.emit_skipped, 166_666 + 100);
    assert!(stats.emitted >= 166_666, "{stats:?}");
    assert!(
        stats.emit_skipped >= 90,
        "the repeated slots were not refused: {stats:?}"
    );
    // The segment has 10 slots: one particle each, the other 90 spots of its burst refused.
    let seg = world
        .particles()
        .positions()
        .iter()
        .filter(|p| p.x > 4.0)
        .count();
    assert_eq!(seg, 10);
}

/// Class 2: public helpers of the grid overflowed (`for_each_in_rect` multiplied two
/// wrapped spans), indexed out of bounds (`bucket_range` beyond the table or before a
/// build), and `Neighbors::build` with a grid built from other positions indexed past the
/// ends. They are now total, or return a clear error.
#[test]
fn grid_and_neighbour_helpers_never_panic() {
    use sph2d::{Neighbors, SpatialHash};
    let mut grid = SpatialHash::new();
    assert!(grid.bucket_range(0).is_empty());
    assert!(grid.bucket_range(u32::MAX).is_empty());
    let _ = grid.cell_neighborhood(i32::MAX, i32::MIN);
    let pos: Vec<Vec2> = (0..50).map(|i| Vec2::new(i as f32 * 0.03, 0.0)).collect();
    for h in [0.1f32, 1e-30, 1e30, f32::MIN_POSITIVE, f32::MAX] {
        grid.build(&pos, h);
        assert!(grid.bucket_range(u32::MAX).is_empty());
        let extremes = [
            (Vec2::splat(-f32::MAX), Vec2::splat(f32::MAX)),
            (Vec2::splat(-1e30), Vec2::splat(1e30)),
            (Vec2::new(-1e12, 0.0), Vec2::new(1e12, 1e-30)),
            (Vec2::ZERO, Vec2::ZERO),
            (Vec2::splat(3.0), Vec2::splat(-3.0)),
        ];
        for (min, max) in extremes {
            let mut n = 0;
            grid.for_each_in_rect(min, max, |_| n += 1);
            assert!(n <= pos.len(), "{h}: {min} {max} visited {n}");
        }
        let mut all = 0;
        grid.for_each_in_rect(Vec2::splat(-f32::MAX), Vec2::splat(f32::MAX), |_| all += 1);
        assert_eq!(
            all,
            pos.len(),
            "{h}: the whole plane must visit every particle once"
        );
    }
    grid.build(&pos, 0.1);
    let mut lists = Neighbors::new();
    for other in [
        &pos[..10],
        &[][..],
        &[pos.clone(), pos.clone()].concat()[..],
    ] {
        assert!(matches!(
            lists.build(&grid, other, 0.1),
            Err(Error::LengthMismatch {
                name: "positions",
                ..
            })
        ));
        assert!(lists.is_empty());
    }
    // Same count, other positions: lists that may miss pairs, but no panic.
    let moved: Vec<Vec2> = pos.iter().map(|p| *p * 7.0 + Vec2::Y).collect();
    lists.build(&grid, &moved, 0.1).unwrap();
    assert_eq!(lists.len(), pos.len());
}

/// Class 2: public parameter helpers on extreme but finite arguments (overflow checks on,
/// as in a user's debug build): none may panic, and what they return is either finite or
/// refused by `validate`.
#[test]
fn parameter_helpers_are_total() {
    use sph2d::{lattice_density, lattice_sums, Quality};
    let extremes = [
        0.0f32,
        -0.0,
        f32::MIN_POSITIVE,
        1e-30,
        1e-3,
        1.001e-3,
        0.5,
        1.0,
        1e3,
        1e30,
        f32::MAX,
        -1.0,
        -f32::MAX,
        f32::INFINITY,
        f32::NAN,
    ];
    let p = FluidParams::default();
    for &x in &extremes {
        let _ = lattice_sums(x);
        let _ = lattice_density(x);
        for q in [Quality::Fast, Quality::Balanced, Quality::Accurate] {
            let r = p.with_resolution(x).with_quality(q);
            if r.validate().is_ok() {
                assert!(
                    r.rest_spacing().is_finite() && r.rest_spacing() > 0.0,
                    "{x}"
                );
                let _ = r.rest_tension_ratio();
            }
        }
        let s = p.scaled(x);
        if s.validate().is_ok() {
            assert!(s.rest_spacing().is_finite(), "{x}");
        }
        for &y in &extremes {
            let mut a = p.clone();
            a.adaptive_substeps = Some(0.5);
            let n = a.substeps_for(x, y);
            assert!((1..=64).contains(&n), "{x} {y}: {n}");
            // Out-of-range public fields (which `validate` refuses) must not panic either.
            for substeps in [0, 65, u32::MAX] {
                a.substeps = substeps;
                a.adaptive_substeps = Some(x);
                assert!(a.substeps_for(y, x) <= 64, "{substeps} {x} {y}");
            }
            let mut q = p.clone();
            q.rest_density = x;
            q.interaction_radius = y;
            if q.validate().is_ok() {
                assert!(q.rest_spacing().is_finite(), "{x} {y}");
            }
        }
    }
}

/// Class 2: `Effects::particle_colors` with an empty liquid list (which `validate`
/// refuses, but the field is public) indexed an empty palette.
#[test]
fn particle_colors_with_an_empty_liquid_list() {
    let mut params = FluidParams::default();
    params.effects.liquids = Some(Vec::new());
    let mut world = FluidWorld::new(FluidParams::default(), unit_box()).unwrap();
    world
        .particles_mut()
        .spawn_block(Vec2::splat(-0.2), Vec2::splat(0.2), 0.05)
        .unwrap();
    world.particles_mut().kinds_mut()[3] = 200;
    let mut out = Vec::new();
    params.effects.particle_colors(world.particles(), &mut out);
    assert_eq!(out.len(), world.particles().len());
}

/// The highest particle 2 s after a square drop of `side × side` particles is spawned at
/// rest in a 2 m × 1 m box, the particle of lattice cell `(i, j)` at `at(i, j, spacing)`.
fn highest_after_two_seconds(
    q: sph2d::Quality,
    side: usize,
    at: impl Fn(usize, usize, f32) -> Vec2,
) -> f32 {
    let p = FluidParams::default().with_quality(q);
    let s = p.rest_spacing();
    let tank = Container::aabb(Vec2::ZERO, Vec2::new(2.0, 1.0)).unwrap();
    let mut w = FluidWorld::new(p, tank).unwrap();
    for i in 0..side {
        for j in 0..side {
            w.particles_mut().spawn(at(i, j, s), Vec2::ZERO).unwrap();
        }
    }
    for _ in 0..120 {
        w.step(1.0 / 60.0).unwrap();
    }
    w.particles()
        .positions()
        .iter()
        .fold(0.0f32, |m, x| m.max(x.y))
}

/// A ceiling mirrors no tension (`WallSamples::tension_share`): a lone particle and drops
/// of 4, 9 and 16 spawned touching the lid of a box fall, at the Fast and Balanced presets.
/// Before the fix every one of them was still within 1.4 cm of the lid 2 s later.
#[test]
fn drops_do_not_hang_from_a_ceiling() {
    for q in [sph2d::Quality::Fast, sph2d::Quality::Balanced] {
        for side in 1..=4usize {
            let top = highest_after_two_seconds(q, side, |i, j, s| {
                Vec2::new(1.0 + i as f32 * s, 1.0 - (0.5 + j as f32) * s)
            });
            assert!(
                top < 0.2,
                "{q:?}, a drop of {}: still at {top} m",
                side * side
            );
        }
    }
}

/// Each wall mirrors its own share of the tension (`WallSample::tension_push`): drops
/// spawned in the top corners of a box fall. With one share for the corner's two walls
/// together (their summed push, 45° below the horizontal: 0.29 of the tension), a top
/// corner of a dam-break tank held three particles for 25 s.
#[test]
fn drops_do_not_hang_in_a_top_corner() {
    for q in [sph2d::Quality::Fast, sph2d::Quality::Balanced] {
        for side in 1..=3usize {
            for right in [false, true] {
                let top = highest_after_two_seconds(q, side, |i, j, s| {
                    let x = (0.5 + i as f32) * s;
                    let x = if right { 2.0 - x } else { x };
                    Vec2::new(x, 1.0 - (0.5 + j as f32) * s)
                });
                assert!(
                    top < 0.2,
                    "{q:?}, a drop of {} in the {} corner: still at {top} m",
                    side * side,
                    if right { "right" } else { "left" }
                );
            }
        }
    }
}
