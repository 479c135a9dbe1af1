//! The integrate stage: symplectic Euler stopped at the wall planes, the non-finite check and
//! the guard rail that puts an escaped particle back. The GPU twin is `gpu/integrate.rs` with
//! `shaders/integrate.wgsl`, and particle shifting's `shaders/shift.wgsl`.

use glam::Vec3;
use rayon::prelude::*;

use super::iisph::CpuIisph;
use super::motion::stop_in_frame;

impl CpuIisph {
    /// Symplectic Euler into x_new / v_new, stopped at the wall planes; returns the largest
    /// displacement.
    pub(super) fn integrate(&mut self, dt: f32) -> f32 {
        let n = self.x.len();
        self.v_new.resize(n, Vec3::ZERO);
        self.x_new.resize(n, Vec3::ZERO);
        let (lo, hi, inv_dt) = self.contact_planes(dt);
        let (x, vs, ap, boxes) = (&self.x, &self.v_star, &self.a_p, &self.obstacles);
        let (fields, moving) = (&self.fields, self.moving.as_ref());
        let domain = moving.and_then(|m| m.domain_pose.as_ref());
        let (count, depth, vmax) = self
            .x_new
            .par_iter_mut()
            .zip(self.v_new.par_iter_mut())
            .enumerate()
            .map(|(i, (xn, vn))| {
                *vn = vs[i] + dt * ap[i];
                *xn = x[i] + dt * *vn;
                let walls =
                    |x, xn: &mut Vec3, vn: &mut Vec3| stop_at_walls(lo, hi, inv_dt, x, xn, vn);
                let mut depth = stop_in_frame(domain, dt, x[i], xn, vn, walls);
                for (k, &(bl, bh)) in boxes.iter().enumerate() {
                    let pose = moving.and_then(|m| m.box_poses[k].as_ref());
                    let stop = |x, xn: &mut Vec3, vn: &mut Vec3| {
                        stop_at_obstacle(bl, bh, inv_dt, x, xn, vn)
                    };
                    depth = depth.max(stop_in_frame(pose, dt, x[i], xn, vn, stop));
                }
                for (k, f) in fields.iter().enumerate() {
                    let pose = moving.and_then(|m| m.field_poses[k].as_ref());
                    let stop = |x, xn: &mut Vec3, vn: &mut Vec3| f.stop(inv_dt, x, xn, vn);
                    depth = depth.max(stop_in_frame(pose, dt, x[i], xn, vn, stop));
                }
                ((depth > 0.0) as u32, depth, vn.length())
            })
            .reduce(
                || (0, 0.0f32, 0.0f32),
                |a, b| (a.0 + b.0, a.1.max(b.1), a.2.max(b.2)),
            );
        self.contacts = (count, depth);
        vmax * dt
    }

    /// The first non-finite value after integration, as (particle id, quantity).
    pub(super) fn find_non_finite(&self) -> Option<(u32, &'static str)> {
        (0..self.x.len()).find_map(|i| {
            if !self.x_new[i].is_finite() {
                Some((self.id[i], "position"))
            } else if !self.v_new[i].is_finite() {
                Some((self.id[i], "velocity"))
            } else if !self.p[i].is_finite() {
                Some((self.id[i], "pressure"))
            } else if !self.rho[i].is_finite() {
                Some((self.id[i], "density"))
            } else {
                None
            }
        })
    }

