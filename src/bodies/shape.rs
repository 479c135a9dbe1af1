//! A body's shape: a mesh's mass properties from its volume integrals, and the surface points
//! a box meets a fixed mesh with.

use glam::{DMat3, DVec3};

/// The largest spacing of a box body's surface points (m), against a fixed mesh.
const SURFACE_STEP: f64 = 0.005;

/// Points on the faces of a box of half extents `half` (centred on the origin), on a grid of
/// at most `SURFACE_STEP` along each edge, corners included.
pub(super) fn box_surface(half: DVec3) -> Vec<DVec3> {
    let steps = (2.0 * half / SURFACE_STEP).ceil().max(DVec3::ONE);
    let (nx, ny, nz) = (steps.x as usize, steps.y as usize, steps.z as usize);
    let mut out = Vec::new();
    for i in 0..=nx {
        for j in 0..=ny {
            for k in 0..=nz {
                if i == 0 || i == nx || j == 0 || j == ny || k == 0 || k == nz {
                    let f = DVec3::new(
                        i as f64 / nx as f64,
                        j as f64 / ny as f64,
                        k as f64 / nz as f64,
                    );
                    out.push((2.0 * f - DVec3::ONE) * half);
                }
            }
        }
    }
    out
}

/// A closed, outward-facing mesh's volume V, centroid c and inertia tensor about c per unit
/// density, from the divergence theorem: each triangle (a, b, e) and the origin make a
/// tetrahedron of signed volume a·(b × e)/6, centroid (a + b + e)/4 and second moment
/// V/20 (a aᵀ + b bᵀ + e eᵀ + s sᵀ), s = a + b + e; summed, moved to c, and I = tr(C) 1 − C.
pub fn mass_properties(mesh: &crate::geometry::TriMesh) -> (f64, DVec3, DMat3) {
    let (mut volume, mut first, mut second) = (0.0, DVec3::ZERO, DMat3::ZERO);
    let outer = |u: DVec3| DMat3::from_cols(u * u.x, u * u.y, u * u.z);
    for t in &mesh.triangles {
        let [a, b, e] = t.map(|k| mesh.vertices[k as usize]);
        let v = a.dot(b.cross(e)) / 6.0;
        let s = a + b + e;
        volume += v;
        first += v * s / 4.0;
        second += (outer(a) + outer(b) + outer(e) + outer(s)) * (v / 20.0);
    }
    let c = first / volume;
    let about_c = second - outer(c) * volume;
    let trace = about_c.x_axis.x + about_c.y_axis.y + about_c.z_axis.z;
    (
        volume,
        c,
        DMat3::from_diagonal(DVec3::splat(trace)) - about_c,
    )
}

#[cfg(test)]
mod tests {
    use super::super::*;

    /// The mesh integrals give a cube's and a sphere's mass, centre and inertia: the unit cube
    /// exactly (its 12 triangles), the built-in icosphere within 1 % of the sphere's.
    #[test]
    fn a_mesh_has_the_mass_properties_of_its_solid() {
        let place = |s: f64, t: [f64; 3]| crate::geometry::Placement {
            translate: t,
            rotate: [30.0, 0.0, 10.0],
            scale: [s; 3],
        };
        let cube =
            crate::geometry::TriMesh::builtin("cube.stl", &place(0.2, [0.5, 0.4, 0.3])).unwrap();
        let (v, c, i) = mass_properties(&cube);
        let (lo, hi) = cube.bounds();
        let side = (v.cbrt() * 1e12).round() / 1e12;
        assert!((v - side.powi(3)).abs() < 1e-12, "{v}");
        // A cube's inertia is isotropic: V s²/6 about any axis through its centre, however turned.
        let expect = DMat3::from_diagonal(DVec3::splat(v * side * side / 6.0));
        assert!(
            (i - expect).to_cols_array().iter().all(|x| x.abs() < 1e-12),
            "{i:?}"
        );
        assert!((c - 0.5 * (lo + hi)).length() < 1e-12, "{c:?}");
        let ball =
            crate::geometry::TriMesh::builtin("sphere.obj", &place(0.1, [0.2, 0.3, 0.4])).unwrap();
        let (v, c, i) = mass_properties(&ball);
        let r = 0.1f64;
        let sphere = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        assert!((v / sphere - 1.0).abs() < 0.01, "{v} against {sphere}");
        assert!((c - DVec3::new(0.2, 0.3, 0.4)).length() < 1e-9, "{c:?}");
        for k in 0..3 {
            let ik = i.col(k)[k];
            assert!((ik / (0.4 * v * r * r) - 1.0).abs() < 0.01, "{ik}");
        }
    }

    /// A box dropped on a fixed mesh never has a surface point inside it: on a mesh slab it comes
    /// to rest on the top as on a box shelf; on a sphere it lands and, frictionless, slides off.
    #[test]
    fn a_box_rests_on_a_fixed_mesh() {
        use crate::geometry::{Placement, SdfGrid, TriMesh};
        let d = 0.01;
        let slab = Placement {
            translate: [0.0; 3],
            rotate: [0.0; 3],
            scale: [1.0, 0.3, 1.0],
        };
        let ball = Placement {
            translate: [0.5, 0.2, 0.45],
            rotate: [0.0; 3],
            scale: [0.1; 3],
        };
        let g = DVec3::new(0.0, -9.81, 0.0);
        let (lo, hi) = (DVec3::ZERO, DVec3::ONE);
        // Frictionless, the box lands on the sphere's top facet and slides off it.
        for (mesh, top) in [("cube.stl", slab, Some(0.3)), ("sphere.obj", ball, None)]
            .map(|(name, place, top)| (TriMesh::builtin(name, &place).unwrap(), top))
        {
            let field = [SdfGrid::of(&mesh, false, d)];
            let fixed = Fixed {
                boxes: &[],
                fields: &field,
                walls: None,
            };
            let mut b =
                RigidBody::solid_box("b", [0.4, 0.5, 0.4], [0.6, 0.55, 0.5], 500.0, [0.0; 3]);
            let mut deepest = 0.0f64;
            for _ in 0..2000 {
                b.advance(1e-3, DVec3::ZERO, DVec3::ZERO, g, lo, hi, fixed);
                let (c, r) = (d3(b.state.position), b.rotation());
                for p in &b.surface {
                    deepest = deepest.max(-field[0].sample((c + r * *p).as_vec3()).0 as f64);
                }
            }
            assert!(deepest < 0.01 * d, "a surface point {deepest} m inside");
            if let Some(top) = top {
                let bottom = b.state.position[1] - 0.025;
                assert!((bottom - top).abs() < 0.01 * d, "bottom {bottom} on {top}");
                assert!(d3(b.state.velocity).length() < 1e-6, "{:?}", b.state);
            }
        }
    }
}
