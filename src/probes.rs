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
//!   c(y) = Σ_f (m / ρ_f) W(q − x_f) is sampled every d/8 upward from d/2 above the floor; the
//!   height is where c first falls below ½, linearly interpolated: the top of the water
//!   standing on the floor, not spray or a jet above an air gap. 0 when dry.
//! - **velocity** at a point: Σ_f (m/ρ_f) v_f W / Σ_f (m/ρ_f) W (Shepard); 0 when dry.
//! - **force** on a named obstacle: the pressure (as above, with the face's outward normal)
//!   integrated over its six faces on a grid of d/2, each point's p dA pushing into the
//!   obstacle. Faces flush with a wall are dry and add nothing.
//!
//! Both paths evaluate the same code on the state in id order (`Snapshot`), so probes agree
//! between them as their states do.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::kernel::Kernel;
use crate::params::Params;
use crate::scene::{Obstacle, Probe, ProbeKind, Scene};
use crate::solver::Snapshot;

/// The probes of a scene, ready to sample.
pub struct ProbeSet {
    probes: Vec<(Probe, ProbeKind)>,
    /// The obstacle each force probe sums over (lower, upper corner).
    boxes: Vec<Option<(Vec3, Vec3)>>,
    kernel: Kernel,
    mass: f32,
    gravity: Vec3,
    spacing: f32,
    domain_min: Vec3,
    domain_max: Vec3,
}

fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

/// The fluid particles binned by cells of the kernel's support, for the probes' sums.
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

impl ProbeSet {
    /// The scene's probes; None when it has none.
    pub fn new(scene: &Scene, params: &Params) -> Option<ProbeSet> {
        if scene.probe.is_empty() {
            return None;
        }
        let named = |name: &str| -> Option<&Obstacle> {
            scene
                .obstacle
                .iter()
                .find(|o| o.name.as_deref() == Some(name))
        };
        let boxes = scene
            .probe
            .iter()
            .map(|p| {
                p.obstacle
                    .as_deref()
                    .and_then(named)
                    .map(|o| (v3(o.min), v3(o.max)))
            })
            .collect();
        Some(ProbeSet {
            probes: scene.probe.iter().map(|p| (p.clone(), p.kind())).collect(),
            boxes,
            kernel: params.kernel(),
            mass: params.particle_mass,
            gravity: params.gravity(),
            spacing: params.spacing(),
            domain_min: params.domain_min.truncate(),
            domain_max: params.domain_max.truncate(),
        })
    }

    /// The CSV header: `time`, then one column per probe, vectors as NAME_x, NAME_y, NAME_z.
    pub fn header(&self) -> String {
        let names = self.columns().into_iter().map(|(name, _)| name);
        std::iter::once("time".to_string())
            .chain(names)
            .collect::<Vec<_>>()
            .join(",")
    }

    /// Every probe's value(s) for the state `s`, in header order (after `time`).
    pub fn sample(&self, s: &Snapshot) -> Vec<f64> {
        let bins = Bins::new(&s.positions, self.kernel.h);
        let mut out = Vec::new();
        for (k, (p, kind)) in self.probes.iter().enumerate() {
            match kind {
                ProbeKind::Pressure => {
                    let r = p.radius.map_or(self.spacing, |r| r as f32);
                    let n = p.normal.map(|n| v3(n).normalize());
                    out.push(self.sensor_pressure(s, &bins, v3(p.at), n, r) as f64);
                }
                ProbeKind::Height => out.push(self.height(s, &bins, v3(p.at)) as f64),
                ProbeKind::Velocity => {
                    let v = self.velocity(s, &bins, v3(p.at));
                    out.extend(v.to_array().map(|c| c as f64));
                }
                ProbeKind::Force => {
                    let (lo, hi) = self.boxes[k].expect("a validated force probe's obstacle");
                    out.extend(self.force(s, &bins, lo, hi).map(|c| c as f64));
                }
            }
        }
        out
    }

    /// The extrapolated pressure at q from the fluid on the `normal` side (all fluid without
    /// one); 0 when no fluid is within the support.
    fn pressure_at(&self, s: &Snapshot, bins: &Bins, q: Vec3, normal: Option<Vec3>) -> f32 {
        let (mut num, mut den) = (0.0f64, 0.0f64);
        bins.around(q, |j| {
            let xj = s.positions[j];
            if normal.is_some_and(|n| n.dot(xj - q) < 0.0) {
                return;
            }
            let w = self.kernel.w((q - xj).length());
            if w > 0.0 {
                let pj = s.pressures[j] + s.densities[j] * self.gravity.dot(q - xj);
                num += (w * pj) as f64;
                den += w as f64;
            }
        });
        if den > 0.0 {
            (num / den).max(0.0) as f32
        } else {
            0.0
        }
    }

