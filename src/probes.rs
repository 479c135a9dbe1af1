//! Probes (`[[probe]]`): sensors read from the fluid's state during a run, into `probes.csv`.
//!
//! Every kind is an SPH interpolation over the fluid particles within the kernel's support h
//! of a point, with the scene's kernel W:
//! - **pressure** at a point q: the fluid pressure extrapolated to q as the wall samples' is
//!   (Method, "Wall pressure"): Σ_f (p_f + ρ_f g·(q − x_f)) W(q − x_f) / Σ_f W(q − x_f), so a
//!   sensor on a wall reads the pressure the fluid exerts there, hydrostatic offset included.
//!   With a `normal` only fluid on that side of the face counts, and with a `radius` the value
//!   is the mean over the sensor's disc (its centre and six points at 0.6 r). No fluid within
//!   h: the sensor is dry and reads 0. Negative values read 0 (the solver's p ≥ 0).
//! - **height** along the vertical line through (x, z): the fluid fraction
//!   c(y) = Σ_f (m / ρ0) W(q − x_f) is sampled every d/8 upward from d/2 above the floor (the
//!   domain's, or the top of the highest box obstacle under the line); the
//!   height is where c first falls below ½, linearly interpolated: the top of the water
//!   standing on the floor, not spray or a jet above an air gap. 0 when dry.
//! - **velocity** at a point: Σ_f (m/ρ_f) v_f W / Σ_f (m/ρ_f) W (Shepard); 0 when dry.
//! - **force** on a named obstacle: the pressure (as above, with the face's outward normal)
//!   integrated over its surface, each point's p dA pushing into the obstacle: a box's six
//!   faces on a grid of d/2, a mesh's triangles each cut into triangles of edges up to d/2.
//!   Faces flush with a wall are dry and add nothing. With `about = c` also the torque
//!   Σ (x − c) × (−p dA) about c.
//!
//! Each probe reads a fixed set of points (`ProbePoint`, from the scene alone): a pressure
//! sensor its disc's seven, a height gauge its vertical line's samples, a velocity probe one,
//! a force probe its obstacle's face grid. At each point a backend sums over the fluid
//! (`PointSums`), and `ProbeSet::values` turns the sums into the probes' values on the host,
//! the same code for both paths. The CPU path sums in `point_sums`; the GPU path sums on the
//! device (`probes.wgsl`), in the last submission of the step that the row is due after, and
//! reads the sums back with that submission's `info`.

use std::borrow::Cow;
use std::collections::HashMap;
use std::ops::Range;

use glam::Vec3;

use crate::params::Params;
use crate::scene::{Obstacle, Probe, ProbeKind, Scene};
use crate::state::Snapshot;

/// A point where probes read the fluid: `at`, and the face normal into the fluid (only fluid
/// on that side counts; zero: all fluid within the support counts).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProbePoint {
    pub at: Vec3,
    pub normal: Vec3,
}

/// The sums at a point q over the fluid particles f within the support on its side, with
/// w = W(q − x_f) > 0 and V_f = m/ρ_f.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PointSums {
    /// Σ w (p_f + ρ_f g·(q − x_f)): the extrapolated pressure's numerator.
    pub pressure: f32,
    /// Σ w.
    pub weight: f32,
    /// Σ V_f w: the Shepard sum of the velocity.
    pub volume: f32,
    /// Σ (m/ρ0) w: the fluid fraction a height gauge reads, with each particle's rest volume
    /// (with V_f a free surface's particles, short of neighbours, counted large and the level
    /// read 0.05 d high on the simple cubic lattice, 0.19 d on the BCC crystal).
    pub fraction: f32,
    /// Σ V_f w v_f.
    pub momentum: Vec3,
}

impl PointSums {
    /// The extrapolated pressure, at least 0; 0 when dry.
    fn pressure(&self) -> f32 {
        if self.weight > 0.0 {
            (self.pressure / self.weight).max(0.0)
        } else {
            0.0
        }
    }

