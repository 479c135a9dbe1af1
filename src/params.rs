//! `Params`: the constants of one run. `encase` lays them out as the GPU uniform (its WGSL twin
//! is `Params` in `shaders/helpers/common.wgsl`; `tests/shaders.rs` checks every member's bytes).

use glam::{UVec4, Vec4};

use crate::kernel::lattice_mass;
use crate::kernel::Kernel;
use crate::scene::Scene;

/// Run constants shared by both paths.
#[derive(Clone, Copy, Debug, PartialEq, encase::ShaderType)]
pub struct Params {
    /// Gravity (m/s²), w unused.
    pub gravity: Vec4,
    /// Lower corner of the neighbour grid (m), w = cell size (m, equal to the support radius).
    pub grid_origin: Vec4,
    /// Cells along x, y, z; w = total cells.
    pub grid_dims: UVec4,
    /// Domain box (m): a particle that leaves it is put back inside and counted as escaped;
    /// w unused.
    pub domain_min: Vec4,
    pub domain_max: Vec4,
    /// The wall planes the contact and the put-back stop fluid at: the domain's, with each
    /// open face moved `crate::flows::FAR` out (what leaves there is outflow); w unused.
    pub wall_min: Vec4,
    pub wall_max: Vec4,
    /// Particle radius r (m).
    pub particle_radius: f32,
    /// Support radius h (m): 2 d, or 2.4 d on the BCC lattice (`lattice::Lattice::support`).
    pub support_radius: f32,
    /// Particle mass m (kg), chosen so an interior lattice particle has ρ = ρ0.
    pub particle_mass: f32,
    /// Rest density ρ0 (kg/m³).
    pub rest_density: f32,
    /// Kinematic viscosity ν (m²/s); 0 switches the viscosity pass off.
    pub viscosity: f32,
    /// Jacobi relaxation ω.
    pub omega: f32,
    /// Factor on the previous pressure used as initial guess.
    pub warm_start: f32,
    /// Kernel-gradient correction c of the particle lattice (see
    /// `kernel::lattice_gradient_correction`): the scale of the first step, which the solvers
    /// then adapt to the arrangement (`kernel::next_gradient_scale`).
    pub gradient_correction: f32,
    /// `ErrorMeasure` as u32 (0 compression, 1 signed).
    pub error_measure: u32,
    pub fluid_count: u32,
    pub boundary_count: u32,
    /// 1 / cell size: both paths find a cell by multiplying with it (a correctly rounded
    /// product on every device), so they put each particle in the same cell.
    pub inv_cell_size: f32,
    /// The kernel's constants as the CPU computed them (W and ∇W scale, gradient correction
    /// included), so the GPU does not recompute them with its own rounding.
    pub kernel_k: f32,
    pub kernel_l: f32,
    /// 0 IISPH, 1 WCSPH.
    pub method: u32,
    /// WCSPH state equation: 0 Tait (exponent 7), 1 linear.
    pub equation: u32,
    /// WCSPH stiffness (Pa): B for Tait, k for linear.
    pub stiffness: f32,
    /// WCSPH speed of sound c (m/s), for the time step.
    pub sound_speed: f32,
    /// The boundary samples' pseudo-mass Ψ_b (kg): the walls are frozen fluid, Ψ_b = m
    /// (`sampling`), one value both paths read.
    pub boundary_psi: f32,
    /// 0 the cubic spline, 1 Wendland C2.
    pub kernel_shape: u32,
    /// The particle-shifting coefficient A (`solver.shifting`; 0: no shifting, and always 0
    /// for WCSPH).
    pub shifting: f32,
    /// Particles below this fraction of ρ0 (at the free surface) are not shifted.
    pub shift_min_density: f32,
    /// The interior band of c = |G_i + B_i| h / ρ0: below `interior_lo` a particle is interior
    /// (its expansion is recompressed), above `interior_hi` it is at the free surface (it
    /// may expand freely), linear between.
    pub interior_lo: f32,
    pub interior_hi: f32,
    /// The viscosity's pair-sum factor, 2(d + 2) made exact on the lattice
    /// (`kernel::lattice_laplacian_factor`).
    pub laplacian_factor: f32,
    /// 1 where an expansion is recompressed next to walls too (the BCC crystal: its gaps at
    /// solids whose faces do not fit it stay open otherwise; `docs/wall-pressure.md#the-bcc-crystal`),
    /// 0 where particles with a wall sample in reach keep theirs (the simple cubic lattice).
    pub expand_at_walls: u32,
    /// (C_s d)² of the Smagorinsky eddy viscosity ν_i = ν + (C_s d)² |S_i| (m²; 0: off,
    /// `docs/wall-pressure.md#a-smagorinsky-eddy-viscosity`).
    pub eddy_length2: f32,
}

/// Particles denser than this fraction of ρ0 are shifted: the ones at a free surface, whose
/// kernel is cut, are not.
pub const SHIFT_MIN_DENSITY: f32 = 0.95;

/// The largest shift of one step, in spacings.
pub const SHIFT_CAP: f32 = 0.1;

