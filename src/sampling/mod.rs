//! From a scene to particles: fluid blocks on a lattice of spacing d = 2r, domain walls and
//! obstacles as static boundary samples that continue the fluid lattice beyond each wall plane
//! (at −½d, −3⁄2d, −5⁄2d, never on it), each with Ψ_b = m: the wall is frozen fluid, so a fluid
//! particle at a face, an edge or a corner starts at ρ0 (`tests/sampling.rs`). Why:
//! `docs/method.md#walls`.

use glam::Vec3;

mod bcc;
mod resting;

use crate::geometry::SdfGrid;
use crate::scene::WALL_LAYERS;
use crate::scene::{Aabb, Scene};

/// An obstacle's solid, as the sampling asks about it.
enum Solid<'a> {
    Box(Aabb),
    Field(&'a SdfGrid),
}

impl Solid<'_> {
    /// Whether p lies inside the solid or less than `clearance` outside it.
    fn contains(&self, p: [f64; 3], clearance: f64) -> bool {
        match self {
            Solid::Box(b) => inside_solid(b, p, clearance),
            Solid::Field(f) => {
                (f.sample(Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)).0 as f64)
                    < clearance - 1e-9
            }
        }
    }
}

/// The signed distance fields of the scene's mesh obstacles, in scene order.
pub fn mesh_sdfs(scene: &Scene) -> Vec<SdfGrid> {
    scene
        .obstacle
        .iter()
        .filter_map(|o| {
            o.geometry
                .as_ref()
                .map(|m| SdfGrid::of(m, o.invert, scene.spacing()))
        })
        .collect()
}

/// Every obstacle's solid in scene order (`sdfs` from `mesh_sdfs`).
fn solids<'a>(scene: &Scene, sdfs: &'a [SdfGrid]) -> Vec<Solid<'a>> {
    let mut fields = sdfs.iter();
    scene
        .obstacle
        .iter()
        .map(|o| match o.geometry {
            Some(_) => Solid::Field(fields.next().expect("one field per mesh obstacle")),
            None => Solid::Box(o.aabb()),
        })
        .collect()
}

/// What a sampler makes of a scene's sites (the fields of `Sampled` it fills).
pub(super) struct Sites {
    pub fluid_positions: Vec<Vec3>,
    pub fluid_velocities: Vec<Vec3>,
    pub fluid_pressures: Vec<f32>,
    pub removed_per_obstacle: Vec<usize>,
    pub removed_overlaps: usize,
    pub boundary_positions: Vec<Vec3>,
    pub obstacle_samples: Vec<std::ops::Range<usize>>,
}

/// Particles of a scene before any step.
#[derive(Clone, Debug)]
pub struct Sampled {
    pub fluid_positions: Vec<Vec3>,
    pub fluid_velocities: Vec<Vec3>,
    /// The first solve's initial guess: hydrostatic for fluid at rest, walled in sideways and
    /// standing on a wall or obstacle, 0 elsewhere (see `resting_pressure`).
    pub fluid_pressures: Vec<f32>,
    pub boundary_positions: Vec<Vec3>,
    /// Fluid particles dropped because they were seeded inside an obstacle.
    pub removed_in_obstacles: usize,
    /// The same per obstacle, in scene order.
    pub removed_per_obstacle: Vec<usize>,
    /// Fluid particles dropped because another block already had a particle there.
    pub removed_overlaps: usize,
    /// The box obstacles' boxes (lower, upper corner), in scene order: the wall contact stops
    /// fluid on their faces as on the domain's planes.
    pub obstacles: Vec<(Vec3, Vec3)>,
    /// The mesh obstacles' signed distance fields, in scene order: the wall contact keeps fluid
    /// on their positive side.
    pub sdfs: Vec<SdfGrid>,
    /// The points the scene's probes read (`probes::ProbePoints`), for the GPU path's buffers,
    /// and those that move with an obstacle.
    pub probe_points: Vec<crate::probes::ProbePoint>,
    pub probe_motion: crate::probes::PointMotion,
    /// The emitters, sinks and open faces.
    pub flows: crate::flows::Flows,
    /// The boundary samples each obstacle holds (scene order): what its motion moves.
    pub obstacle_samples: Vec<std::ops::Range<usize>>,
    /// Each obstacle's prescribed motion (scene order; `None`: it stands still).
    pub motions: Vec<Option<crate::motion::Motion>>,
    /// Each obstacle's rigid body where it floats (the scene's bodies, after its obstacles).
    pub floating: Vec<Option<crate::bodies::RigidBody>>,
    /// The domain's translation: its wall samples are the ones before the obstacles'.
    pub domain_motion: Option<crate::motion::Motion>,
    /// Whether each obstacle (scene order) is a mesh (its contact is a field in `sdfs`) or a
    /// box (in `obstacles`).
    pub mesh_obstacle: Vec<bool>,
}

