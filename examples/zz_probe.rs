use sph2d::glam::Vec2;
use sph2d::*;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: f32 = a[1].parse().unwrap();
    let mut params = FluidParams::default();
    params.stiffness = a[2].parse().unwrap();
    params.near_stiffness = a[3].parse().unwrap();
    params.substeps = a[4].parse().unwrap();
    let tank: f32 = a[5].parse().unwrap();
    params.viscosity_linear = a[6].parse().unwrap();
    params.viscosity_quadratic = a[7].parse().unwrap();
    let secs: usize = a[8].parse().unwrap();
    if let Some(r) = a.get(9) {
        params.rest_density = r.parse().unwrap();
    }
    let s = params.rest_spacing();
    let w = s * (n / 2.0).sqrt();
    let mut world = FluidWorld::new(
        params.clone(),
        Container::aabb(Vec2::ZERO, Vec2::new(w * tank, 3.0 * w)).unwrap(),
    )
    .unwrap();
    world
        .particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(w, 2.0 * w), s)
        .unwrap();
    let mut peak = 0f32;
    for f in 0..secs * 60 {
        world.step(1.0 / 60.0).unwrap();
        let p = world.particles();
        let vmax = p
            .velocities()
            .iter()
            .map(|v| v.length())
            .fold(0.0, f32::max);
        peak = peak.max(vmax);
        if (f + 1) % 60 == 0 {
            let mut d: Vec<f32> = p.densities().to_vec();
            d.sort_by(|a, b| a.partial_cmp(b).unwrap());
            let top = p.positions().iter().map(|x| x.y).fold(0.0, f32::max);
            let ke: f32 = p
                .velocities()
                .iter()
                .map(|v| 0.5 * v.length_squared())
                .sum::<f32>()
                / p.len() as f32;
            println!("t {} vmax {vmax:.2} peak {peak:.2} ke/particle {ke:.4} median rho/rho0 {:.3} p90 {:.3} top {top:.2} depth_layers {:.0} nbrs {:.1}", (f+1)/60, d[d.len()/2] / params.rest_density, d[d.len()*9/10]/params.rest_density, n / (w*tank/s), world.stats().neighbor_pairs as f32 / p.len() as f32);
        }
    }
}
