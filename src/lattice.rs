//! The crystal the particles start on. The simple cubic lattice of spacing d is the default;
//! its support is 2 d, the widest at which it is stable under pressure. The body-centred cubic
//! one (`lattice = "bcc"`) has the same number density 1/d³ and is stable at a support of
//! 2.4 d, which quiets wall pressures (`docs/wall-pressure.md#the-bcc-crystal`).

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Which crystal the fluid, the walls and the obstacles are sampled on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Lattice {
    /// Simple cubic, spacing d, support 2 d (the default).
    #[default]
    Cubic,
    /// Body-centred cubic of the same number density, support 2.4 d: about twice the pairs.
    Bcc,
}

impl Lattice {
    /// The kernel's support radius in spacings: where the lattice under a hydrostatic pressure
    /// has no growing mode (`tests/kernel.rs`).
    pub fn support(self) -> f64 {
        match self {
            Lattice::Cubic => 2.0,
            Lattice::Bcc => 2.4,
        }
    }

    /// The scene-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            Lattice::Cubic => "cubic",
            Lattice::Bcc => "bcc",
        }
    }
}

/// The simple cubic lattice's step along each axis of the domain [lo, hi]: d stretched or
/// squeezed to len / round(len / d), as the walls' samples are (`sampling::wall_axis`), so that
/// fluid filling the domain meets both walls of an axis half a step from their planes. `None`
/// where every axis holds a whole number of spacings (to 10⁻⁹): the fluid then keeps each
/// block's own lattice. Without it a pool 37.5 spacings long started a spacing short of its far
/// wall and burst into the gap at 4–19 m/s (`docs/method.md#walls`).
pub fn cubic_steps(lo: [f64; 3], hi: [f64; 3], d: f64) -> Option<[f64; 3]> {
    let steps: [f64; 3] = std::array::from_fn(|a| cubic_layers(hi[a] - lo[a], d).1);
    steps.iter().any(|&s| stretched(s, d)).then_some(steps)
}

/// The layers a length `len` holds at spacing d, round(len / d) (at least 1), and their step.
pub fn cubic_layers(len: f64, d: f64) -> (usize, f64) {
    let n = (len / d).round().max(1.0);
    (n as usize, len / n)
}

/// Whether a step differs from d by more than rounding (10⁻⁹ of it).
pub fn stretched(step: f64, d: f64) -> bool {
    (step / d - 1.0).abs() > 1e-9
}

/// The offsets of the simple cubic lattice with these steps closer than `reach`, the origin
/// included (what `kernel::crystal_constants` sums).
pub fn cubic_offsets(step: [f64; 3], reach: f64) -> Vec<Vec3> {
    offsets_where(step, reach, |_| true)
}

/// The offsets k·step closer than `reach` whose index triple k is a site.
fn offsets_where(step: [f64; 3], reach: f64, site: impl Fn([i64; 3]) -> bool) -> Vec<Vec3> {
    let n: [i64; 3] = std::array::from_fn(|a| (reach / step[a]).ceil() as i64 + 1);
    let mut out = Vec::new();
    for z in -n[2]..=n[2] {
        for y in -n[1]..=n[1] {
            for x in -n[0]..=n[0] {
                if !site([x, y, z]) {
                    continue;
                }
                let p = Vec3::new(
                    (x as f64 * step[0]) as f32,
                    (y as f64 * step[1]) as f32,
                    (z as f64 * step[2]) as f32,
                );
                if p.length() < reach as f32 {
                    out.push(p);
                }
            }
        }
    }
    out
}

/// A body-centred cubic crystal fitted to a box. Its sites lie on layers normal to each axis,
/// at origin + (k + ½) step, and a site is every index triple whose three entries have the
/// same parity. The unstretched layer step is a/2 with a = 2^⅓ d, the cube edge of a BCC
/// lattice of number density 1/d³; each axis stretches it to a whole number of layers over the
/// box, so that every face lies half a step beyond the last layer, as the simple cubic
/// lattice's faces lie ½ d beyond its last.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crystal {
    pub origin: [f64; 3],
    pub step: [f64; 3],
    /// The layers inside the box along each axis.
    pub layers: [i64; 3],
}