    /// The Shepard-interpolated velocity; 0 when dry.
    fn velocity(&self) -> Vec3 {
        if self.volume > 0.0 {
            self.momentum / self.volume
        } else {
            Vec3::ZERO
        }
    }
}

fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

/// The fluid particles binned by cells of the kernel's support, for the CPU's point sums.
struct Bins {
    cell: f32,
    map: HashMap<[i32; 3], Vec<u32>>,
}

impl Bins {
    fn new(positions: &[Vec3], cell: f32) -> Bins {
        let mut map: HashMap<[i32; 3], Vec<u32>> = HashMap::new();
        for (i, x) in positions.iter().enumerate() {
            map.entry(Self::key(*x, cell)).or_default().push(i as u32);
        }
        Bins { cell, map }
    }

    fn key(x: Vec3, cell: f32) -> [i32; 3] {
        let k = (x / cell).floor();
        [k.x as i32, k.y as i32, k.z as i32]
    }

    /// Calls `f` for every particle in the 3 × 3 × 3 cells around q, in a fixed order.
    fn around(&self, q: Vec3, mut f: impl FnMut(usize)) {
        let c = Self::key(q, self.cell);
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if let Some(ids) = self.map.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        ids.iter().for_each(|&i| f(i as usize));
                    }
                }
            }
        }
    }
}

/// The sums at every point for the state `s` (the CPU path's evaluation; `probes.wgsl` is
/// its twin on the device).
pub fn point_sums(points: &[ProbePoint], params: &Params, s: &Snapshot) -> Vec<PointSums> {
    let kernel = params.kernel();
    let (mass, gravity) = (params.particle_mass, params.gravity());
    let rest_volume = mass / params.rest_density;
    let bins = Bins::new(&s.positions, kernel.h);
    points
        .iter()
        .map(|pt| {
            let q = pt.at;
            let mut sums = PointSums::default();
            bins.around(q, |j| {
                let xj = s.positions[j];
                if pt.normal.dot(xj - q) < 0.0 {
                    return;
                }
                let w = kernel.w((q - xj).length());
                if w > 0.0 {
                    let rho = s.densities[j];
                    let vw = mass / rho * w;
                    sums.pressure += w * (s.pressures[j] + rho * gravity.dot(q - xj));
                    sums.weight += w;
                    sums.volume += vw;
                    sums.fraction += rest_volume * w;
                    sums.momentum += vw * s.velocities[j];
                }
            });
            sums
        })
        .collect()
}

/// Every probe's points, in scene order, with the range of each probe's and, for force
/// probes, each point's area times its face's outward normal (zero for the others).
pub struct ProbePoints {
    pub points: Vec<ProbePoint>,
    ranges: Vec<Range<usize>>,
    areas: Vec<Vec3>,
    /// The force probes' points that move with their obstacle.
    pub motion: PointMotion,
}

/// The probe points that move with an obstacle (a force probe's on a moving obstacle), and
/// the obstacle's motion: both paths read them where the obstacle stands at the row's time.
#[derive(Clone, Debug, Default)]
pub struct PointMotion {
    parts: Vec<(Range<usize>, crate::motion::Motion)>,
}

impl PointMotion {
    /// Whether every probe point stands still.
    pub fn is_empty(&self) -> bool {
        self.parts.is_empty()
    }