    /// Particle shifting (Fickian, Lind et al. 2012) after the step of `dt`: each particle at
    /// least `shift_min_density` ρ0 dense would move down its concentration gradient by
    /// δ_i = −A d |v| Δt ∇C_i, ∇C_i = (G_i + B_i)/ρ0 from this step's source stage (`shift_delta`);
    /// it moves by δ_i less its neighbourhood's Shepard mean of δ (`local_shift`), at most
    /// `SHIFT_CAP` spacings, unless that leaves the domain or enters an obstacle. Velocities
    /// are kept. `docs/method.md#particle-shifting`.
    pub(super) fn shift(&mut self, dt: f32) {
        let params = &self.params;
        if params.shifting <= 0.0 {
            return;
        }
        let (gs, rho, v) = (&self.grad_sum, &self.rho, &self.v_new);
        self.scratch_v3.clear();
        self.scratch_v3.par_extend(
            (0..v.len())
                .into_par_iter()
                .map(|i| shift_delta(params, v[i], gs[i], rho[i], dt)),
        );
        let (delta, x, nbrs, kernel) = (&self.scratch_v3, &self.x, &self.fluid_nbrs, &self.kernel);
        let (boxes, fields, moving) = (&self.obstacles, &self.fields, self.moving.as_ref());
        let domain = self.domain_pose().copied();
        let (lo, hi) = (params.domain_min.truncate(), params.domain_max.truncate());
        let cap = crate::params::SHIFT_CAP * params.spacing();
        self.x_new.par_iter_mut().enumerate().for_each(|(i, xn)| {
            let own = local_shift(
                kernel,
                x,
                rho,
                delta,
                i,
                nbrs.of(i).iter().map(|p| p.k),
                cap,
            );
            let y = *xn + own;
            // Inside a moving domain where it stands at the step's end.
            let yd = domain.as_ref().map_or(y, |p| p.to_step_end(y, dt));
            let free = own != Vec3::ZERO
                && yd.cmpge(lo).all()
                && yd.cmple(hi).all()
                && !boxes.iter().enumerate().any(|(k, &(bl, bh))| {
                    let y = moving
                        .and_then(|m| m.box_poses[k].as_ref())
                        .map_or(y, |p| p.to_body(y));
                    y.cmpgt(bl).all() && y.cmplt(bh).all()
                })
                && !fields.iter().enumerate().any(|(k, f)| {
                    let y = moving
                        .and_then(|m| m.field_poses[k].as_ref())
                        .map_or(y, |p| p.to_body(y));
                    f.sample(y).0 < 0.0
                });
            if free {
                *xn = y;
            }
        });
    }

    /// Puts particles that left the domain (where a moving one is at the end of the step of
    /// `dt`, in its frame) back ½ spacing inside it, removing the velocity component, relative
    /// to its walls, that carried them out. Returns how many.
    pub(super) fn confine(&mut self, dt: f32) -> u32 {
        // Not through an open face: what leaves there is outflow (`flows`).
        let (lo, hi) = (
            self.params.wall_min.truncate(),
            self.params.wall_max.truncate(),
        );
        let domain = self.domain_pose().copied();
        // A moving domain's contact puts particles on its planes in its frame at the step's
        // start, and the way to the frame at its end rounds (and, turning, differs by
        // O(Δt² |ω| |v|)): a particle on a plane is not out. (0 for a still domain.)
        let tol = if domain.is_some() {
            1e-4 * self.params.spacing()
        } else {
            0.0
        };
        let (lo, hi) = (lo - Vec3::splat(tol), hi + Vec3::splat(tol));
        let inset = self.params.particle_radius + tol;
        self.x_new
            .par_iter_mut()
            .zip(self.v_new.par_iter_mut())
            .map(|(x, v)| {
                let (mut xl, mut vl, vb) = match &domain {
                    Some(p) => {
                        let vb = p.velocity_at(*x);
                        (p.to_step_end(*x, dt), p.dir_to_body(*v - vb), vb)
                    }
                    None => (*x, *v, Vec3::ZERO),
                };
                let mut out = false;
                for a in 0..3 {
                    if xl[a] < lo[a] {
                        xl[a] = lo[a] + inset;
                        vl[a] = vl[a].max(0.0);
                        out = true;
                    } else if xl[a] > hi[a] {
                        xl[a] = hi[a] - inset;
                        vl[a] = vl[a].min(0.0);
                        out = true;
                    }
                }
                if out {
                    (*x, *v) = match &domain {
                        Some(p) => (p.from_step_end(xl, dt), p.dir_from_body(vl) + vb),
                        None => (xl, vl),
                    };
                }
                out as u32
            })
            .sum()
    }
}

