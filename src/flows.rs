//! Water that comes in and goes out, path-neutral: emitters (`[[emitter]]`) lay whole layers
//! of fluid on the run's lattice, and sinks (`[[sink]]`) and open domain faces
//! (`domain.open`) remove the fluid that enters them, at the end of a step
//! (`docs/method.md#emitters-and-sinks`).
//!
//! A nozzle is a rectangle or a disc of lattice sites across its normal n. Layer k leaves its
//! plane at t_k = start + k d / u and is then at u (t − t_k) along n. The fluid within the
//! nozzle's inflow region (`INFLOW_LAYERS` spacings along n from its plane, within its face)
//! moves at u n, prescribed, so the layers stay d apart until they leave it: new particles
//! neither overlap the last layer nor leave a gap, and the emitted fluid starts at ρ0. The
//! nozzle is not a wall: it stands anywhere, and the fluid ahead of it is pushed by the
//! prescribed layers as by a piston. On the BCC crystal (`lattice = "bcc"`) the layers leave
//! every s = 0.63 d, a square grid of the cube edge 2s each, the odd ones shifted s along
//! both axes: the crystal's layers normal to an axis.

use glam::Vec3;

use crate::scene::Scene;

/// How far out an open face's wall plane stands (m): beyond any particle's reach, so the wall
/// contact and the put-back never stop fluid there, and finite, so that the contact's
/// (plane − x) / Δt stays a number on a GPU (WGSL may assume no infinities).
pub const FAR: f32 = 1.0e30;

/// How deep the inflow region is, in spacings along the normal.
pub const INFLOW_LAYERS: f32 = 2.0;

/// One nozzle, ready to emit.
#[derive(Clone, Debug, PartialEq)]
pub struct Nozzle {
    pub center: Vec3,
    /// The unit normal: the way the water leaves.
    pub normal: Vec3,
    /// The in-plane axes (u, w) and the face's half extents along them (a disc: its radius
    /// twice, with `round`).
    axes: [Vec3; 2],
    half: [f32; 2],
    round: bool,
    /// The lattice sites of an even layer, on the nozzle's plane.
    pub sites: Vec<Vec3>,
    /// Those of an odd layer: the same on the simple cubic lattice; on the BCC crystal the
    /// other sublattice, shifted half a cell along both axes.
    odd_sites: Vec<Vec3>,
    /// How far apart the layers leave along the normal: d (on a stretched domain its step), or
    /// the BCC layer step 0.63 d.
    pitch: f64,
    pub speed: f32,
    speed64: f64,
    pub start: f64,
    pub end: f64,
}

/// The scene's emitters, sinks and open faces.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Flows {
    pub nozzles: Vec<Nozzle>,
    sinks: Vec<(Vec3, Vec3)>,
    /// [-x, +x, -y, +y, -z, +z].
    pub open: [bool; 6],
    lo: Vec3,
    hi: Vec3,
    d: f32,
}

fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

/// In-plane axes for the normal `n`: the world axis least along n, made normal to it, then
/// n × u, so that an axis-aligned nozzle's lattice runs along the domain's.
fn plane_axes(n: Vec3) -> [Vec3; 2] {
    let e = [Vec3::X, Vec3::Y, Vec3::Z]
        .into_iter()
        .min_by(|a, b| a.dot(n).abs().total_cmp(&b.dot(n).abs()))
        .expect("three axes");
    let u = (e - e.dot(n) * n).normalize();
    [u, n.cross(u)]
}

/// Lattice offsets across an extent of `2 half` at spacing `d`: round(2 half / d) sites,
/// centred.
fn lattice(half: f32, d: f32) -> Vec<f32> {
    let m = ((2.0 * half / d).round() as usize).max(1);
    (0..m)
        .map(|i| (i as f32 - 0.5 * (m as f32 - 1.0)) * d)
        .collect()
}

