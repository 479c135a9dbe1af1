//! The signed distance field of a mesh (`SdfGrid`): exact distances to the nearest triangle
//! near the surface, signed by the crossings of each grid row, trilinear between nodes; and
//! the wall contact both paths make with it.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::{TriMesh, SDF_MARGIN, SDF_NODES_PER_SPACING};

/// Where the rows of grid nodes along x cross the mesh: per (y, z) row, the sorted x of its
/// crossings, so a node is inside when an odd number lie below it. Each row is nudged off the
/// node lines by a tiny irrational offset so that it passes no vertex or edge exactly.
fn row_crossings(mesh: &TriMesh, lo: DVec3, cell: f64, ny: usize, nz: usize) -> Vec<Vec<f64>> {
    let nudge = cell * 1e-4 * DVec3::new(0.0, std::f64::consts::SQRT_2, std::f64::consts::PI);
    let mut rows = vec![Vec::new(); ny * nz];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|k| mesh.vertices[k as usize]);
        let (tlo, thi) = (a.min(b).min(c), a.max(b).max(c));
        let range = |t0: f64, t1: f64, o: f64, n: usize| {
            let first = ((t0 - o) / cell).ceil().max(0.0) as i64;
            let last = (((t1 - o) / cell).floor() as i64).min(n as i64 - 1);
            first..=last
        };
        for iz in range(tlo.z, thi.z, lo.z + nudge.z, nz) {
            for iy in range(tlo.y, thi.y, lo.y + nudge.y, ny) {
                let (iy, iz) = (iy as usize, iz as usize);
                let (y, z) = (
                    lo.y + nudge.y + iy as f64 * cell,
                    lo.z + nudge.z + iz as f64 * cell,
                );
                // Barycentric coordinates of (y, z) in the triangle's projection on yz.
                let d = (b.y - a.y) * (c.z - a.z) - (c.y - a.y) * (b.z - a.z);
                if d == 0.0 {
                    continue;
                }
                let u = ((y - a.y) * (c.z - a.z) - (c.y - a.y) * (z - a.z)) / d;
                let v = ((b.y - a.y) * (z - a.z) - (y - a.y) * (b.z - a.z)) / d;
                if u >= 0.0 && v >= 0.0 && u + v <= 1.0 {
                    rows[iy + ny * iz].push(a.x + u * (b.x - a.x) + v * (c.x - a.x));
                }
            }
        }
    }
    for r in &mut rows {
        r.sort_by(f64::total_cmp);
    }
    rows
}

/// The triangles binned by cells of `size` over the grid's box, for the distance queries.
struct TriangleBins {
    lo: DVec3,
    size: f64,
    dims: [usize; 3],
    bins: Vec<Vec<u32>>,
}

impl TriangleBins {
    fn new(mesh: &TriMesh, lo: DVec3, hi: DVec3, size: f64) -> TriangleBins {
        let dims = ((hi - lo) / size).ceil().as_uvec3().max(glam::UVec3::ONE);
        let dims = [dims.x as usize, dims.y as usize, dims.z as usize];
        let mut bins = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
        let key = |p: DVec3, a: usize| {
            (((p[a] - lo[a]) / size).floor().max(0.0) as usize).min(dims[a] - 1)
        };
        for (k, t) in mesh.triangles.iter().enumerate() {
            let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
            let (tlo, thi) = (a.min(b).min(c), a.max(b).max(c));
            for z in key(tlo, 2)..=key(thi, 2) {
                for y in key(tlo, 1)..=key(thi, 1) {
                    for x in key(tlo, 0)..=key(thi, 0) {
                        bins[x + dims[0] * (y + dims[1] * z)].push(k as u32);
                    }
                }
            }
        }
        TriangleBins {
            lo,
            size,
            dims,
            bins,
        }
    }

    /// The distance from p to the nearest triangle in the bins around p's, capped at `size`
    /// (a triangle farther than one bin away is farther than that).
    fn distance(&self, mesh: &TriMesh, p: DVec3) -> f64 {
        let c = [0, 1, 2].map(|a| ((p[a] - self.lo[a]) / self.size).floor() as i64);
        let mut best = self.size;
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (x, y, z) = (c[0] + dx, c[1] + dy, c[2] + dz);
                    if x < 0 || y < 0 || z < 0 {
                        continue;
                    }
                    let (x, y, z) = (x as usize, y as usize, z as usize);
                    if x >= self.dims[0] || y >= self.dims[1] || z >= self.dims[2] {
                        continue;
                    }
                    for &k in &self.bins[x + self.dims[0] * (y + self.dims[1] * z)] {
                        let [a, b, c] =
                            mesh.triangles[k as usize].map(|i| mesh.vertices[i as usize]);
                        best = best.min(point_triangle_distance(p, a, b, c));
                    }
                }
            }
        }
        best
    }
}

/// The distance from p to the triangle abc (Ericson's closest-point regions).
fn point_triangle_distance(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return ap.length();
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return bp.length();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (p - (a + v * ab)).length();
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return cp.length();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (p - (a + w * ac)).length();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (p - (b + w * (c - b))).length();
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    (p - (a + ab * v + ac * w)).length()
}

/// A signed distance field on a regular grid (f32, as both paths read it).
#[derive(Clone, Debug, PartialEq)]
pub struct SdfGrid {
    pub origin: Vec3,
    pub cell: f32,
    pub dims: [u32; 3],
    /// x fastest, then y, then z.
    pub values: Vec<f32>,
}