/// The shift particle shifting asks of a particle with velocity `v` (after the step of `dt`),
/// concentration gradient ρ0 ∇C = `grad` and density `rho` (the twin of `shift_delta` in
/// `shift.wgsl`): zero below `shift_min_density` ρ0, at most `SHIFT_CAP` spacings.
#[inline]
pub(super) fn shift_delta(
    params: &crate::params::Params,
    v: Vec3,
    grad: Vec3,
    rho: f32,
    dt: f32,
) -> Vec3 {
    // Fading in over the last 5 % below `shift_min_density` ρ0: a cut-off there made the shift
    // of a particle near it, and so the flow, jump with the last bit of its density.
    let weight =
        ((rho / params.rest_density - params.shift_min_density) / crate::params::SHIFT_FADE + 1.0)
            .min(1.0);
    if !(weight > 0.0) {
        return Vec3::ZERO;
    }
    let d = params.spacing();
    let mut delta = (-weight * params.shifting * d * v.length() * dt / params.rest_density) * grad;
    // Near the free surface only along it: its normal part fades over `SHIFT_SURFACE_BAND`, so
    // that the surface is not pushed outward (Lind et al. 2012).
    let c = grad.length() * params.support_radius / params.rest_density;
    let [lo, hi] = crate::params::SHIFT_SURFACE_BAND;
    let normal_part = 1.0 - ((hi - c) / (hi - lo)).clamp(0.0, 1.0);
    let g2 = grad.dot(grad);
    if normal_part > 0.0 && g2 > 0.0 {
        delta -= (normal_part * delta.dot(grad) / g2) * grad;
    }
    let cap = crate::params::SHIFT_CAP * d;
    let len = delta.length();
    if len > cap {
        delta *= cap / len;
    }
    delta
}

/// Particle i's own shift: its δ_i less the Shepard mean Σ_j V_j W_ij δ_j / Σ_j V_j W_ij over
/// itself and its fluid neighbours `nbrs` (V_j = 1/ρ_j; positions `x` of the step's start, as
/// the lists), at most `cap` long. What a neighbourhood shares is a drift of the fluid as a
/// whole, which carried the dam break's front ahead and thinned the fluid along walls; what is
/// left rearranges particles within it (`docs/method.md#particle-shifting`). The twin of
/// `local_shift` in `shift.wgsl`, in the same order: itself, then the list.
#[inline]
pub(super) fn local_shift(
    kernel: &crate::kernel::Kernel,
    x: &[Vec3],
    rho: &[f32],
    delta: &[Vec3],
    i: usize,
    nbrs: impl Iterator<Item = u32>,
    cap: f32,
) -> Vec3 {
    let w0 = kernel.w_zero() / rho[i];
    let (mut sum, mut weight) = (w0 * delta[i], w0);
    for k in nbrs {
        let k = k as usize;
        let w = kernel.w((x[i] - x[k]).length()) / rho[k];
        sum += w * delta[k];
        weight += w;
    }
    let mut own = delta[i] - sum / weight;
    let len = own.length();
    if len > cap {
        own *= cap / len;
    }
    own
}

/// Where a step from `x` (outside the box [lo, hi] or on its surface) to `xn` enters the box's
/// interior: the axis and the face (its coordinate) it crosses last, the slabs' entry test
/// (the segment enters the box where it has entered all three slabs). None when `xn` is not
/// inside or `x` already was. The crossing fractions t = |face − x| / |xn − x| are compared
/// cross-multiplied, without a division (WGSL's may be 2.5 ulp off, and at an edge the face
/// chosen must not depend on it); the same arithmetic as `obstacles.wgsl`'s `box_entry`.
#[inline]
pub fn box_entry(lo: Vec3, hi: Vec3, x: Vec3, xn: Vec3) -> Option<(usize, f32)> {
    let inside = |p: Vec3| (0..3).all(|a| p[a] > lo[a] && p[a] < hi[a]);
    if !inside(xn) || inside(x) {
        return None;
    }
    // The best so far: axis, face, |face − x|, |xn − x| along it.
    let mut best: Option<(usize, f32, f32, f32)> = None;
    for a in 0..3 {
        let face = if x[a] <= lo[a] {
            lo[a]
        } else if x[a] >= hi[a] {
            hi[a]
        } else {
            continue;
        };
        let (gap, step) = ((face - x[a]).abs(), (xn[a] - x[a]).abs());
        if best.is_none_or(|b| gap * b.3 > b.2 * step) {
            best = Some((a, face, gap, step));
        }
    }
    best.map(|(a, face, _, _)| (a, face))
}