/// The sites along one axis of a block [lo, hi] on a lattice of `step` from `origin`,
/// origin + (k + ½) step: those whose cell lies inside the block. The block's own lattice has
/// its lower face as the origin; a stretched domain's (`Scene::cubic_steps`) the domain's.
fn lattice_1d(origin: f64, step: f64, lo: f64, hi: f64) -> Vec<f64> {
    let first = ((lo - origin) / step - 1e-6).ceil() as i64;
    let end = ((hi - origin) / step + 1e-6).floor() as i64;
    (first..end)
        .map(|k| origin + (k as f64 + 0.5) * step)
        .collect()
}

/// Samples the fluid blocks; particles inside obstacles are removed and counted, and where
/// blocks overlap the later block's coincident particles are dropped.
pub fn sample_fluid(scene: &Scene) -> (Vec<Vec3>, Vec<Vec3>, usize, usize) {
    let (x, v, inside, overlaps) = sample_fluid_in(scene, &solids(scene, &mesh_sdfs(scene)));
    (x, v, inside.iter().sum(), overlaps)
}

/// The fluid's sites and velocities, the sites dropped inside each obstacle (scene order, each
/// counted at the first that holds it) and those dropped as overlaps.
fn sample_fluid_in(scene: &Scene, solids: &[Solid]) -> (Vec<Vec3>, Vec<Vec3>, Vec<usize>, usize) {
    let d = scene.spacing();
    let steps = scene.cubic_steps();
    let mut positions = Vec::new();
    let mut velocities = Vec::new();
    let mut in_obstacles = vec![0; solids.len()];
    let mut overlaps = 0;
    // Particles closer than half a spacing to an earlier block's particle count as duplicates.
    let mut seen = std::collections::HashSet::new();
    let key = |p: [f64; 3]| [0, 1, 2].map(|a| (p[a] / (0.5 * d)).round() as i64);
    for block in &scene.fluid {
        let b = block.aabb();
        // On a stretched domain every block lies on the walls' lattice, else on its own.
        let axis = |a: usize| match steps {
            Some(st) => lattice_1d(scene.domain.min[a], st[a], b.min[a], b.max[a]),
            None => lattice_1d(b.min[a], d, b.min[a], b.max[a]),
        };
        let (xs, ys, zs) = (axis(0), axis(1), axis(2));
        // A mesh block keeps the lattice sites inside its surface: each stands for its cell,
        // so the cells of the sites inside fill the mesh's volume (a box's are its own).
        let shape = block.geometry.as_ref().map(|m| SdfGrid::of(m, false, d));
        let v = Vec3::new(
            block.velocity[0] as f32,
            block.velocity[1] as f32,
            block.velocity[2] as f32,
        );
        for &z in &zs {
            for &y in &ys {
                for &x in &xs {
                    let p = [x, y, z];
                    if let Some(f) = &shape {
                        let q = Vec3::new(x as f32, y as f32, z as f32);
                        if f.sample(q).0 >= 0.0 {
                            continue;
                        }
                    }
                    if let Some(k) = solids.iter().position(|o| o.contains(p, 0.5 * d)) {
                        in_obstacles[k] += 1;
                        continue;
                    }
                    if !seen.insert(key(p)) {
                        overlaps += 1;
                        continue;
                    }
                    positions.push(Vec3::new(x as f32, y as f32, z as f32));
                    velocities.push(v);
                }
            }
        }
    }
    (positions, velocities, in_obstacles, overlaps)
}

/// A point is inside an obstacle when it lies less than `clearance` outside its box: a fluid
/// particle must keep half a spacing from the obstacle surface, like from a wall.
fn inside_solid(o: &Aabb, p: [f64; 3], clearance: f64) -> bool {
    (0..3).all(|a| p[a] > o.min[a] - clearance + 1e-9 && p[a] < o.max[a] + clearance - 1e-9)
}