    /// A pressure sensor: the mean over its disc (centre and six points at 0.6 r in the face's
    /// plane) with a normal, the point value without one.
    fn sensor_pressure(
        &self,
        s: &Snapshot,
        bins: &Bins,
        at: Vec3,
        normal: Option<Vec3>,
        radius: f32,
    ) -> f32 {
        let Some(n) = normal else {
            return self.pressure_at(s, bins, at, None);
        };
        let (u, v) = n.any_orthonormal_pair();
        let mut sum = self.pressure_at(s, bins, at, Some(n));
        for k in 0..6 {
            let a = k as f32 * std::f32::consts::PI / 3.0;
            let q = at + 0.6 * radius * (a.cos() * u + a.sin() * v);
            sum += self.pressure_at(s, bins, q, Some(n));
        }
        sum / 7.0
    }

    /// The fluid fraction Σ (m/ρ) W at q.
    fn fraction(&self, s: &Snapshot, bins: &Bins, q: Vec3) -> f32 {
        let mut c = 0.0f32;
        bins.around(q, |j| {
            let w = self.kernel.w((q - s.positions[j]).length());
            if w > 0.0 {
                c += self.mass / s.densities[j] * w;
            }
        });
        c
    }

    /// The free-surface height above the floor on the vertical line through `at` (m): the
    /// top of the water standing on the floor there, where the fluid fraction, sampled upward
    /// every d/8 from d/2 above the floor, first falls below ½ (linearly interpolated). Spray
    /// or a jet above an air gap does not count; 0 when the fraction at d/2 is below ½.
    fn height(&self, s: &Snapshot, bins: &Bins, at: Vec3) -> f32 {
        let step = self.spacing / 8.0;
        let (lo, hi) = (self.domain_min.y, self.domain_max.y);
        let mut y = lo + 0.5 * self.spacing;
        let mut c_prev = self.fraction(s, bins, Vec3::new(at.x, y, at.z));
        if c_prev < 0.5 {
            return 0.0;
        }
        while y < hi {
            let yn = (y + step).min(hi);
            let c = self.fraction(s, bins, Vec3::new(at.x, yn, at.z));
            if c < 0.5 {
                // Linear between the sample below (c_prev ≥ ½) and this one.
                let f = (c_prev - 0.5) / (c_prev - c);
                return y + f * (yn - y) - lo;
            }
            (y, c_prev) = (yn, c);
        }
        hi - lo
    }

    /// The Shepard-interpolated velocity at q; 0 when dry.
    fn velocity(&self, s: &Snapshot, bins: &Bins, q: Vec3) -> Vec3 {
        let (mut num, mut den) = (Vec3::ZERO, 0.0f32);
        bins.around(q, |j| {
            let w = self.kernel.w((q - s.positions[j]).length());
            if w > 0.0 {
                let vw = self.mass / s.densities[j] * w;
                num += vw * s.velocities[j];
                den += vw;
            }
        });
        if den > 0.0 {
            num / den
        } else {
            Vec3::ZERO
        }
    }

    /// The pressure force on the box [lo, hi]: each face's pressure (fluid outside it) on a
    /// grid of d/2, p dA pushing into the box.
    fn force(&self, s: &Snapshot, bins: &Bins, lo: Vec3, hi: Vec3) -> [f32; 3] {
        let mut f = glam::DVec3::ZERO;
        let cell = 0.5 * self.spacing;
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
                        let p = self.pressure_at(s, bins, q, Some(n));
                        f -= (n * (p * du * dv)).as_dvec3();
                    }
                }
            }
        }
        [f.x as f32, f.y as f32, f.z as f32]
    }
}

/// `probes.csv`: the header, then a row per sample (`time` as the shortest text that reads
/// back as the same f64, values as the same for their f32), flushed as it goes.
pub struct ProbeWriter {
    path: PathBuf,
    file: std::io::BufWriter<std::fs::File>,
}

