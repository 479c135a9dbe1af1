//! The first solve's initial guess: the hydrostatic pressure of fluid that starts at rest in
//! balance, on either crystal.

use glam::Vec3;

use crate::scene::Scene;

/// How the sites of a crystal line up in runs along an axis.
pub(super) struct Runs<'a> {
    /// A site's integer key for runs along an axis: neighbours in a run along it differ by 2
    /// there, and agree in the other two entries.
    pub key: &'a dyn Fn(Vec3, usize) -> [i64; 3],
    /// The distance to the next site of a run along each axis (m).
    pub pitch: [f64; 3],
    /// The lines beside a site's line along gravity (offsets of the other two key entries,
    /// in axis order) whose runs alongside its own may reach higher: the free surface lies
    /// above the highest of them.
    pub beside: &'a [[i64; 2]],
    /// How far the free surface lies beyond the top site, along each axis (m).
    pub surface: [f64; 3],
    /// Whether a point is a wall's or an obstacle's, where no fluid site can be.
    pub solid: &'a dyn Fn([f64; 3]) -> bool,
}

/// The hydrostatic pressure ρ0 |g| (depth below the free surface) of fluid that starts at rest
/// in balance, as the first pressure solve's initial guess; 0 elsewhere. A particle is in
/// balance when it is at rest, the unbroken run of lattice sites below it ends on a wall or an
/// obstacle, and every run of sites through it across gravity ends on walls or obstacles at
/// both ends (fluid walled in sideways, as in a tank). Fluid with a gap below it falls, and
/// fluid with a free side (a dam-break column) starts moving: their true initial pressure is
/// not hydrostatic, and too high a guess at a free face would push it out in the first step, a
/// push the stopping rule does not see (it measures compression). Depth is counted along
/// gravity through the run above, the surface half a layer above its top site. Gravity
/// along no axis gives no guess. The solve starts from it instead of from 0: a deep column at
/// rest then begins in balance, rather than falling while Jacobi builds its pressure up over
/// hundreds of iterations.
pub(super) fn resting_pressure(
    scene: &Scene,
    runs: &Runs,
    positions: &[Vec3],
    velocities: &[Vec3],
) -> Vec<f32> {
    let mut pressure = vec![0.0f32; positions.len()];
    let g = scene.physics.gravity;
    let axes: Vec<usize> = (0..3).filter(|&a| g[a] != 0.0).collect();
    let [a] = axes[..] else {
        return pressure;
    };
    let at_rest: Vec<usize> = (0..positions.len())
        .filter(|&i| velocities[i] == Vec3::ZERO)
        .collect();
    // Whether the next site beyond `site` along axis `axis` (direction `dir`) is a wall or
    // inside an obstacle.
    let solid_beyond = |site: Vec3, axis: usize, dir: f64| {
        let mut p = [site.x as f64, site.y as f64, site.z as f64];
        p[axis] += dir * runs.pitch[axis];
        p[axis] < scene.domain.min[axis] || p[axis] > scene.domain.max[axis] || (runs.solid)(p)
    };
    // For each axis, the runs of contiguous sites along it: (first, last) site of each
    // particle's run.
    type Lines = std::collections::HashMap<(i64, i64), Vec<(i64, usize)>>;
    let lines_along = |axis: usize| -> Lines {
        let (b, c) = ((axis + 1) % 3, (axis + 2) % 3);
        let mut lines = Lines::new();
        for &i in &at_rest {
            let k = (runs.key)(positions[i], axis);
            lines.entry((k[b], k[c])).or_default().push((k[axis], i));
        }
        for line in lines.values_mut() {
            line.sort_unstable();
        }
        lines
    };
    let runs_of = |lines: &Lines| -> Vec<(usize, usize)> {
        let mut ends = vec![(usize::MAX, usize::MAX); positions.len()];
        for line in lines.values() {
            for run in line.chunk_by(|p, q| q.0 - p.0 == 2) {
                let (lo, hi) = (run[0].1, run[run.len() - 1].1);
                for &(_, i) in run {
                    ends[i] = (lo, hi);
                }
            }
        }
        ends
    };
    let runs_along = |axis: usize| runs_of(&lines_along(axis));
    let up = if g[a] < 0.0 { 1.0 } else { -1.0 };
    let columns = lines_along(a);
    let vertical = runs_of(&columns);
    // The highest site along gravity of the runs beside i's that reach within a layer of it.
    let (b, c) = ((a + 1) % 3, (a + 2) % 3);
    let top_beside = |i: usize, lo: usize, hi: usize| -> f64 {
        let k = (runs.key)(positions[i], a);
        let (klo, khi) = (
            (runs.key)(positions[lo], a)[a],
            (runs.key)(positions[hi], a)[a],
        );
        let mut top = positions[if up > 0.0 { hi } else { lo }][a] as f64;
        for off in runs.beside {
            let Some(line) = columns.get(&(k[b] + off[0], k[c] + off[1])) else {
                continue;
            };
            for run in line.chunk_by(|p, q| q.0 - p.0 == 2) {
                let (rlo, rhi) = (run[0].0, run[run.len() - 1].0);
                if rlo <= khi + 1 && rhi >= klo - 1 {
                    let end = positions[if up > 0.0 {
                        run[run.len() - 1].1
                    } else {
                        run[0].1
                    }][a] as f64;
                    top = if up > 0.0 { top.max(end) } else { top.min(end) };
                }
            }
        }
        top
    };
    let across: Vec<Vec<(usize, usize)>> = [(a + 1) % 3, (a + 2) % 3].map(runs_along).to_vec();
    let rho_g = scene.physics.rest_density * g[a].abs();
    for &i in &at_rest {
        let (lo, hi) = vertical[i];
        let bottom = if up > 0.0 { lo } else { hi };
        let supported = solid_beyond(positions[bottom], a, -up);
        let walled = [(a + 1) % 3, (a + 2) % 3]
            .iter()
            .zip(&across)
            .all(|(&axis, ends)| {
                let (l, h) = ends[i];
                solid_beyond(positions[l], axis, -1.0) && solid_beyond(positions[h], axis, 1.0)
            });
        if supported && walled {
            let surface = top_beside(i, lo, hi) + up * runs.surface[a];
            pressure[i] = (rho_g * (surface - positions[i][a] as f64) * up) as f32;
        }
    }
    pressure
}