/// Wall-aligned coordinates along one axis: `WALL_LAYERS` below lo, the interior sites, and
/// `WALL_LAYERS` above hi. The spacing is stretched to len / round(len / d) so the far wall is
/// also exactly ½ step from the last site (exact when len is a multiple of d).
fn wall_axis(lo: f64, hi: f64, d: f64) -> (Vec<f64>, usize) {
    let (n, di) = crate::lattice::cubic_layers(hi - lo, d);
    // Beyond the planes the layers continue the stretched step (`lattice::cubic_steps`), so
    // that a wall stands as far from the fluid as the fluid's sites from each other. Where the
    // axis fits, d itself (len / n can differ from it by rounding), so fitting domains keep
    // their samples bit for bit.
    let dw = if crate::lattice::stretched(di, d) {
        di
    } else {
        d
    };
    let mut c = Vec::with_capacity(n + 2 * WALL_LAYERS);
    for k in (0..WALL_LAYERS).rev() {
        c.push(lo - (k as f64 + 0.5) * dw);
    }
    for k in 0..n {
        c.push(lo + (k as f64 + 0.5) * di);
    }
    for k in 0..WALL_LAYERS {
        c.push(hi + (k as f64 + 0.5) * dw);
    }
    (c, n)
}

/// Samples the six domain walls (a shell `WALL_LAYERS` deep, every point once) and the
/// obstacles (solid boxes, their outer `WALL_LAYERS` layers).
pub fn sample_boundary(scene: &Scene) -> Vec<Vec3> {
    sample_boundary_in(scene, &mesh_sdfs(scene)).0
}

/// The samples, and the range of them each obstacle holds (scene order).
fn sample_boundary_in(scene: &Scene, sdfs: &[SdfGrid]) -> (Vec<Vec3>, Vec<std::ops::Range<usize>>) {
    let d = scene.spacing();
    let dom = &scene.domain;
    let axes: Vec<(Vec<f64>, usize)> = (0..3)
        .map(|a| wall_axis(dom.min[a], dom.max[a], d))
        .collect();
    let mut out = Vec::new();
    let interior = |k: usize, n: usize| k >= WALL_LAYERS && k < WALL_LAYERS + n;
    // A sample behind an open face (below its lower or above its upper plane) is left out:
    // the face has no wall, and fluid leaving through it is removed (`flows`).
    let open = dom.open_faces();
    let behind_open = |k: [usize; 3]| {
        (0..3).any(|a| {
            (open[2 * a] && k[a] < WALL_LAYERS)
                || (open[2 * a + 1] && k[a] >= WALL_LAYERS + axes[a].1)
        })
    };
    for (kz, &z) in axes[2].0.iter().enumerate() {
        for (ky, &y) in axes[1].0.iter().enumerate() {
            for (kx, &x) in axes[0].0.iter().enumerate() {
                let inside =
                    interior(kx, axes[0].1) && interior(ky, axes[1].1) && interior(kz, axes[2].1);
                if !inside && !behind_open([kx, ky, kz]) {
                    out.push(Vec3::new(x as f32, y as f32, z as f32));
                }
            }
        }
    }
    let mut fields = sdfs.iter();
    let mut ranges = Vec::with_capacity(scene.obstacle.len());
    for o in &scene.obstacle {
        let start = out.len();
        if o.geometry.is_some() {
            let field = fields.next().expect("one field per mesh obstacle");
            mesh_samples(&o.aabb(), field, d, &dom.aabb(), &mut out);
            ranges.push(start..out.len());
            continue;
        }
        let cs: Vec<Vec<f64>> = (0..3)
            .map(|a| {
                let n = ((o.max[a] - o.min[a]) / d).round().max(1.0) as usize;
                let di = (o.max[a] - o.min[a]) / n as f64;
                (0..n).map(|k| o.min[a] + (k as f64 + 0.5) * di).collect()
            })
            .collect();
        let n = [cs[0].len(), cs[1].len(), cs[2].len()];
        let depth = |k: usize, n: usize| k.min(n - 1 - k);
        for (kz, &z) in cs[2].iter().enumerate() {
            for (ky, &y) in cs[1].iter().enumerate() {
                for (kx, &x) in cs[0].iter().enumerate() {
                    let shell = depth(kx, n[0]).min(depth(ky, n[1])).min(depth(kz, n[2]));
                    // Samples outside the domain walls' interior would duplicate wall samples.
                    let p = [x, y, z];
                    if shell < WALL_LAYERS && dom.contains(p) {
                        out.push(Vec3::new(x as f32, y as f32, z as f32));
                    }
                }
            }
        }
        ranges.push(start..out.len());
    }
    (out, ranges)
}

