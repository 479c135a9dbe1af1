//! The integrate stage: symplectic Euler stopped at the wall planes, the non-finite check and
//! the guard rail that puts an escaped particle back. The GPU twin is `gpu/integrate.rs` with
//! `shaders/integrate.wgsl`.

use glam::Vec3;
use rayon::prelude::*;

use super::iisph::CpuIisph;

impl CpuIisph {
    /// Symplectic Euler into x_new / v_new, stopped at the wall planes; returns the largest
    /// displacement.
    pub(super) fn integrate(&mut self, dt: f32) -> f32 {
        let n = self.x.len();
        self.v_new.resize(n, Vec3::ZERO);
        self.x_new.resize(n, Vec3::ZERO);
        let (lo, hi, inv_dt) = self.contact_planes(dt);
        let (x, vs, ap, boxes) = (&self.x, &self.v_star, &self.a_p, &self.obstacles);
        let fields = &self.fields;
        let (count, depth, vmax) = self
            .x_new
            .par_iter_mut()
            .zip(self.v_new.par_iter_mut())
            .enumerate()
            .map(|(i, (xn, vn))| {
                *vn = vs[i] + dt * ap[i];
                *xn = x[i] + dt * *vn;
                let mut depth = stop_at_walls(lo, hi, inv_dt, x[i], xn, vn);
                for &(bl, bh) in boxes {
                    depth = depth.max(stop_at_obstacle(bl, bh, inv_dt, x[i], xn, vn));
                }
                for f in fields {
                    depth = depth.max(f.stop(inv_dt, x[i], xn, vn));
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
    /// least `shift_min_density` ρ0 dense moves down its concentration gradient by
    /// δ = −A d |v| Δt ∇C_i, ∇C_i = (G_i + B_i)/ρ0 from this step's source stage, at most
    /// `SHIFT_CAP` spacings; a shift that would leave the domain or enter an obstacle is not
    /// made. Velocities are kept. `docs/method.md#particle-shifting`.
    pub(super) fn shift(&mut self, dt: f32) {
        let params = &self.params;
        if params.shifting <= 0.0 {
            return;
        }
        let (gs, rho, boxes, fields) = (&self.grad_sum, &self.rho, &self.obstacles, &self.fields);
        self.x_new
            .par_iter_mut()
            .zip(self.v_new.par_iter())
            .enumerate()
            .for_each(|(i, (x, v))| {
                if let Some(y) = shifted(params, *x, *v, gs[i], rho[i], dt) {
                    let in_obstacle = boxes
                        .iter()
                        .any(|&(lo, hi)| y.cmpgt(lo).all() && y.cmplt(hi).all())
                        || fields.iter().any(|f| f.sample(y).0 < 0.0);
                    if !in_obstacle {
                        *x = y;
                    }
                }
            });
    }

    /// Puts particles that left the domain back ½ spacing inside it, removing the velocity
    /// component that carried them out. Returns how many.
    pub(super) fn confine(&mut self) -> u32 {
        // Not through an open face: what leaves there is outflow (`flows`).
        let (lo, hi) = self.flows.planes(
            self.params.domain_min.truncate(),
            self.params.domain_max.truncate(),
        );
        let inset = self.params.particle_radius;
        self.x_new
            .par_iter_mut()
            .zip(self.v_new.par_iter_mut())
            .map(|(x, v)| {
                let mut out = false;
                for a in 0..3 {
                    if x[a] < lo[a] {
                        x[a] = lo[a] + inset;
                        v[a] = v[a].max(0.0);
                        out = true;
                    } else if x[a] > hi[a] {
                        x[a] = hi[a] - inset;
                        v[a] = v[a].min(0.0);
                        out = true;
                    }
                }
                out as u32
            })
            .sum()
    }
}

/// The position particle shifting moves `x` to (`CpuIisph::shift`, the twin of `shifted` in
/// `integrate.wgsl`), or None where it does not move it: below `shift_min_density` ρ0, no
/// gradient, or out of the domain.
#[inline]
pub(super) fn shifted(
    params: &crate::params::Params,
    x: Vec3,
    v: Vec3,
    grad: Vec3,
    rho: f32,
    dt: f32,
) -> Option<Vec3> {
    // Fading in over the last 5 % below `shift_min_density` ρ0: a cut-off there made the shift
    // of a particle near it, and so the flow, jump with the last bit of its density.
    let weight =
        ((rho / params.rest_density - params.shift_min_density) / crate::params::SHIFT_FADE + 1.0)
            .min(1.0);
    if !(weight > 0.0) {
        return None;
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
    let y = x + delta;
    let (lo, hi) = (params.domain_min.truncate(), params.domain_max.truncate());
    (len > 0.0 && y.cmpge(lo).all() && y.cmple(hi).all()).then_some(y)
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