/// No penetration of an obstacle, after the solve: a step that would end inside the box stops
/// on the face it entered through, with the normal velocity that took it there (as
/// `stop_at_walls` for the domain). Returns how deep past the face it would have gone (m).
#[inline]
pub(super) fn stop_at_obstacle(
    lo: Vec3,
    hi: Vec3,
    inv_dt: f32,
    x: Vec3,
    xn: &mut Vec3,
    v: &mut Vec3,
) -> f32 {
    match box_entry(lo, hi, x, *xn) {
        Some((a, face)) => {
            let depth = (xn[a] - face).abs();
            xn[a] = face;
            v[a] = (face - x[a]) * inv_dt;
            depth
        }
        None => 0.0,
    }
}

/// No penetration, after the solve: a particle whose step would end beyond a wall plane of the
/// domain stops on the plane, with the normal velocity that took it there (an inelastic
/// contact). The density-based walls alone let particles at the surface of thinned fluid,
/// where no pressure builds, be pushed past the plane by the fluid behind them (traced: p_i = 0,
/// ρ_i < ρ0, neighbours at several kPa). Returns how deep past a plane the step would have gone
/// (m; 0 when it stays inside).
pub(super) fn stop_at_walls(
    lo: Vec3,
    hi: Vec3,
    inv_dt: f32,
    x: Vec3,
    xn: &mut Vec3,
    v: &mut Vec3,
) -> f32 {
    let mut depth = 0.0f32;
    for a in 0..3 {
        if xn[a] < lo[a] {
            depth = depth.max(lo[a] - xn[a]);
            xn[a] = lo[a];
            v[a] = (lo[a] - x[a]) * inv_dt;
        } else if xn[a] > hi[a] {
            depth = depth.max(xn[a] - hi[a]);
            xn[a] = hi[a];
            v[a] = (hi[a] - x[a]) * inv_dt;
        }
    }
    depth
}

#[cfg(test)]
mod tests {
    use super::local_shift;
    use crate::kernel::Kernel;
    use glam::Vec3;

    /// A 7³ lattice of spacing d = 1 (support 2d), equal densities, and the lattice's centre
    /// with its neighbours within the support.
    fn lattice() -> (Kernel, Vec<Vec3>, Vec<f32>, usize, Vec<u32>) {
        let kernel = Kernel::wendland(2.0);
        let mut x = Vec::new();
        for i in 0..7 {
            for j in 0..7 {
                for k in 0..7 {
                    x.push(Vec3::new(i as f32, j as f32, k as f32));
                }
            }
        }
        let centre = 3 * 49 + 3 * 7 + 3;
        let nbrs = (0..x.len() as u32)
            .filter(|&k| k as usize != centre && (x[k as usize] - x[centre]).length() < 2.0)
            .collect();
        let rho = vec![1000.0; x.len()];
        (kernel, x, rho, centre, nbrs)
    }

    #[test]
    fn a_neighbourhood_moving_together_is_not_shifted() {
        let (kernel, x, rho, c, nbrs) = lattice();
        let own =
            |delta: &[Vec3]| local_shift(&kernel, &x, &rho, delta, c, nbrs.iter().copied(), 1.0);
        // Uniform: the whole neighbourhood drifts.
        let uniform = vec![Vec3::new(0.03, -0.02, 0.01); x.len()];
        assert!(own(&uniform).length() < 1e-7, "{}", own(&uniform));
        // Linear in x: the symmetric lattice's Shepard mean at the centre is the centre's own δ.
        let linear: Vec<Vec3> = x
            .iter()
            .map(|p| 0.01 * Vec3::new(p.x, 2.0 * p.y, -p.z))
            .collect();
        assert!(own(&linear).length() < 1e-6, "{}", own(&linear));
        // A checkerboard of ±δ along x, the particle-scale disorder shifting is for, is mostly
        // kept: the centre's neighbours nearest to it are of the other sign.
        let sign = |p: &Vec3| {
            if (p.x + p.y + p.z) as i32 % 2 == 0 {
                1.0
            } else {
                -1.0
            }
        };
        let checker: Vec<Vec3> = x.iter().map(|p| Vec3::X * 0.01 * sign(p)).collect();
        let kept = own(&checker);
        let ratio = kept.x / checker[c].x;
        assert!(
            ratio > 0.8 && ratio < 1.2 && kept.y == 0.0 && kept.z == 0.0,
            "{kept}"
        );
    }
}
