//! The rules both paths follow around their stages, path-neutral (neither `cpu/` nor `gpu/`
//! owns them): the time step, the pressure solve's bounds and the fluid depth they follow,
//! the retries of a step that moves too far, and the isolated-particle guard. Why each rule
//! is what it is: `docs/method.md`.

use glam::Vec3;

use crate::error::Result;
use crate::params::Params;
use crate::scene::{Scene, TimeSettings};

/// Fraction of an interior particle's |a_ii| below which a particle counts as isolated and
/// gets p = 0 (a particle with a single neighbour at half the support still has ~4 % of it).
pub const ISOLATED_DIAGONAL: f32 = 1e-4;

/// Halvings of Δt tried when a step would move a particle more than one spacing.
pub const MAX_RETRIES: u32 = 10;

/// The first solve tightens η by this factor and may take this many times the iteration cap
/// (it has no earlier pressure to warm-start from: `docs/method.md#still-water-at-the-default-settings`).
pub const FIRST_SOLVE_TIGHTENING: f32 = 0.03;
pub const FIRST_SOLVE_CAP_FACTOR: u32 = 10;

/// Layers of depth per iteration of the fewest a solve takes (`StepRules::solve_bounds`).
pub const LAYERS_PER_ITERATION: f32 = 15.0;

/// The scene's settings that only the host reads between submissions: the time step's and
/// the pressure solve's (η and the iteration bounds).
#[derive(Clone, Debug, PartialEq)]
pub struct StepRules {
    pub time: TimeSettings,
    /// η: the mean compression that ends a solve (a fraction of ρ0).
    pub max_density_error: f32,
    pub min_iterations: u32,
    pub max_iterations: u32,
    /// The time over which expanded interior fluid is recompressed (s; 0: never).
    pub expansion_time: f32,
}

/// How much of each density error one step's source asks the pressure to remove
/// (`StepRules::density_rates`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DensityRates {
    /// Of a compression: Δt / Δt_CFL, at most 1, so that a step shorter than the flow's own
    /// (a fixed Δt, a step that lands on a frame) removes it over the CFL step's time, not
    /// within itself with a pressure ∝ 1/Δt².
    pub compression: f32,
    /// Of an interior expansion: Δt / `expansion_time`, at most 1 (0 without).
    pub expansion: f32,
}

/// What one pressure solve may do (`StepRules::solve_bounds`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveBounds {
    /// η: the mean compression that ends the solve.
    pub eta: f32,
    /// The fewest iterations.
    pub min: u32,
    /// The most.
    pub cap: u32,
}

impl StepRules {
    pub fn of(scene: &Scene) -> StepRules {
        StepRules {
            time: scene.time.clone(),
            max_density_error: scene.solver.max_density_error as f32,
            min_iterations: scene.solver.min_iterations,
            max_iterations: scene.solver.max_iterations,
            expansion_time: scene.solver.expansion_time as f32,
        }
    }

    /// The Δt a run starts from (the previous step's, for the first CFL estimate).
    pub fn first_dt(&self) -> f32 {
        self.time.dt.unwrap_or(self.time.dt_max) as f32
    }

    /// (η, the fewest and the most iterations) of the solve of step `steps` (0 for the first)
    /// with the fluid `depth` layers deep (`fluid_depth`). The first solve converges
    /// `FIRST_SOLVE_TIGHTENING` tighter, up to `FIRST_SOLVE_CAP_FACTOR` times the cap; the
    /// fewest iterations are one per `LAYERS_PER_ITERATION` layers, rounded, and at least
    /// `min_iterations` (`docs/method.md#still-water-at-the-default-settings`).
    pub fn solve_bounds(&self, steps: u64, depth: f32) -> SolveBounds {
        let (eta, cap) = if steps == 0 {
            (
                self.max_density_error * FIRST_SOLVE_TIGHTENING,
                self.max_iterations.saturating_mul(FIRST_SOLVE_CAP_FACTOR),
            )
        } else {
            (self.max_density_error, self.max_iterations)
        };
        let by_depth = (depth / LAYERS_PER_ITERATION).round() as u32;
        SolveBounds {
            eta,
            min: self.min_iterations.max(by_depth).min(cap),
            cap,
        }
    }

    /// The time step: fixed, or by CFL from `vmax` = max|v + Δt_prev g| (for WCSPH,
    /// λ d / (c + vmax): sound must not cross more than λ spacings per step), and for IISPH
    /// also at most λ_p d / √(2 p̄ / ρ0) from the mean pressure p̄
    /// (`TimeSettings::pressure_cfl`), clamped to [dt_min, dt_max], then fitted to the caller's
    /// bound: when the bound (a frame time) is less than two steps away it is reached in one or
    /// two equal steps, never with a sliver. Returns (Δt, whether the CFL step was clamped at
    /// dt_min, the CFL step itself: what `density_rates` measures Δt against).
    pub fn choose_dt(
        &self,
        params: &Params,
        vmax: f32,
        pressure_mean: f32,
        dt_limit: f64,
    ) -> (f32, bool, f32) {
        let (cfl_dt, clamped) = self.cfl_step(params, vmax, pressure_mean);
        let (mut dt, clamped) = match self.time.dt {
            Some(fixed) => (fixed as f32, false),
            None => (cfl_dt, clamped),
        };
        let limit = dt_limit as f32;
        if limit <= dt {
            dt = limit;
        } else if limit < 2.0 * dt {
            dt = 0.5 * limit;
        }
        (dt, clamped, cfl_dt)
    }