fn io_error(path: &Path, e: std::io::Error) -> crate::error::Error {
    crate::error::Error::Output {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

impl ProbeWriter {
    /// A new `probes.csv` with `header`.
    pub fn create(path: &Path, header: &str) -> crate::error::Result<ProbeWriter> {
        let file = std::fs::File::create(path).map_err(|e| io_error(path, e))?;
        let mut w = ProbeWriter {
            path: path.to_path_buf(),
            file: std::io::BufWriter::new(file),
        };
        writeln!(w.file, "{header}").map_err(|e| io_error(path, e))?;
        Ok(w)
    }

    /// Reopens a resumed run's `probes.csv`, keeping the header and the rows up to `time` (the
    /// checkpoint's), so that the run continues it as if made in one go.
    pub fn resume(path: &Path, header: &str, time: f64) -> crate::error::Result<ProbeWriter> {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        let mut kept = vec![header.to_string()];
        for line in text.lines().skip(1) {
            let t: Option<f64> = line.split(',').next().and_then(|t| t.parse().ok());
            if t.is_some_and(|t| t <= time + 1e-9) {
                kept.push(line.to_string());
            }
        }
        let mut w = ProbeWriter::create(path, header)?;
        for line in &kept[1..] {
            writeln!(w.file, "{line}").map_err(|e| io_error(path, e))?;
        }
        Ok(w)
    }

    /// One row.
    pub fn row(&mut self, time: f64, values: &[f64]) -> crate::error::Result<()> {
        let mut line = format!("{time}");
        for v in values {
            line.push_str(&format!(",{}", *v as f32));
        }
        writeln!(self.file, "{line}").map_err(|e| io_error(&self.path, e))?;
        self.file.flush().map_err(|e| io_error(&self.path, e))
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
                }
            }
        }
        out
    }
}

/// `probes.png`: one panel per kind of probe in `probes.csv` at `csv`, each column a line
/// against time.
pub fn plot(csv: &Path, png_path: &Path, set: &ProbeSet) -> crate::error::Result<()> {
    use plotters::prelude::*;
    let text = std::fs::read_to_string(csv).map_err(|e| io_error(csv, e))?;
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').filter_map(|v| v.parse().ok()).collect())
        .collect();
    let columns = set.columns();
    let kinds: Vec<ProbeKind> = [
        ProbeKind::Pressure,
        ProbeKind::Height,
        ProbeKind::Velocity,
        ProbeKind::Force,
    ]
    .into_iter()
    .filter(|k| columns.iter().any(|c| c.1 == *k))
    .collect();
    let (w, h) = (1200u32, 400 * kinds.len().div_ceil(2) as u32);
    crate::export::png::register_font();
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    let draw = |rgb: &mut [u8]| -> std::result::Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::with_buffer(rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((kinds.len().div_ceil(2), kinds.len().min(2)));
        let t_end = rows
            .last()
            .and_then(|r| r.first().copied())
            .unwrap_or(1.0)
            .max(1e-9);
        for (panel, kind) in panels.iter().zip(&kinds) {
            let cols: Vec<usize> = (0..columns.len())
                .filter(|&c| columns[c].1 == *kind)
                .collect();
            let vals = rows
                .iter()
                .flat_map(|r| cols.iter().filter_map(|&c| r.get(c + 1)));
            let (lo, hi) = vals.fold((0.0f64, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
            let pad = 0.05 * (hi - lo).max(1e-9);
            let caption = match kind {
                ProbeKind::Pressure => "pressure (Pa)",
                ProbeKind::Height => "height (m)",
                ProbeKind::Velocity => "velocity (m/s)",
                ProbeKind::Force => "force (N)",
            };
            let mut chart = ChartBuilder::on(panel)
                .caption(caption, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
            chart.configure_mesh().x_desc("t (s)").draw()?;
            for (k, &c) in cols.iter().enumerate() {
                let color = Palette99::pick(k).to_rgba();
                chart
                    .draw_series(LineSeries::new(
                        rows.iter().filter_map(|r| Some((r[0], *r.get(c + 1)?))),
                        color,
                    ))?
                    .label(columns[c].0.clone())
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
        }
        root.present()?;
        Ok(())
    };
    draw(&mut rgb).map_err(|e| crate::error::Error::Output {
        path: png_path.to_path_buf(),
        message: format!("could not draw the probes: {e}"),
    })?;
    crate::export::png::write(png_path, &rgb, w, h)
}
