//! The predict stage: v* from the viscosity (explicit substeps within its stability bound),
//! gravity and the wall contact. The GPU twin is `gpu/predict.rs` with
//! `shaders/predict.wgsl`.

use glam::Vec3;
use rayon::prelude::*;

use wide::f32x4;

use super::iisph::CpuIisph;
use super::motion::in_frame;
use super::neighbours::Neighbour;

/// The volume a viscous pair term weighs with: 2m/(ρ_i + ρ_j), the same for i and j, so the
/// pair's forces are equal and opposite along x_ij and keep momentum and angular momentum.
/// With m/ρ_j (Morris' form) a collision of two blocks lost 1.2 % of its angular momentum in
/// 0.15 s at ν = 0.01 (`tests/conservation.rs`). The twin of `pair_volume` in `predict.wgsl`.
#[inline]
pub(super) fn pair_volume(m: f32, rho_i: f32, rho_j: f32) -> f32 {
    2.0 * m / (rho_i + rho_j)
}

/// `pair_volume` of four pairs at once (`rho_j` in lanes), bit for bit.
#[inline]
fn pair_volumes(m: f32, rho_i: f32, rho_j: [f32; 4]) -> f32x4 {
    f32x4::splat(2.0 * m) / (f32x4::splat(rho_i) + f32x4::from(rho_j))
}

/// Calls `f` with the pairs four at a time (the last group padded with the default pair) and
/// how many of them are real.
#[inline]
fn lanes<P: Neighbour>(pairs: &[P], mut f: impl FnMut(&[P; 4], usize)) {
    let mut groups = pairs.chunks_exact(4);
    for group in &mut groups {
        f(group.try_into().expect("four pairs"), 4);
    }
    let rest = groups.remainder();
    if !rest.is_empty() {
        let mut last = [P::default(); 4];
        last[..rest.len()].copy_from_slice(rest);
        f(&last, rest.len());
    }
}

/// volume/(r² + ε) |∇W| r for four pairs of the particle at `xi` with the points `others`, in
/// the order of the scalar `volume / (r2 + eps) * grad.length() * r2.sqrt()`; lanes past `n`
/// are padding.
#[inline]
fn rate_lanes<P: Neighbour>(
    xi: Vec3,
    pairs: &[P; 4],
    n: usize,
    others: &[Vec3],
    volume: f32x4,
    eps: f32,
) -> f32x4 {
    let (mut d, mut g) = ([[0.0f32; 4]; 3], [[0.0f32; 4]; 3]);
    for l in 0..n {
        let (x, grad) = (xi - others[pairs[l].k() as usize], pairs[l].grad());
        for a in 0..3 {
            (d[a][l], g[a][l]) = (x[a], grad[a]);
        }
    }
    let [dx, dy, dz] = d.map(f32x4::from);
    let [gx, gy, gz] = g.map(f32x4::from);
    let r2 = dx * dx + dy * dy + dz * dz;
    let length = (gx * gx + gy * gy + gz * gz).sqrt();
    volume / (r2 + f32x4::splat(eps)) * length * r2.sqrt()
}

impl CpuIisph {
    /// Each particle's Gershgorin bound D_i of the viscosity operator (standard SPH
    /// Laplacian, no-slip against the static walls) and, with the eddy viscosity, each particle's
    /// ν_i; zero work without viscosity.
    pub(super) fn viscosity_rate(&mut self) {
        self.visc_rate.clear();
        self.nu_i.clear();
        if !self.params.is_viscous() {
            return;
        }
        let rho0 = self.params.rest_density;
        let eps = 0.01 * self.kernel.h * self.kernel.h;
        let (m, factor) = (self.params.particle_mass, self.params.laplacian_factor);
        let (x, rho, fluid_nbrs, wall_nbrs) =
            (&self.x, &self.rho, &self.fluid_nbrs, &self.wall_nbrs);
        let xb = &self.active.positions;
        let psi = self.psi;
        // Each pair's term is the scalar arithmetic of
        //   Σ_j 2m/(ρ_i + ρ_j) / (r² + ε) |∇W_ij| r  +  Σ_b Ψ/ρ0 / (r² + ε) |∇W_ib| r,
        // four pairs in lanes (their quotients and roots are correctly rounded there too), added
        // in list order: the same bits as pair by pair.
        let wall_weight = psi / rho0;
        self.visc_rate
            .par_extend((0..x.len()).into_par_iter().map(|i| {
                let mut rate = 0.0f32;
                let (xi, rho_i) = (x[i], rho[i]);
                lanes(fluid_nbrs.of(i), |pairs, n| {
                    let mut rho_j = [1.0f32; 4];
                    for l in 0..n {
                        rho_j[l] = rho[pairs[l].k as usize];
                    }
                    let volume = pair_volumes(m, rho_i, rho_j);
                    let terms = rate_lanes(xi, pairs, n, x, volume, eps).to_array();
                    terms[..n].iter().for_each(|t| rate += t);
                });
                lanes(wall_nbrs.of(i), |pairs, n| {
                    let terms = rate_lanes(xi, pairs, n, xb, f32x4::splat(wall_weight), eps);
                    terms.to_array()[..n].iter().for_each(|t| rate += t);
                });
                factor * rate
            }));
        if self.params.eddy_length2 > 0.0 {
            let (nu, l2, v) = (self.params.viscosity, self.params.eddy_length2, &self.v);
            self.nu_i.par_extend(
                (0..x.len())
                    .into_par_iter()
                    .map(|i| nu + l2 * strain_rate(m, i, v, rho, fluid_nbrs.of(i))),
            );
        }
    }