    /// The step the CFL rules give (λ d / vmax and the pressure limit, clamped to
    /// [dt_min, dt_max]) whatever a fixed Δt or the caller's bound make of it, and whether it
    /// was clamped at dt_min.
    pub fn cfl_step(&self, params: &Params, vmax: f32, pressure_mean: f32) -> (f32, bool) {
        let ts = &self.time;
        let lambda_d = ts.cfl as f32 * params.spacing();
        let mut dt = if params.is_wcsph() {
            lambda_d / (params.sound_speed + vmax)
        } else if vmax > 0.0 {
            lambda_d / vmax
        } else {
            ts.dt_max as f32
        };
        let pressure_speed = (2.0 * pressure_mean / params.rest_density).sqrt();
        if !params.is_wcsph() && pressure_speed > 0.0 {
            dt = dt.min(ts.pressure_cfl as f32 * params.spacing() / pressure_speed);
        }
        let clamped = dt < ts.dt_min as f32;
        (dt.clamp(ts.dt_min as f32, ts.dt_max as f32), clamped)
    }

    /// The density rates of a step of `dt` whose CFL step is `cfl_dt` (`cfl_step`).
    pub fn density_rates(&self, dt: f32, cfl_dt: f32) -> DensityRates {
        DensityRates {
            compression: if dt < cfl_dt { dt / cfl_dt } else { 1.0 },
            expansion: if self.expansion_time > 0.0 {
                (dt / self.expansion_time).min(1.0)
            } else {
                0.0
            },
        }
    }
}

/// The depth of the fluid in layers at a step's start, from its mean pressure p̄ and its
/// height (the extent of the fluid particles' centres along gravity): the smaller of
/// 2 p̄ / (ρ0 |g| d), the depth of a column at rest with that mean pressure, and height / d + 1,
/// its layers (the pressure alone reads an impact's dynamic pressure as depth). 0 without
/// gravity.
pub fn fluid_depth(params: &Params, pressure_mean: f32, height: f32) -> f32 {
    let weight = params.rest_density * params.gravity().length() * params.spacing();
    if weight > 0.0 && pressure_mean > 0.0 {
        (2.0 * pressure_mean / weight).min(height / params.spacing() + 1.0)
    } else {
        0.0
    }
}

/// The upward direction −ĝ (zero without gravity) and the lowest and highest the domain
/// reaches along it. Both paths reduce each particle's height u = x·up as the two
/// non-negative offsets u − lo and hi − u (maxima; the GPU's `atomicMax` on their bits), and
/// `fluid_height` turns the two maxima into the fluid's height.
pub fn up_range(params: &Params) -> (Vec3, f32, f32) {
    let g = params.gravity();
    let up = if g.length() > 0.0 {
        -g / g.length()
    } else {
        Vec3::ZERO
    };
    let (a, b) = (
        params.domain_min.truncate() * up,
        params.domain_max.truncate() * up,
    );
    let (lo, hi) = (a.min(b), a.max(b));
    (up, lo.x + lo.y + lo.z, hi.x + hi.y + hi.z)
}

/// One particle's height offsets (u − lo, hi − u), clamped at 0, as both paths compute them.
#[inline]
pub fn height_offsets(x: Vec3, up: Vec3, lo: f32, hi: f32) -> (f32, f32) {
    let u = x.x * up.x + x.y * up.y + x.z * up.z;
    ((u - lo).max(0.0), (hi - u).max(0.0))
}

/// The fluid's height along gravity from the largest offsets `top` = max (u − lo) and
/// `bottom` = max (hi − u): max u − min u.
pub fn fluid_height(params: &Params, top: f32, bottom: f32) -> f32 {
    let (_, lo, hi) = up_range(params);
    (top + bottom - (hi - lo)).max(0.0)
}

/// The simulated time after a step of `dt` from `time` that was bounded by `dt_limit`. A step
/// that took the whole bound (`dt` is the bound rounded to f32) lands exactly on the bound's
/// end, a frame time or the run's end, instead of a rounding error short of it: otherwise the
/// run loop would see the end not yet reached and take a sliver step of ~1e-11 s, whose
/// pressures (∝ 1/Δt²) then spoil the next step's warm start.
pub fn advance_time(time: f64, dt: f32, dt_limit: f64) -> f64 {
    if dt == dt_limit as f32 {
        time + dt_limit
    } else {
        time + dt as f64
    }
}

/// The bound a step is given must leave time to step: a zero, negative or NaN bound is the
/// caller's error, not a step of that length (an infinite one means no bound).
pub fn check_dt_limit(dt_limit: f64) -> Result<()> {
    if dt_limit > 0.0 {
        Ok(())
    } else {
        Err(crate::Error::Unsupported(format!(
            "a step was asked to take at most {dt_limit} s: the bound must be a positive time"
        )))
    }
}