    /// `points` with each moving part placed where its obstacle stands at time `t`, its
    /// normals turned with it (borrowed as they are when nothing moves).
    pub fn place<'a>(&self, points: &'a [ProbePoint], t: f64) -> Cow<'a, [ProbePoint]> {
        self.each_part(points, t, |pose, p| {
            (p.at, p.normal) = (pose.place(p.at), pose.dir_from_body(p.normal))
        })
    }

    /// `dirs` (one per point) with each moving part's turned as its obstacle is at time `t`.
    fn turn<'a>(&self, dirs: &'a [Vec3], t: f64) -> Cow<'a, [Vec3]> {
        self.each_part(dirs, t, |pose, a| *a = pose.dir_from_body(*a))
    }

    /// `items` with `f` applied to each moving part's at its obstacle's pose at time `t`.
    fn each_part<'a, T: Clone>(
        &self,
        items: &'a [T],
        t: f64,
        f: impl Fn(&crate::motion::Pose, &mut T),
    ) -> Cow<'a, [T]> {
        if self.parts.is_empty() {
            return Cow::Borrowed(items);
        }
        let mut out = items.to_vec();
        for (range, motion) in &self.parts {
            let pose = motion.pose(t);
            out[range.clone()].iter_mut().for_each(|x| f(&pose, x));
        }
        Cow::Owned(out)
    }
}

impl ProbePoints {
    /// The points of a scene's probes (none without probes).
    pub fn of(scene: &Scene) -> ProbePoints {
        let d = scene.spacing() as f32;
        let (lo_y, hi_y) = (scene.domain.min[1] as f32, scene.domain.max[1] as f32);
        let mut out = ProbePoints {
            points: Vec::new(),
            ranges: Vec::new(),
            areas: Vec::new(),
            motion: PointMotion::default(),
        };
        for probe in &scene.probe {
            let first = out.points.len();
            let at = v3(probe.at);
            let mut push = |at: Vec3, normal: Vec3, area: Vec3| {
                out.points.push(ProbePoint { at, normal });
                out.areas.push(area);
            };
            match probe.kind() {
                ProbeKind::Pressure => match probe.normal {
                    None => push(at, Vec3::ZERO, Vec3::ZERO),
                    Some(n) => {
                        // The disc: its centre and six points at 0.6 r in the face's plane.
                        let n = v3(n).normalize();
                        let r = probe.radius.map_or(d, |r| r as f32);
                        let (u, v) = n.any_orthonormal_pair();
                        push(at, n, Vec3::ZERO);
                        for k in 0..6 {
                            let a = k as f32 * std::f32::consts::PI / 3.0;
                            push(at + 0.6 * r * (a.cos() * u + a.sin() * v), n, Vec3::ZERO);
                        }
                    }
                },
                ProbeKind::Height => {
                    // Every d/8 upward from d/2 above the floor, to the domain's top; the floor
                    // is the top of the highest box obstacle under the line, if any (a raised
                    // tank floor).
                    let floor = scene
                        .obstacle
                        .iter()
                        .filter(|o| o.geometry.is_none())
                        .filter(|o| {
                            (o.min[0]..=o.max[0]).contains(&probe.at[0])
                                && (o.min[2]..=o.max[2]).contains(&probe.at[2])
                        })
                        .map(|o| o.max[1] as f32)
                        .fold(lo_y, f32::max);
                    let step = d / 8.0;
                    let mut y = floor + 0.5 * d;
                    push(Vec3::new(at.x, y, at.z), Vec3::ZERO, Vec3::ZERO);
                    while y < hi_y {
                        y = (y + step).min(hi_y);
                        push(Vec3::new(at.x, y, at.z), Vec3::ZERO, Vec3::ZERO);
                    }
                }
                ProbeKind::Velocity => push(at, Vec3::ZERO, Vec3::ZERO),
                ProbeKind::Force => {
                    let o = probe
                        .obstacle
                        .as_deref()
                        .and_then(|name| named(scene, name))
                        .expect("a validated force probe's obstacle");
                    match &o.geometry {
                        None => {
                            let b = o.aabb();
                            face_points(v3(b.min), v3(b.max), 0.5 * d, &mut push);
                        }
                        Some(mesh) => mesh_points(mesh, o.invert, 0.5 * d, &mut push),
                    }
                    if let Some(m) = scene.obstacle_motion(o) {
                        out.motion.parts.push((first..out.points.len(), m));
                    }
                }
            }
            out.ranges.push(first..out.points.len());
        }
        out
    }
}

fn named<'s>(scene: &'s Scene, name: &str) -> Option<&'s Obstacle> {
    scene
        .obstacle
        .iter()
        .find(|o| o.name.as_deref() == Some(name))
}

