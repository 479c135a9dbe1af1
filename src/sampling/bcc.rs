//! Sampling on the BCC crystal (`physics.lattice = "bcc"`). One crystal fitted to the domain
//! (`lattice::Crystal`) holds the fluid and the walls: a site inside a fluid block is fluid,
//! and a site up to `BCC_WALL_LAYERS` layers beyond a wall plane is a wall sample, so the fluid
//! at a wall continues the crystal through it and starts at ρ0 in balance, as on the simple
//! cubic lattice. Mesh obstacles are that crystal's sites inside them. A box obstacle or a
//! floating body has a crystal fitted to its own box, so its faces are exact and its samples
//! symmetric about its centre; the fluid keeps half a layer clear of it, as the simple cubic
//! lattice's keeps ½ d.

use glam::Vec3;

use super::{resting, Sites, Solid};
use crate::geometry::SdfGrid;
use crate::lattice::{Crystal, BCC_WALL_LAYERS};
use crate::scene::Scene;

fn vec3(p: [f64; 3]) -> Vec3 {
    Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)
}

/// How far fluid keeps from a solid: half a layer from a box (its own crystal ends half a
/// layer inside its faces), nothing from a mesh (its samples are the fluid's crystal's).
fn clearance(solid: &Solid, crystal: &Crystal) -> f64 {
    match solid {
        Solid::Box(_) => 0.5 * crystal.step.iter().cloned().fold(f64::MAX, f64::min),
        Solid::Field(_) => 0.0,
    }
}

/// Samples the scene on `crystal` (the domain's); `sdfs` and `solids` as `super::sample`
/// makes them, the obstacles (bodies last) in scene order.
pub(super) fn sample(
    scene: &Scene,
    crystal: &Crystal,
    sdfs: &[SdfGrid],
    solids: &[Solid],
) -> Sites {
    let d = scene.spacing();
    let solid_at = |p: [f64; 3]| {
        solids
            .iter()
            .position(|o| o.contains(p, clearance(o, crystal)))
    };
    // The fluid: the domain's sites inside a block, the first block's velocity.
    let mut fluid_positions = Vec::new();
    let mut fluid_velocities = Vec::new();
    let mut removed_per_obstacle = vec![0; solids.len()];
    let mut removed_overlaps = 0;
    let shapes: Vec<Option<SdfGrid>> = scene
        .fluid
        .iter()
        .map(|b| b.geometry.as_ref().map(|m| SdfGrid::of(m, false, d)))
        .collect();
    for (_, p) in crystal.sites(0) {
        let mut holders = scene.fluid.iter().zip(&shapes).filter(|(b, shape)| {
            let bb = b.aabb();
            (0..3).all(|a| p[a] > bb.min[a] && p[a] < bb.max[a])
                && shape.as_ref().is_none_or(|f| f.sample(vec3(p)).0 < 0.0)
        });
        let Some((block, _)) = holders.next() else {
            continue;
        };
        removed_overlaps += holders.count();
        if let Some(k) = solid_at(p) {
            removed_per_obstacle[k] += 1;
            continue;
        }
        let v = block.velocity;
        fluid_positions.push(vec3(p));
        fluid_velocities.push(Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32));
    }
    // The walls: the sites beyond the domain's planes, none behind an open face (it has no
    // wall, and fluid leaving through it is removed, `flows`).
    let n = crystal.layers;
    let open = scene.domain.open_faces();
    let behind_open = |k: [i64; 3]| {
        (0..3).any(|a| (open[2 * a] && k[a] < 0) || (open[2 * a + 1] && k[a] >= n[a]))
    };
    let mut boundary_positions: Vec<Vec3> = crystal
        .sites(BCC_WALL_LAYERS)
        .filter(|&(k, _)| (0..3).any(|a| k[a] < 0 || k[a] >= n[a]) && !behind_open(k))
        .map(|(_, p)| vec3(p))
        .collect();
    // The obstacles, each after the last.
    let dom = &scene.domain;
    let mut fields = sdfs.iter();
    let mut obstacle_samples = Vec::with_capacity(scene.obstacle.len());
    for o in &scene.obstacle {
        let start = boundary_positions.len();
        if o.geometry.is_some() {
            let field = fields.next().expect("one field per mesh obstacle");
            let depth = BCC_WALL_LAYERS as f64 * Crystal::unstretched_step(d);
            boundary_positions.extend(
                crystal
                    .sites(0)
                    .map(|(_, p)| p)
                    .filter(|&p| {
                        let phi = field.sample(vec3(p)).0 as f64;
                        phi < 0.0 && phi > -depth
                    })
                    .map(vec3),
            );
        } else {
            let own = Crystal::fitted(o.min, o.max, d);
            let m = own.layers;
            let depth = |k: [i64; 3]| (0..3).map(|a| k[a].min(m[a] - 1 - k[a])).min().unwrap();
            boundary_positions.extend(
                own.sites(0)
                    .filter(|&(k, p)| depth(k) < BCC_WALL_LAYERS && dom.contains(p))
                    .map(|(_, p)| vec3(p)),
            );
        }
        obstacle_samples.push(start..boundary_positions.len());
    }
    // The resting pressure. Along every axis a run's next site is two layers on; the lines
    // diagonally beside a site's line along gravity hold the layers between, so the surface
    // lies half a layer above the highest top among them.
    let key = |p: Vec3, _| crystal.index([p.x as f64, p.y as f64, p.z as f64]);
    let solid = |p: [f64; 3]| solid_at(p).is_some();
    let runs = resting::Runs {
        key: &key,
        pitch: crystal.step.map(|s| 2.0 * s),
        beside: &[[1, 1], [1, -1], [-1, 1], [-1, -1]],
        surface: crystal.step.map(|s| 0.5 * s),
        solid: &solid,
    };
    let fluid_pressures =
        resting::resting_pressure(scene, &runs, &fluid_positions, &fluid_velocities);
    Sites {
        fluid_positions,
        fluid_velocities,
        fluid_pressures,
        removed_per_obstacle,
        removed_overlaps,
        boundary_positions,
        obstacle_samples,
    }
}