impl Flows {
    pub fn of(scene: &Scene) -> Flows {
        let d = scene.spacing() as f32;
        let crystal = scene.crystal();
        let stretched = scene.cubic_steps();
        let nozzles = scene
            .emitter
            .iter()
            .map(|e| {
                let normal = v3(e.normal).normalize();
                let axes = plane_axes(normal);
                let round = e.shape == "circle";
                let half = if round {
                    [0.5 * e.size[0] as f32; 2]
                } else {
                    [0.5 * e.size[0] as f32, 0.5 * e.size[1] as f32]
                };
                let center = v3(e.center);
                // On the BCC crystal a layer is a square grid of the cube edge 2s, the next
                // one s along the normal and shifted s along both axes: each site then stands
                // for the crystal's 4 s³, and a face a whole number of cells wide lays u A per
                // second.
                // The steps are the domain crystal's along the nozzle's axes, so that the
                // fluid it lays has the mass's density.
                // On a stretched simple cubic lattice its steps (`lattice::cubic_steps`).
                let along =
                    |st: &[f64; 3], v: Vec3| (0..3).map(|a| v[a].abs() as f64 * st[a]).sum::<f64>();
                let (cell, shift, pitch) = match (&crystal, &stretched) {
                    (Some(c), _) => {
                        let (su, sw) = (along(&c.step, axes[0]), along(&c.step, axes[1]));
                        (
                            [2.0 * su as f32, 2.0 * sw as f32],
                            [0.5 * su as f32, 0.5 * sw as f32],
                            along(&c.step, normal),
                        )
                    }
                    (None, Some(st)) => {
                        let cell = [along(st, axes[0]) as f32, along(st, axes[1]) as f32];
                        (cell, [0.0; 2], along(st, normal))
                    }
                    (None, None) => ([d; 2], [0.0; 2], scene.spacing()),
                };
                let layer = |sign: f32| {
                    let mut sites = Vec::new();
                    for &a in &lattice(half[0], cell[0]) {
                        for &b in &lattice(half[1], cell[1]) {
                            let (a, b) = (a + sign * shift[0], b + sign * shift[1]);
                            if !round || a * a + b * b <= half[0] * half[0] {
                                sites.push(center + a * axes[0] + b * axes[1]);
                            }
                        }
                    }
                    sites
                };
                let (sites, odd_sites) = (layer(-1.0), layer(1.0));
                Nozzle {
                    center,
                    normal,
                    axes,
                    half,
                    round,
                    sites,
                    odd_sites,
                    pitch,
                    speed: e.speed as f32,
                    speed64: e.speed,
                    start: e.start,
                    end: e.end.unwrap_or(scene.time.end),
                }
            })
            .collect();
        Flows {
            nozzles,
            sinks: scene.sink.iter().map(|s| (v3(s.min), v3(s.max))).collect(),
            open: scene.domain.open_faces(),
            lo: v3(scene.domain.min),
            hi: v3(scene.domain.max),
            d,
        }
    }

    /// Whether the scene has nothing that emits or removes.
    pub fn is_empty(&self) -> bool {
        self.nozzles.is_empty() && self.sinks.is_empty() && !self.open.contains(&true)
    }

    /// How many layers nozzle `k` has laid by time `t`: none before its start, then one when
    /// it starts and one more each pitch / u (d / u on the simple cubic lattice), until its
    /// end.
    pub fn layers_due(&self, k: usize, t: f64) -> u64 {
        let z = &self.nozzles[k];
        if t < z.start {
            return 0;
        }
        // Layer j leaves at start + j pitch / u; those leaving before `end` are laid.
        let per_layer = z.pitch / z.speed64;
        let by_t = ((t - z.start) / per_layer + 1e-9).floor() + 1.0;
        let in_all = ((z.end - z.start) / per_layer - 1e-9).ceil().max(0.0);
        // In f64 first, so that t = ∞ (the whole run) gives all of them.
        by_t.min(in_all) as u64
    }

