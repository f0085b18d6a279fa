//! Stable particle handles and user data through a flowing scene: reorders by cell,
//! emitters adding particles, a drain and lifetimes removing them.

mod common;

use std::collections::HashMap;

use sph2d::effects::{Drain, Emitter, EmitterShape};
use sph2d::glam::Vec2;
use sph2d::{FluidParams, ParticleHandle};

#[test]
fn handles_name_the_same_particle_through_reorders_emitters_and_removals() {
    let params = FluidParams {
        reorder_interval: 2,
        ..FluidParams::default()
    };
    let mut world = common::dam_break(params, 0.6);
    let jet = EmitterShape::Segment(Vec2::new(1.2, 1.5), Vec2::new(1.4, 1.5));
    world
        .add_emitter(Emitter::new(jet, Vec2::new(0.0, -1.0), 300.0).unwrap())
        .unwrap();
    world.add_drain(Drain::new(Vec2::new(2.0, 0.0), Vec2::new(2.4, 0.3)).unwrap());
    // Ground truth: a unique tag per particle (tags follow particles by construction),
    // and the same number as user data.
    let mut next_tag = 0u32;
    // The removed ones' handles must name nobody; removals are counted as they happen.
    let mut tracked: HashMap<ParticleHandle, u32> = HashMap::new();
    let (mut removed, mut dead) = (0usize, 0usize);
    let mut reordered = false;
    for frame in 0..180 {
        {
            let p = world.particles_mut();
            let n = p.len();
            if p.tags().is_none() {
                p.tags_mut();
            }
            // Tag and track the particles that are new since the last frame (tag 0).
            for i in 0..n {
                if p.tags().unwrap()[i] == 0 {
                    next_tag += 1;
                    p.tags_mut()[i] = next_tag;
                    p.user_data_mut()[i] = next_tag as u64 * 3;
                    let h = p.handle(i).unwrap();
                    assert!(tracked.insert(h, next_tag).is_none(), "a handle was reused");
                }
            }
            if frame == 100 {
                // Removed by hand, a seventh of them.
                removed += p.remove_where(|i, _, _| i % 7 == 0);
            }
        }
        let before: Vec<u32> = world.particles().tags().unwrap().to_vec();
        let stats = world.step(1.0 / 60.0).unwrap().clone();
        removed += stats.drained + stats.expired;
        let after = world.particles().tags().unwrap();
        reordered |= before.len() == after.len() && before != after;
        let p = world.particles();
        dead = 0;
        for (h, tag) in &tracked {
            match p.index_of(*h) {
                Some(i) => {
                    assert_eq!(p.tags().unwrap()[i], *tag, "frame {frame}");
                    assert_eq!(p.user_data().unwrap()[i], *tag as u64 * 3, "frame {frame}");
                }
                None => dead += 1,
            }
        }
        // Every live particle is tracked, but those emitted in this step (tagged next frame).
        let untagged = p.tags().unwrap().iter().filter(|&&t| t == 0).count();
        assert_eq!(tracked.len() - dead + untagged, p.len(), "frame {frame}");
    }
    assert!(reordered, "the arrays were never reordered");
    assert!(
        removed > 0 && dead == removed,
        "{removed} removed, {dead} dead handles"
    );
    let other = world.particles_mut().handle(0).unwrap();
    world.particles_mut().clear();
    assert_eq!(world.particles().index_of(other), None);
}