/// A mesh obstacle's samples: the sites of a lattice over its bounds (as a box's, `WALL_LAYERS`
/// more beyond each side for a container) that lie in the solid less than `WALL_LAYERS`
/// spacings deep, and inside the domain. For a mesh of a box whose sides are whole spacings
/// these are the box obstacle's samples.
fn mesh_samples(b: &Aabb, field: &SdfGrid, d: f64, dom: &Aabb, out: &mut Vec<Vec3>) {
    let layers = WALL_LAYERS as f64;
    let cs: Vec<Vec<f64>> = (0..3)
        .map(|a| {
            let n = ((b.max[a] - b.min[a]) / d).round().max(1.0) as i64;
            let di = (b.max[a] - b.min[a]) / n as f64;
            let extra = WALL_LAYERS as i64;
            (-extra..n + extra)
                .map(|k| b.min[a] + (k as f64 + 0.5) * di)
                .collect()
        })
        .collect();
    for &z in &cs[2] {
        for &y in &cs[1] {
            for &x in &cs[0] {
                let q = Vec3::new(x as f32, y as f32, z as f32);
                let phi = field.sample(q).0 as f64;
                if phi < 0.0 && phi > -layers * d && dom.contains([x, y, z]) {
                    out.push(q);
                }
            }
        }
    }
}

/// The first probe that would read nothing, as a message naming it and what would work: a
/// pressure or velocity point more than half a spacing inside an obstacle, a pressure probe's
/// normal pointing into a solid or out of the domain (one spacing along it is not fluid space),
/// or a height gauge whose whole line lies inside obstacles. `sdfs` from `mesh_sdfs`.
pub fn probe_problem(scene: &Scene, sdfs: &[SdfGrid]) -> Option<String> {
    let solid = solids(scene, sdfs);
    let d = scene.spacing();
    let dom = &scene.domain;
    let obstacle_name = |k: usize| match &scene.obstacle[k].name {
        Some(n) => format!("obstacle {n:?}"),
        None => format!("obstacle[{k}]"),
    };
    // Which obstacle holds p deeper than `depth` (a negative clearance).
    let inside = |p: [f64; 3], depth: f64| solid.iter().position(|o| o.contains(p, -depth));
    let in_domain = |p: [f64; 3]| (0..3).all(|a| p[a] > dom.min[a] && p[a] < dom.max[a]);
    for pr in &scene.probe {
        let n = &pr.name;
        match pr.kind.as_str() {
            "pressure" | "velocity" => {
                if let Some(k) = inside(pr.at, 0.5 * d) {
                    return Some(format!(
                        "probe {n:?}: at = {:?} is inside {}, where no fluid can be, so it would read 0: move it onto the obstacle's face or into the fluid's space",
                        pr.at,
                        obstacle_name(k)
                    ));
                }
                if let (Some(nv), "pressure") = (pr.normal, pr.kind.as_str()) {
                    let len = nv.iter().map(|c| c * c).sum::<f64>().sqrt();
                    let ahead: [f64; 3] = std::array::from_fn(|a| pr.at[a] + d * nv[a] / len);
                    let into = inside(ahead, 0.0)
                        .map(obstacle_name)
                        .or_else(|| (!in_domain(ahead)).then(|| "the domain's wall".to_string()));
                    if let Some(what) = into {
                        let flipped = nv.map(|c| if c == 0.0 { 0.0 } else { -c });
                        return Some(format!(
                            "probe {n:?}: normal = {nv:?} points into {what}; the normal points from the face into the fluid (here perhaps {flipped:?})"
                        ));
                    }
                }
            }
            "height" => {
                let steps = ((dom.max[1] - dom.min[1]) / d).ceil().max(1.0) as usize;
                let crosses = (0..steps).any(|k| {
                    let y = dom.min[1] + (k as f64 + 0.5) * d;
                    inside([pr.at[0], y, pr.at[2]], 0.0).is_none()
                });
                if !crosses {
                    return Some(format!(
                        "probe {n:?}: the gauge line at x = {}, z = {} runs inside obstacles over the domain's whole height, so it would never see fluid: move it",
                        pr.at[0], pr.at[2]
                    ));
                }
            }
            _ => {}
        }
    }
    None
}