/// The box [lo, hi]'s six faces on a grid of about `cell`: each cell's centre, the face's
/// outward normal and the cell's area times that normal.
fn face_points(lo: Vec3, hi: Vec3, cell: f32, push: &mut impl FnMut(Vec3, Vec3, Vec3)) {
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let nu = ((hi[u] - lo[u]) / cell).ceil().max(1.0) as usize;
        let nv = ((hi[v] - lo[v]) / cell).ceil().max(1.0) as usize;
        let (du, dv) = ((hi[u] - lo[u]) / nu as f32, (hi[v] - lo[v]) / nv as f32);
        for (plane, sign) in [(lo[axis], -1.0f32), (hi[axis], 1.0)] {
            let mut n = Vec3::ZERO;
            n[axis] = sign;
            for a in 0..nu {
                for b in 0..nv {
                    let mut q = Vec3::ZERO;
                    q[axis] = plane;
                    q[u] = lo[u] + (a as f32 + 0.5) * du;
                    q[v] = lo[v] + (b as f32 + 0.5) * dv;
                    push(q, n, n * (du * dv));
                }
            }
        }
    }
}

/// A mesh's surface cut into triangles with edges up to about `cell`: each one's centroid,
/// the outward normal of its triangle (into the fluid: inward for an `invert`ed container)
/// and its area times that normal.
fn mesh_points(
    mesh: &crate::geometry::TriMesh,
    invert: bool,
    cell: f32,
    push: &mut impl FnMut(Vec3, Vec3, Vec3),
) {
    let sign = if invert { -1.0 } else { 1.0 };
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|k| mesh.vertices[k as usize]);
        let cross = (b - a).cross(c - a);
        if cross.length() == 0.0 {
            continue;
        }
        let n = (sign * cross.normalize()).as_vec3();
        let longest = (b - a).length().max((c - b).length()).max((a - c).length());
        let k = (longest / cell as f64).ceil().max(1.0) as usize;
        // k² triangles of the same area: k(k+1)/2 upright, k(k−1)/2 inverted.
        let area = (0.5 * cross.length() / (k * k) as f64) as f32;
        let at = |i: f64, j: f64| a + (b - a) * (i / k as f64) + (c - a) * (j / k as f64);
        for i in 0..k {
            for j in 0..k - i {
                let (fi, fj) = (i as f64, j as f64);
                let up = (at(fi, fj) + at(fi + 1.0, fj) + at(fi, fj + 1.0)) / 3.0;
                push(up.as_vec3(), n, n * area);
                if i + j + 1 < k {
                    let down = (at(fi + 1.0, fj) + at(fi, fj + 1.0) + at(fi + 1.0, fj + 1.0)) / 3.0;
                    push(down.as_vec3(), n, n * area);
                }
            }
        }
    }
}

/// The probes of a scene, ready to sample.
pub struct ProbeSet {
    probes: Vec<(Probe, ProbeKind)>,
    points: ProbePoints,
    domain_min: Vec3,
    domain_max: Vec3,
}

impl ProbeSet {
    /// The scene's probes; None when it has none.
    pub fn new(scene: &Scene, params: &Params) -> Option<ProbeSet> {
        if scene.probe.is_empty() {
            return None;
        }
        Some(ProbeSet {
            probes: scene.probe.iter().map(|p| (p.clone(), p.kind())).collect(),
            points: ProbePoints::of(scene),
            domain_min: params.domain_min.truncate(),
            domain_max: params.domain_max.truncate(),
        })
    }

    /// The points the probes read (`ProbePoints::of` of the scene).
    pub fn points(&self) -> &[ProbePoint] {
        &self.points.points
    }

    /// The CSV header: `time`, then one column per probe, vectors as NAME_x, NAME_y, NAME_z.
    pub fn header(&self) -> String {
        let names = self.columns().into_iter().map(|(name, _)| name);
        std::iter::once("time".to_string())
            .chain(names)
            .collect::<Vec<_>>()
            .join(",")
    }