impl SdfGrid {
    /// The field of `mesh` for particles of spacing `d`: positive on the fluid's side (outside
    /// the mesh, or inside it when `invert`).
    pub fn of(mesh: &TriMesh, invert: bool, d: f64) -> SdfGrid {
        let cell = d / SDF_NODES_PER_SPACING;
        let (lo, hi) = mesh.bounds();
        let lo = lo - DVec3::splat(SDF_MARGIN * d);
        let hi = hi + DVec3::splat(SDF_MARGIN * d);
        let dims = ((hi - lo) / cell).ceil().as_uvec3() + glam::UVec3::ONE;
        let (nx, ny, nz) = (dims.x as usize, dims.y as usize, dims.z as usize);
        // Exact distances within a band of `SDF_MARGIN` spacings of the surface (all that the
        // samples, the fluid's removal and the contact read); beyond it, the band's width.
        let bins = TriangleBins::new(mesh, lo, hi, SDF_MARGIN * d);
        let rows = row_crossings(mesh, lo, cell, ny, nz);
        let values = (0..nx * ny * nz)
            .into_par_iter()
            .map(|k| {
                let (x, y, z) = (k % nx, (k / nx) % ny, k / (nx * ny));
                let p = lo + cell * DVec3::new(x as f64, y as f64, z as f64);
                let dist = bins.distance(mesh, p);
                let row = &rows[y + ny * z];
                let inside = row.partition_point(|&c| c < p.x) % 2 == 1;
                (if inside != invert { -dist } else { dist }) as f32
            })
            .collect();
        SdfGrid {
            origin: lo.as_vec3(),
            cell: cell as f32,
            dims: dims.to_array(),
            values,
        }
    }

    /// φ at x, trilinear between nodes (a point outside the grid reads its nearest boundary
    /// point's), and its gradient (of the trilinear field; not normalised). The twin of
    /// `sdf_sample` in `obstacles.wgsl`: the same operations in the same order.
    pub fn sample(&self, x: Vec3) -> (f32, Vec3) {
        let [nx, ny, nz] = self.dims;
        let top = Vec3::new((nx - 1) as f32, (ny - 1) as f32, (nz - 1) as f32);
        let q = ((x - self.origin) / self.cell).clamp(Vec3::ZERO, top);
        let i = q.floor().min(top - Vec3::ONE).max(Vec3::ZERO);
        let f = q - i;
        let (ix, iy, iz) = (i.x as u32, i.y as u32, i.z as u32);
        let at = |dx: u32, dy: u32, dz: u32| {
            self.values[((ix + dx) + nx * ((iy + dy) + ny * (iz + dz))) as usize]
        };
        let (c000, c100, c010, c110) = (at(0, 0, 0), at(1, 0, 0), at(0, 1, 0), at(1, 1, 0));
        let (c001, c101, c011, c111) = (at(0, 0, 1), at(1, 0, 1), at(0, 1, 1), at(1, 1, 1));
        let c00 = c000 + f.x * (c100 - c000);
        let c10 = c010 + f.x * (c110 - c010);
        let c01 = c001 + f.x * (c101 - c001);
        let c11 = c011 + f.x * (c111 - c011);
        let c0 = c00 + f.y * (c10 - c00);
        let c1 = c01 + f.y * (c11 - c01);
        let phi = c0 + f.z * (c1 - c0);
        // ∂/∂f of the trilinear form, divided by the cell.
        let dx0 = (c100 - c000) + f.y * ((c110 - c010) - (c100 - c000));
        let dx1 = (c101 - c001) + f.y * ((c111 - c011) - (c101 - c001));
        let gx = dx0 + f.z * (dx1 - dx0);
        let gy = (c10 - c00) + f.z * ((c11 - c01) - (c10 - c00));
        let gz = c1 - c0;
        (phi, Vec3::new(gx, gy, gz) / self.cell)
    }
}

impl SdfGrid {
    /// The v* contact before the solve (the twin of `sdf_contact_velocity` in
    /// `obstacles.wgsl`): a v* whose step from x would end in the solid keeps, along the
    /// normal of the surface seen as the plane of φ at x, only the speed that brings it onto
    /// the surface within the step (none inward from inside). As for a box, a step that ends
    /// outside is left alone, so fluid that clears an edge is not turned by it.
    #[inline]
    // `!(len > 0.0)`: a zero or NaN gradient (as WGSL's twin reads it) gives no normal.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn contact_velocity(&self, v: Vec3, x: Vec3, dt: f32, inv_dt: f32) -> Vec3 {
        if self.sample(x + dt * v).0 >= 0.0 {
            return v;
        }
        let (phi, g) = self.sample(x);
        let len = g.length();
        if !(len > 0.0) {
            return v;
        }
        let n = g / len;
        let vn = v.dot(n);
        let limit = -phi.max(0.0) * inv_dt;
        if vn < limit {
            v + (limit - vn) * n
        } else {
            v
        }
    }

    /// No penetration after the solve (the twin of `sdf_stop` in `obstacles.wgsl`): a step
    /// from x that ends in the solid is moved along ∇φ onto the surface, with the velocity that
    /// took it there. Returns how deep in the solid it would have ended (m).
    #[inline]
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn stop(&self, inv_dt: f32, x: Vec3, xn: &mut Vec3, v: &mut Vec3) -> f32 {
        let (phi, g) = self.sample(*xn);
        let len = g.length();
        if phi >= 0.0 || !(len > 0.0) {
            return 0.0;
        }
        *xn -= (phi / len) * g;
        *v = (*xn - x) * inv_dt;
        -phi
    }
}