    /// The largest Δt for which one explicit viscosity step is stable: 1 / (ν max_i D_i), or
    /// 1 / max_i (ν_i D_i) with the eddy viscosity (the operator's eigenvalues lie in
    /// [−2 max D_i, 0] by Gershgorin's theorem).
    pub(super) fn viscous_step_limit(&self) -> f32 {
        if !self.nu_i.is_empty() {
            // With the eddy viscosity each row's bound is its own ν_i D_i.
            let rate = (self.visc_rate.par_iter().zip(&self.nu_i))
                .map(|(d, nu)| d * nu)
                .reduce(|| 0.0f32, f32::max);
            return if rate > 0.0 {
                1.0 / rate
            } else {
                f32::INFINITY
            };
        }
        let dmax = self
            .visc_rate
            .par_iter()
            .copied()
            .reduce(|| 0.0f32, f32::max);
        if self.params.viscosity > 0.0 && dmax > 0.0 {
            1.0 / (self.params.viscosity * dmax)
        } else {
            f32::INFINITY
        }
    }

    /// v* = the viscosity ν Σ_j 10 (2m/(ρ_i + ρ_j)) (v_ij·x_ij)/(|x_ij|² + 0.01h²) ∇W_ij (plus the
    /// no-slip wall term) applied to v explicitly in as many equal substeps as its stability
    /// limit needs, so the viscosity never limits Δt, then + Δt g and the wall contact.
    pub(super) fn predict_velocity(&mut self, dt: f32) {
        let g = self.params.gravity();
        let (nu, factor) = (self.params.viscosity, self.params.laplacian_factor);
        self.v_star.clear();
        self.clear_drag();
        if !self.params.is_viscous() {
            // No viscosity: gravity and the wall contact in one pass.
            let (lo, hi, inv_dt) = self.contact_planes(dt);
            let (boxes, fields, moving) = (&self.obstacles, &self.fields, self.moving.as_ref());
            self.v_star.par_extend(
                self.v.par_iter().zip(&self.x).map(|(&v, &x)| {
                    contact(v + dt * g, x, lo, hi, boxes, fields, moving, dt, inv_dt)
                }),
            );
            return;
        }
        // The viscosity acts on the velocity the step starts from, and gravity is added after
        // it (in `wall_contact`). Smoothing v + Δt g instead made the no-slip walls brake the
        // Δt g of fluid at rest, so the walls carried part of its weight: a 4 × 4 column of
        // still water sat 4–5 % under ρ0 g (H − y).
        self.v_star.extend_from_slice(&self.v);
        let substeps = (dt / self.viscous_step_limit()).ceil().max(1.0) as u32;
        let h = dt / substeps as f32;
        let rho0 = self.params.rest_density;
        let eps = 0.01 * self.kernel.h * self.kernel.h;
        let psi = self.psi;
        for _ in 0..substeps {
            let m = self.params.particle_mass;
            let (x, rho, fluid_nbrs, wall_nbrs, vs, nu_i) = (
                &self.x,
                &self.rho,
                &self.fluid_nbrs,
                &self.wall_nbrs,
                &self.v_star,
                &self.nu_i,
            );
            let xb = &self.active.positions;
            let (active, moving) = (&self.active.sample, self.moving.as_ref());
            let wall_velocity = |slot: u32| {
                moving.map_or(Vec3::ZERO, |m| m.velocities[active[slot as usize] as usize])
            };
            self.scratch_v3.clear();
            self.scratch_v3
                .par_extend((0..x.len()).into_par_iter().map(|i| {
                    // With the eddy viscosity a fluid pair takes ½(ν_i + ν_j), so that its
                    // forces stay equal and opposite, and a wall sample ν_i; without it every
                    // weight is 1 (exact) and ν multiplies the sum.
                    let eddy = !nu_i.is_empty();
                    let mut acc = Vec3::ZERO;
                    for pair in fluid_nbrs.of(i) {
                        let j = pair.k as usize;
                        let xij = x[i] - x[j];
                        let w = if eddy { 0.5 * (nu_i[i] + nu_i[j]) } else { 1.0 };
                        acc += w * pair_volume(m, rho[i], rho[j]) / (xij.length_squared() + eps)
                            * (vs[i] - vs[j]).dot(xij)
                            * pair.grad;
                    }
                    let w = if eddy { nu_i[i] } else { 1.0 };
                    for pair in wall_nbrs.of(i) {
                        let xib = x[i] - xb[pair.k as usize];
                        let v_ib = vs[i] - wall_velocity(pair.k);
                        acc += w * psi / rho0 / (xib.length_squared() + eps)
                            * v_ib.dot(xib)
                            * pair.grad;
                    }
                    vs[i] + h * factor * (if eddy { 1.0 } else { nu }) * acc
                }));
            // With the eddy viscosity the drag takes each particle's own ν_i.
            let rate = if self.nu_i.is_empty() {
                factor * nu
            } else {
                factor
            };
            self.viscous_drag(h, rate);
            std::mem::swap(&mut self.v_star, &mut self.scratch_v3);
        }
        self.wall_contact(dt);
    }