    /// Every probe's value(s) for the state `s` at time `time`, in header order (after `time`).
    pub fn sample(&self, params: &Params, s: &Snapshot, time: f64) -> Vec<f64> {
        let points = self.points.motion.place(self.points(), time);
        self.values(&point_sums(&points, params, s), time)
    }

    /// Every probe's value(s) at time `time` from the sums at their points, in header order
    /// (after `time`); a moving obstacle's force and torque from its faces where they stand.
    pub fn values(&self, sums: &[PointSums], time: f64) -> Vec<f64> {
        assert_eq!(sums.len(), self.points().len(), "one sum per probe point");
        let motion = &self.points.motion;
        let (placed, turned) = (
            motion.place(&self.points.points, time),
            motion.turn(&self.points.areas, time),
        );
        let mut out = Vec::new();
        for ((probe, kind), range) in self.probes.iter().zip(&self.points.ranges) {
            let at = &sums[range.clone()];
            match kind {
                ProbeKind::Pressure => {
                    let mean = at.iter().map(PointSums::pressure).sum::<f32>() / at.len() as f32;
                    out.push(mean as f64);
                }
                ProbeKind::Height => {
                    let ys = &self.points.points[range.clone()];
                    out.push(self.height(ys, at) as f64);
                }
                ProbeKind::Velocity => out.extend(at[0].velocity().to_array().map(|c| c as f64)),
                ProbeKind::Force => {
                    let (areas, points) = (&turned[range.clone()], &placed[range.clone()]);
                    let about = probe.about.map(|c| glam::DVec3::from_array(c));
                    let (mut f, mut torque) = (glam::DVec3::ZERO, glam::DVec3::ZERO);
                    for ((s, area), point) in at.iter().zip(areas).zip(points) {
                        let df = -(*area * s.pressure()).as_dvec3();
                        f += df;
                        if let Some(c) = about {
                            torque += (point.at.as_dvec3() - c).cross(df);
                        }
                    }
                    out.extend([f.x, f.y, f.z].map(|c| c as f32 as f64));
                    if about.is_some() {
                        out.extend([torque.x, torque.y, torque.z].map(|c| c as f32 as f64));
                    }
                }
            }
        }
        out
    }

    /// The free-surface height above the floor from a gauge's points (every d/8 upward from
    /// d/2) and their fluid fractions: the top of the water standing on the floor there, where
    /// the fraction first falls below ½ (linearly interpolated). Spray or a jet above an air
    /// gap does not count; 0 when the fraction at d/2 is below ½.
    fn height(&self, points: &[ProbePoint], sums: &[PointSums]) -> f32 {
        let lo = self.domain_min.y;
        if sums[0].fraction < 0.5 {
            return 0.0;
        }
        for k in 1..sums.len() {
            let (c_prev, c) = (sums[k - 1].fraction, sums[k].fraction);
            if c < 0.5 {
                let (y, yn) = (points[k - 1].at.y, points[k].at.y);
                let f = (c_prev - 0.5) / (c_prev - c);
                return y + f * (yn - y) - lo;
            }
        }
        self.domain_max.y - lo
    }
}

impl ProbeSet {
    /// Each value column's name and kind, in header order (after `time`).
    pub fn columns(&self) -> Vec<(String, ProbeKind)> {
        let mut out = Vec::new();
        for (p, kind) in &self.probes {
            match kind {
                ProbeKind::Pressure | ProbeKind::Height => out.push((p.name.clone(), *kind)),
                ProbeKind::Velocity | ProbeKind::Force => {
                    for c in ["x", "y", "z"] {
                        out.push((format!("{}_{c}", p.name), *kind));
                    }
                    if p.about.is_some() {
                        for c in ["tx", "ty", "tz"] {
                            out.push((format!("{}_{c}", p.name), *kind));
                        }
                    }
                }
            }
        }
        out
    }
}