/// How far below `shift_min_density` (a fraction of ρ0) the shift fades to nothing.
pub const SHIFT_FADE: f32 = 0.05;

/// (lo, hi) of c = |G_i + B_i| h / ρ0 over which a shift loses its part normal to the free
/// surface: shifting the surface band outward raised the energy of a dam break at CFL 1 above
/// its start by a tenth of what it could release, and starting the fade at 0.1 (the interior
/// band) took the regularity the wall's run-up needs (`docs/method.md#particle-shifting`).
pub const SHIFT_SURFACE_BAND: [f32; 2] = [0.3, 0.6];

/// (lo, hi) of the interior factor's band in c = |G_i + B_i| h / ρ0: on the lattice the
/// surface layer reads 0.88–1.0 and every other layer less than 10⁻⁵; in a splash the interior
/// reads 0.02–0.2 (`docs/method.md#volume-through-a-splash`).
pub const INTERIOR_BAND: [f32; 2] = [0.1, 0.3];

pub const METHOD_IISPH: u32 = 0;
pub const METHOD_WCSPH: u32 = 1;

impl Params {
    /// Builds the constants for a scene with the given particle counts.
    pub fn new(scene: &Scene, fluid_count: usize, boundary_count: usize) -> Params {
        let r = scene.physics.particle_radius as f32;
        let d = 2.0 * r;
        let h = (2.0 * scene.physics.lattice.support()) as f32 * r;
        let kernel = Kernel::of_shape(scene.physics.kernel, h);
        let rho0 = scene.physics.rest_density as f32;
        // m, the gradient correction and the viscosity's factor of the crystal the particles
        // start on.
        let [mass, gradient_correction, laplacian_factor] =
            match (scene.crystal(), scene.cubic_steps()) {
                (Some(c), _) => {
                    crate::kernel::crystal_constants(&kernel, &c.offsets(h as f64), rho0)
                }
                (None, Some(steps)) => {
                    let offsets = crate::lattice::cubic_offsets(steps, h as f64);
                    crate::kernel::crystal_constants(&kernel, &offsets, rho0)
                }
                (None, None) => {
                    let c = crate::kernel::lattice_gradient_correction(&kernel, d);
                    let f =
                        crate::kernel::lattice_laplacian_factor(&kernel.with_gradient_scale(c), d);
                    [lattice_mass(&kernel, d, rho0), c, f]
                }
            };
        // The grid covers the domain plus the wall layers plus one cell of slack, and as far
        // again as any point of that moves with a moving domain (its turn included).
        let slack = crate::scene::WALL_LAYERS as f64 * d as f64 + h as f64;
        let travel = scene.domain.motion.as_ref().map_or(0.0, |m| {
            let (lo, hi) = (scene.domain.min, scene.domain.max);
            m.sweep_length(lo.map(|x| x - slack), hi.map(|x| x + slack))
        });
        let pad = slack + travel;
        let mut origin = [0.0f32; 4];
        let mut dims = [0u32; 4];
        for a in 0..3 {
            let lo = scene.domain.min[a] - pad;
            let hi = scene.domain.max[a] + pad;
            origin[a] = lo as f32;
            dims[a] = (((hi - lo) / h as f64).ceil() as u32).max(1);
        }
        origin[3] = h;
        dims[3] = dims[0] * dims[1] * dims[2];
        let g = scene.physics.gravity;
        let s = &scene.solver;
        let open = scene.domain.open_faces();
        let wall = |a: usize, upper: bool| {
            let (face, plane) = if upper {
                (open[2 * a + 1], scene.domain.max[a] as f32)
            } else {
                (open[2 * a], scene.domain.min[a] as f32)
            };
            match (face, upper) {
                (false, _) => plane,
                (true, false) => -crate::flows::FAR,
                (true, true) => crate::flows::FAR,
            }
        };
        Params {
            gravity: Vec4::new(g[0] as f32, g[1] as f32, g[2] as f32, 0.0),
            grid_origin: Vec4::from_array(origin),
            grid_dims: UVec4::from_array(dims),
            domain_min: Vec4::new(
                scene.domain.min[0] as f32,
                scene.domain.min[1] as f32,
                scene.domain.min[2] as f32,
                0.0,
            ),
            domain_max: Vec4::new(
                scene.domain.max[0] as f32,
                scene.domain.max[1] as f32,
                scene.domain.max[2] as f32,
                0.0,
            ),
            wall_min: Vec4::new(wall(0, false), wall(1, false), wall(2, false), 0.0),
            wall_max: Vec4::new(wall(0, true), wall(1, true), wall(2, true), 0.0),
            particle_radius: r,
            support_radius: h,
            particle_mass: mass,
            rest_density: rho0,
            viscosity: scene.physics.viscosity as f32,
            omega: s.omega as f32,
            warm_start: s.warm_start as f32,
            gradient_correction,
            error_measure: s.error_measure as u32,
            fluid_count: fluid_count as u32,
            boundary_count: boundary_count as u32,
            inv_cell_size: 1.0 / h,
            kernel_k: 0.0,
            kernel_l: 0.0,
            method: match s.method {
                crate::scene::Method::Iisph => METHOD_IISPH,
                crate::scene::Method::Wcsph => METHOD_WCSPH,
            },
            equation: (s.equation == crate::scene::Equation::Linear) as u32,
            stiffness: s.eos_stiffness(scene) as f32,
            sound_speed: s.sound_speed(scene) as f32,
            boundary_psi: mass,
            kernel_shape: kernel.is_wendland() as u32,
            shifting: if s.method == crate::scene::Method::Iisph {
                s.shifting as f32
            } else {
                0.0
            },
            shift_min_density: SHIFT_MIN_DENSITY,
            interior_lo: INTERIOR_BAND[0],
            interior_hi: INTERIOR_BAND[1],
            laplacian_factor,
            expand_at_walls: scene.crystal().is_some() as u32,
            eddy_length2: (scene.physics.smagorinsky * scene.spacing()).powi(2) as f32,
        }
        .with_kernel_constants()
    }