    /// Gravity, then no penetration before the solve: a v* that would carry a particle past a
    /// wall plane of the domain within the step keeps only the normal speed that brings it onto
    /// the plane, so the solve sees (and keeps the density of) the stopped particle. The same rule as
    /// `stop_at_walls` after the solve, in the same arithmetic as `integrate.wgsl`.
    pub(super) fn wall_contact(&mut self, dt: f32) {
        let (lo, hi, inv_dt) = self.contact_planes(dt);
        let g = self.params.gravity();
        let (boxes, fields, moving) = (&self.obstacles, &self.fields, self.moving.as_ref());
        self.v_star
            .par_iter_mut()
            .zip(self.x.par_iter())
            .for_each(|(v, &x)| {
                *v = contact(*v + dt * g, x, lo, hi, boxes, fields, moving, dt, inv_dt)
            });
    }

    /// The domain's wall planes (lower and upper corner) and 1/Δt.
    pub(super) fn contact_planes(&self, dt: f32) -> (Vec3, Vec3, f32) {
        let (lo, hi) = (
            self.params.wall_min.truncate(),
            self.params.wall_max.truncate(),
        );
        (lo, hi, 1.0 / dt)
    }
}

/// The v* contact with the wall planes `lo`, `hi`, then with each box obstacle in order, then
/// with each mesh obstacle's field in order; a moving obstacle's in its own frame, on the
/// velocity relative to it (`motion::in_frame`).
#[inline]
#[allow(clippy::too_many_arguments)]
fn contact(
    v: Vec3,
    x: Vec3,
    lo: Vec3,
    hi: Vec3,
    boxes: &[(Vec3, Vec3)],
    fields: &[crate::geometry::SdfGrid],
    moving: Option<&super::motion::MovingBoundary>,
    dt: f32,
    inv_dt: f32,
) -> Vec3 {
    let domain = moving.and_then(|m| m.domain_pose.as_ref());
    let mut v = in_frame(domain, x, v, |x, v| contact_velocity(v, x, lo, hi, inv_dt));
    for (k, &(bl, bh)) in boxes.iter().enumerate() {
        let pose = moving.and_then(|m| m.box_poses[k].as_ref());
        v = in_frame(pose, x, v, |x, v| {
            obstacle_contact_velocity(v, x, bl, bh, dt, inv_dt)
        });
    }
    for (k, f) in fields.iter().enumerate() {
        let pose = moving.and_then(|m| m.field_poses[k].as_ref());
        v = in_frame(pose, x, v, |x, v| f.contact_velocity(v, x, dt, inv_dt));
    }
    v
}

/// The v* contact with an obstacle's box: a v* whose step would end inside the box keeps,
/// along the axis of the face it would enter through, only the speed that brings it onto that
/// face (`integrate::box_entry`).
#[inline]
pub(super) fn obstacle_contact_velocity(
    v: Vec3,
    x: Vec3,
    lo: Vec3,
    hi: Vec3,
    dt: f32,
    inv_dt: f32,
) -> Vec3 {
    let mut v = v;
    if let Some((a, face)) = super::integrate::box_entry(lo, hi, x, x + dt * v) {
        v[a] = (face - x[a]) * inv_dt;
    }
    v
}