/// The layers of wall behind a plane: 3.5 steps (2.2 d) reach past what a particle at the
/// plane sees at a support of 2.4 d less one step.
pub const BCC_WALL_LAYERS: i64 = 4;

/// How far the domain's crystal may be stretched or squeezed along an axis: at 2.4 d a BCC
/// lattice stretched 3 % along an axis is still stable under pressure, one stretched 6 % along
/// two is not (`tests/kernel.rs`). A domain 17 layers (11 d) or more across always fits.
pub const MAX_STRETCH: f64 = 0.03;

impl Crystal {
    /// The layer step of an unstretched BCC lattice of spacing d (0.63 d).
    pub fn unstretched_step(d: f64) -> f64 {
        0.5 * 2f64.cbrt() * d
    }

    /// The crystal fitted to the box [lo, hi].
    pub fn fitted(lo: [f64; 3], hi: [f64; 3], d: f64) -> Crystal {
        let s = Self::unstretched_step(d);
        let layers = std::array::from_fn(|a| ((hi[a] - lo[a]) / s).round().max(1.0) as i64);
        Crystal {
            origin: lo,
            step: std::array::from_fn(|a| (hi[a] - lo[a]) / layers[a] as f64),
            layers,
        }
    }

    /// Whether the index triple is a site.
    pub fn is_site(k: [i64; 3]) -> bool {
        (k[0] - k[1]).rem_euclid(2) == 0 && (k[1] - k[2]).rem_euclid(2) == 0
    }

    /// Where layer triple k lies.
    pub fn at(&self, k: [i64; 3]) -> [f64; 3] {
        std::array::from_fn(|a| self.origin[a] + (k[a] as f64 + 0.5) * self.step[a])
    }

    /// The layer triple nearest to p.
    pub fn index(&self, p: [f64; 3]) -> [i64; 3] {
        std::array::from_fn(|a| ((p[a] - self.origin[a]) / self.step[a] - 0.5).round() as i64)
    }

    /// The sites whose layers lie `extra` layers or fewer beyond the box on each side, with
    /// their layer triples, z slowest.
    pub fn sites(&self, extra: i64) -> impl Iterator<Item = ([i64; 3], [f64; 3])> + '_ {
        let n = self.layers;
        (-extra..n[2] + extra).flat_map(move |z| {
            (-extra..n[1] + extra).flat_map(move |y| {
                (-extra..n[0] + extra)
                    .map(move |x| [x, y, z])
                    .filter(|&k| Self::is_site(k))
                    .map(move |k| (k, self.at(k)))
            })
        })
    }

    /// The offsets (m) from a site to every site within `reach`, itself included: what the
    /// lattice sums run over.
    pub fn offsets(&self, reach: f64) -> Vec<Vec3> {
        offsets_where(self.step, reach, Self::is_site)
    }

    /// The volume each site stands for: 4 steps cubed, d³ unstretched.
    pub fn site_volume(&self) -> f64 {
        4.0 * self.step[0] * self.step[1] * self.step[2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_unstretched_crystal_has_the_cubic_lattices_number_density() {
        let c = Crystal::fitted([0.0; 3], [1.0; 3], 0.05);
        // 1 m / 0.0315 m = 31.75 layers, rounded to 32 and stretched by 0.8 %.
        assert_eq!(c.layers, [32; 3]);
        let n = c.sites(0).count() as f64;
        assert_eq!(n, (32.0f64.powi(3) / 4.0).round());
        assert!((c.site_volume() * n - 1.0).abs() < 1e-12);
        let s = Crystal::unstretched_step(1.0);
        assert!((4.0 * s * s * s - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_site_has_the_bcc_lattices_neighbour_shells() {
        let c = Crystal {
            origin: [0.0; 3],
            step: [0.5; 3],
            layers: [4; 3],
        };
        // Cube edge 1: 8 nearest at √3/2, 6 at 1, 12 at √2, 24 at √11/2.
        let count = |r: f64| c.offsets(r).len() - 1;
        assert_eq!(count(0.9), 8);
        assert_eq!(count(1.01), 14);
        assert_eq!(count(1.42), 26);
        assert_eq!(count(1.66), 50);
    }
}