    fn with_kernel_constants(mut self) -> Params {
        (self.kernel_k, self.kernel_l) = self.kernel().constants();
        self
    }

    /// Particle spacing d = 2r (m).
    pub fn spacing(&self) -> f32 {
        2.0 * self.particle_radius
    }

    /// Whether the viscosity pass runs: a viscosity ν, or the eddy viscosity.
    pub fn is_viscous(&self) -> bool {
        self.viscosity > 0.0 || self.eddy_length2 > 0.0
    }

    /// The scene's kernel with the lattice's gradient correction: the kernel of the first step
    /// and of the constants derived from the ideal lattice (`diagonal_scale`).
    pub fn kernel(&self) -> Kernel {
        self.kernel_scaled(self.gradient_correction)
    }

    /// Whether the gradient scale follows the arrangement (the cubic spline) or stays the
    /// lattice's (Wendland C2; see `next_gradient_scale`).
    pub fn adapts_gradient_scale(&self) -> bool {
        self.kernel_shape == 0
    }

    /// The gradient scale the next step takes, from the current one and the interior
    /// particles' moment sum (`kernel::next_gradient_scale`). Only the cubic spline adapts:
    /// Wendland C2 keeps the lattice's correction, which held a settled pool's pressure
    /// gradient closer to ρ0 g (`docs/method.md#kernel-gradient-correction`).
    pub fn next_gradient_scale(&self, current: f32, moment_sum: f64, interior: u32) -> f32 {
        if !self.adapts_gradient_scale() {
            return self.gradient_correction;
        }
        crate::kernel::next_gradient_scale(current, moment_sum, interior, self.gradient_correction)
    }

    /// The scene's kernel with ∇W scaled by `scale` (the solvers follow the particle arrangement
    /// with `kernel::next_gradient_scale`, starting from `gradient_correction`).
    pub fn kernel_scaled(&self, scale: f32) -> Kernel {
        let kernel = if self.kernel_shape == 1 {
            Kernel::wendland(self.support_radius)
        } else {
            Kernel::new(self.support_radius)
        };
        kernel.with_gradient_scale(scale)
    }

    /// |a_ii| of an interior lattice particle per unit Δt²: (m/ρ0)² Σ_k |∇W(x_k)|² over the
    /// lattice (the scale of the isolated-particle guard on both paths).
    pub fn diagonal_scale(&self) -> f32 {
        let kernel = self.kernel();
        let d = self.spacing();
        let mut grad2 = 0.0f32;
        for z in -2i32..=2 {
            for y in -2i32..=2 {
                for x in -2i32..=2 {
                    let g = kernel.grad_w(glam::Vec3::new(x as f32, y as f32, z as f32) * d);
                    grad2 += g.length_squared();
                }
            }
        }
        (self.particle_mass / self.rest_density).powi(2) * grad2
    }

    pub fn is_wcsph(&self) -> bool {
        self.method == METHOD_WCSPH
    }

    /// p = max(0, EOS(ρ)) for WCSPH.
    pub fn eos(&self, rho: f32) -> f32 {
        let ratio = rho / self.rest_density;
        let p = if self.equation == 1 {
            self.stiffness * (ratio - 1.0)
        } else {
            let r2 = ratio * ratio;
            let r7 = r2 * r2 * r2 * ratio;
            self.stiffness * (r7 - 1.0)
        };
        p.max(0.0)
    }

    pub fn gravity(&self) -> glam::Vec3 {
        self.gravity.truncate()
    }

    /// The interior factor of a particle whose G_i + B_i is `grad`: 1 inside the fluid, 0 at
    /// its free surface, linear over `INTERIOR_BAND` (the twin of `interior_factor` in
    /// `source.wgsl`).
    #[inline]
    pub fn interior_factor(&self, grad: glam::Vec3) -> f32 {
        let c = grad.length() * self.support_radius / self.rest_density;
        ((self.interior_hi - c) / (self.interior_hi - self.interior_lo)).clamp(0.0, 1.0)
    }
}