    /// Where layer `layer` of nozzle `k` is at time `t`: its sites moved u (t − t_layer)
    /// along the normal.
    pub fn layer_at(&self, k: usize, layer: u64, t: f64) -> impl Iterator<Item = Vec3> + '_ {
        let z = &self.nozzles[k];
        let t_layer = z.start + layer as f64 * z.pitch / z.speed64;
        let along = (z.speed64 * (t - t_layer)).max(0.0) as f32;
        let sites = if layer % 2 == 0 {
            &z.sites
        } else {
            &z.odd_sites
        };
        sites.iter().map(move |&s| s + along * z.normal)
    }

    /// The layers due by time `t` that `laid` (each nozzle's count so far, advanced here) has
    /// not laid yet, nozzle by nozzle in layer order: each new particle's position and velocity.
    pub fn new_layers(&self, laid: &mut [u64], t: f64) -> Vec<(Vec3, Vec3)> {
        let mut out = Vec::new();
        for (k, z) in self.nozzles.iter().enumerate() {
            let due = self.layers_due(k, t);
            let velocity = z.speed * z.normal;
            for layer in laid[k]..due {
                out.extend(self.layer_at(k, layer, t).map(|x| (x, velocity)));
            }
            laid[k] = laid[k].max(due);
        }
        out
    }

    /// The nozzle whose inflow region holds `x`, if any: within its face (half a spacing to
    /// spare) and from half a spacing behind its plane to `INFLOW_LAYERS` spacings ahead.
    pub fn inflow(&self, x: Vec3) -> Option<usize> {
        self.nozzles.iter().position(|z| {
            let r = x - z.center;
            let along = r.dot(z.normal);
            if !(along >= -0.5 * self.d && along < INFLOW_LAYERS * self.d) {
                return false;
            }
            let (a, b) = (r.dot(z.axes[0]), r.dot(z.axes[1]));
            let m = 0.5 * self.d;
            if z.round {
                a * a + b * b <= (z.half[0] + m) * (z.half[0] + m)
            } else {
                a.abs() <= z.half[0] + m && b.abs() <= z.half[1] + m
            }
        })
    }

    /// Whether fluid at `x` is removed: inside a sink, or beyond an open face's plane.
    pub fn removes(&self, x: Vec3) -> bool {
        let beyond = (0..3).any(|a| {
            (self.open[2 * a] && x[a] < self.lo[a]) || (self.open[2 * a + 1] && x[a] > self.hi[a])
        });
        beyond
            || self
                .sinks
                .iter()
                .any(|(lo, hi)| x.cmpge(*lo).all() && x.cmple(*hi).all())
    }

    /// The flows as the GPU reads them (`shaders/helpers/flows.wgsl`), vec4 rows: the header
    /// (sinks, nozzles, the open faces' bits, d as f32 bits), each sink's corners, then four
    /// rows a nozzle: (centre, u), (normal, 1 for a disc), (axis u, half), (axis w, half).
    pub fn device_rows(&self) -> Vec<[f32; 4]> {
        let open = (0..6).fold(0u32, |m, k| m | ((self.open[k] as u32) << k));
        let word = f32::from_bits;
        let mut rows = vec![[
            word(self.sinks.len() as u32),
            word(self.nozzles.len() as u32),
            word(open),
            self.d,
        ]];
        let row = |v: Vec3, w: f32| [v.x, v.y, v.z, w];
        for &(lo, hi) in &self.sinks {
            rows.push(row(lo, 0.0));
            rows.push(row(hi, 0.0));
        }
        for z in &self.nozzles {
            rows.push(row(z.center, z.speed));
            rows.push(row(z.normal, z.round as u32 as f32));
            rows.push(row(z.axes[0], z.half[0]));
            rows.push(row(z.axes[1], z.half[1]));
        }
        rows
    }

    /// The particles the emitters lay over the whole run: sites × layers (for capacities and
    /// the footprint).
    pub fn emitted_over_run(&self) -> u64 {
        self.emitted_by(f64::INFINITY)
    }

    /// The particles the emitters have laid by time `t`.
    pub fn emitted_by(&self, t: f64) -> u64 {
        self.due_after(&vec![0; self.nozzles.len()], t)
    }

    /// The particles the layers due by `t` add to those `laid` (each nozzle's layers so far).
    pub fn due_after(&self, laid: &[u64], t: f64) -> u64 {
        (0..self.nozzles.len())
            .map(|k| {
                let (from, due) = (laid[k], self.layers_due(k, t).max(laid[k]));
                // Even layers among from..due, then odd ones.
                let even = due.div_ceil(2) - from.div_ceil(2);
                let z = &self.nozzles[k];
                z.sites.len() as u64 * even + z.odd_sites.len() as u64 * (due - from - even)
            })
            .sum()
    }

    /// Whether fluid can leave (a sink or an open face): then the live count may stay far
    /// below all that the emitters lay.
    pub fn has_outflow(&self) -> bool {
        !self.sinks.is_empty() || self.open.contains(&true)
    }
}

#[cfg(test)]
mod tests {
    use super::Flows;

    /// A 4 × 4 cm nozzle at d = 1 cm is 16 sites; at 1 m/s it lays a layer each 10 ms from its
    /// start, the one at its end not included: 45 layers over [0, 0.45) s, 16 by 0.15 s.
    #[test]
    fn layers_are_counted_to_the_end_and_not_past_it() {
        let scene: crate::scene::Scene = toml::from_str(
            r#"
name = "tap"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.3, 0.1]
[[emitter]]
center = [0.1, 0.25, 0.05]
normal = [0.0, -1.0, 0.0]
size = [0.04, 0.04]
speed = 1.0
end = 0.45
[physics]
particle_radius = 0.005
[time]
end = 0.8
"#,
        )
        .unwrap();
        let flows = Flows::of(&scene);
        assert_eq!(flows.nozzles[0].sites.len(), 16);
        assert_eq!(flows.layers_due(0, f64::INFINITY), 45);
        assert_eq!(flows.emitted_over_run(), 720);
        assert_eq!(flows.emitted_by(0.15), 16 * 16);
        assert_eq!(flows.due_after(&[16], 0.155), 0);
        assert_eq!(flows.due_after(&[16], 0.16), 16);
        // In a domain 20.5 × 30.5 × 10.5 spacings the sites and layers take its steps: 0.205 / 21
        // across x, 0.105 / 11 across z, and 0.305 / 31 along the normal.
        let text = toml::to_string(&scene)
            .unwrap()
            .replace("0.2, 0.3, 0.1]", "0.205, 0.305, 0.105]");
        let stretched: crate::scene::Scene = toml::from_str(&text).unwrap();
        let steps = stretched.cubic_steps().unwrap();
        let flows = Flows::of(&stretched);
        let z = &flows.nozzles[0];
        let xs: Vec<f32> = z.sites.iter().map(|p| p.x).collect();
        let gap = |v: &[f32]| {
            v.windows(2)
                .map(|w| (w[1] - w[0]).abs())
                .filter(|g| *g > 1e-6)
                .fold(f32::MAX, f32::min)
        };
        assert!(
            (gap(&xs) as f64 - steps[0]).abs() < 1e-6,
            "{} against {}",
            gap(&xs),
            steps[0]
        );
        let zs: Vec<f32> = z.sites.iter().map(|p| p.z).collect();
        assert!((gap(&zs) as f64 - steps[2]).abs() < 1e-6);
        assert!((z.pitch - steps[1]).abs() < 1e-12);
    }
}