/// The v* contact with the wall planes `lo`, `hi`: each component keeps at most the speed that
/// reaches its plane within the step.
#[inline]
pub(super) fn contact_velocity(v: Vec3, x: Vec3, lo: Vec3, hi: Vec3, inv_dt: f32) -> Vec3 {
    // Comparisons rather than max/min, which would turn a NaN into the bound and hide it from
    // the non-finite guard (the twin in `predict.wgsl` selects the same way).
    let (vmin, vmax) = ((lo - x) * inv_dt, (hi - x) * inv_dt);
    let mut out = v;
    for a in 0..3 {
        if v[a] < vmin[a] {
            out[a] = vmin[a];
        } else if v[a] > vmax[a] {
            out[a] = vmax[a];
        }
    }
    out
}

/// |S_i| = √(2 S:S), S the symmetric part of Σ_j (m/ρ_j)(v_j − v_i) ⊗ ∇W_ij over the fluid
/// neighbours `pairs`: the strain rate the Smagorinsky eddy viscosity (C_s d)² |S_i| grows with
/// (the twin of `strain_rate` in `predict.wgsl`).
pub(super) fn strain_rate(
    m: f32,
    i: usize,
    v: &[Vec3],
    rho: &[f32],
    pairs: &[super::neighbours::FluidPair],
) -> f32 {
    // g[a][b] = Σ V_j (v_j − v_i)_a ∂_b W_ij
    let mut g = [Vec3::ZERO; 3];
    for pair in pairs {
        let j = pair.k as usize;
        let dv = (m / rho[j]) * (v[j] - v[i]);
        g[0] += dv.x * pair.grad;
        g[1] += dv.y * pair.grad;
        g[2] += dv.z * pair.grad;
    }
    let (sxy, sxz, syz) = (
        0.5 * (g[0].y + g[1].x),
        0.5 * (g[0].z + g[2].x),
        0.5 * (g[1].z + g[2].y),
    );
    let ss = g[0].x * g[0].x
        + g[1].y * g[1].y
        + g[2].z * g[2].z
        + 2.0 * (sxy * sxy + sxz * sxz + syz * syz);
    (2.0 * ss).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::neighbours::FluidPair;
    use crate::kernel::{lattice_gradient_correction, lattice_mass, Kernel};

    /// A shear flow v = (γ y, 0, 0) over the lattice strains at |S| = √(2 S:S) = γ. With the
    /// lattice's gradient correction the SPH gradient of a linear field is exact on the lattice,
    /// so an interior particle's strain rate is γ to rounding.
    #[test]
    fn a_shear_flow_strains_at_its_shear_rate() {
        let d = 0.01f32;
        let base = Kernel::wendland(2.0 * d);
        let kernel = base.with_gradient_scale(lattice_gradient_correction(&base, d));
        let m = lattice_mass(&kernel, d, 1000.0);
        let gamma = 3.0f32;
        let mut x = Vec::new();
        for i in -3..=3 {
            for j in -3..=3 {
                for k in -3..=3 {
                    x.push(Vec3::new(i as f32, j as f32, k as f32) * d);
                }
            }
        }
        let v: Vec<Vec3> = x.iter().map(|p| Vec3::new(gamma * p.y, 0.0, 0.0)).collect();
        let rho = vec![1000.0f32; x.len()];
        let centre = x.iter().position(|p| *p == Vec3::ZERO).unwrap();
        let pairs: Vec<FluidPair> = (0..x.len())
            .filter(|&k| k != centre && x[k].length() < kernel.h)
            .map(|k| FluidPair {
                k: k as u32,
                grad: kernel.grad_w(x[centre] - x[k]),
            })
            .collect();
        let s = strain_rate(m, centre, &v, &rho, &pairs);
        assert!((s / gamma - 1.0).abs() < 1e-4, "|S| = {s} for γ = {gamma}");
        // A rigid rotation does not strain: v = ω × x.
        let w = Vec3::new(0.3, -1.0, 2.0);
        let v: Vec<Vec3> = x.iter().map(|p| w.cross(*p)).collect();
        let s = strain_rate(m, centre, &v, &rho, &pairs);
        assert!(s < 1e-4 * w.length(), "a rotation strains at {s} 1/s");
    }
}