/// Samples a whole scene.
pub fn sample(scene: &Scene) -> Sampled {
    // Floating bodies are sampled as box obstacles after the scene's own.
    let with_bodies;
    let scene = if scene.body.is_empty() {
        scene
    } else {
        let mut s = scene.clone();
        s.obstacle
            .extend(scene.body.iter().map(crate::scene::Body::as_obstacle));
        with_bodies = s;
        &with_bodies
    };
    let fixed = scene.obstacle.len() - scene.body.len();
    let floating = (0..fixed)
        .map(|_| None)
        .chain(crate::bodies::RigidBody::of(scene).into_iter().map(Some))
        .collect();
    let sdfs = mesh_sdfs(scene);
    let solid = solids(scene, &sdfs);
    let sites = match scene.crystal() {
        Some(crystal) => bcc::sample(scene, &crystal, &sdfs, &solid),
        None => cubic_sites(scene, &sdfs, &solid),
    };
    let probes = crate::probes::ProbePoints::of(scene);
    Sampled {
        removed_in_obstacles: sites.removed_per_obstacle.iter().sum(),
        fluid_positions: sites.fluid_positions,
        fluid_velocities: sites.fluid_velocities,
        fluid_pressures: sites.fluid_pressures,
        boundary_positions: sites.boundary_positions,
        obstacle_samples: sites.obstacle_samples,
        removed_per_obstacle: sites.removed_per_obstacle,
        removed_overlaps: sites.removed_overlaps,
        motions: scene.obstacle_motions(fixed),
        floating,
        domain_motion: scene.domain.motion.clone(),
        mesh_obstacle: scene
            .obstacle
            .iter()
            .map(|o| o.geometry.is_some())
            .collect(),
        obstacles: scene
            .obstacle
            .iter()
            .filter(|o| o.geometry.is_none())
            .map(|o| {
                let v = |a: [f64; 3]| Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32);
                (v(o.min), v(o.max))
            })
            .collect(),
        probe_points: probes.points,
        probe_motion: probes.motion,
        flows: crate::flows::Flows::of(scene),
        sdfs,
    }
}

/// The scene's sites on the simple cubic lattice: the fluid blocks', the walls' and the
/// obstacles' (`sdfs` and `solids` as `sample` makes them).
fn cubic_sites(scene: &Scene, sdfs: &[SdfGrid], solids: &[Solid]) -> Sites {
    let (fluid_positions, fluid_velocities, removed_per_obstacle, removed_overlaps) =
        sample_fluid_in(scene, solids);
    let fluid_pressures = resting_pressure_in(scene, solids, &fluid_positions, &fluid_velocities);
    let (boundary_positions, obstacle_samples) = sample_boundary_in(scene, sdfs);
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

/// The hydrostatic pressure of fluid that starts at rest in balance, 0 elsewhere, on the
/// simple cubic lattice (`resting::resting_pressure` says when a particle is in balance).
pub fn resting_pressure(scene: &Scene, positions: &[Vec3], velocities: &[Vec3]) -> Vec<f32> {
    resting_pressure_in(
        scene,
        &solids(scene, &mesh_sdfs(scene)),
        positions,
        velocities,
    )
}

fn resting_pressure_in(
    scene: &Scene,
    solids: &[Solid],
    positions: &[Vec3],
    velocities: &[Vec3],
) -> Vec<f32> {
    let d = scene.spacing();
    // Site keys on a half-spacing grid (as `sample_fluid` finds duplicates): neighbouring sites
    // differ by 2.
    // On a stretched domain the keys count the walls' lattice steps from its corner.
    let (origin, step) = match scene.cubic_steps() {
        Some(st) => (scene.domain.min, st),
        None => ([0.0; 3], [d; 3]),
    };
    let key = |p: Vec3, _| {
        [0, 1, 2].map(|k| ((p[k] as f64 - origin[k]) / (0.5 * step[k])).round() as i64)
    };
    let solid = |p: [f64; 3]| solids.iter().any(|o| o.contains(p, 0.5 * d));
    let runs = resting::Runs {
        key: &key,
        pitch: step,
        beside: &[],
        surface: step.map(|s| 0.5 * s),
        solid: &solid,
    };
    resting::resting_pressure(scene, &runs, positions, velocities)
}
