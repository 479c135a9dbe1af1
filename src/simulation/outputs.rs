//! What a run writes as it goes: frames (PLY, VTK with its series, PNG), `stats.csv` rows, and
//! at the end `plots.png` and the contact sheet; and the step statistics summed per interval.

use super::Simulation;
use crate::error::Result;
use crate::export::stats::{FrameRow, StatsWriter};
use crate::export::{bgeo, plots, ply, png, vtk, Attributes, RunFolder};
use crate::scene::{Format, Scene};
use crate::solver::{Snapshot, StepStats};

/// The VTK series file in `frames/`.
pub const SERIES: &str = "frames.vtk.series";

/// The writers of one run folder.
pub(super) struct Outputs {
    folder: RunFolder,
    attributes: Attributes,
    stats: StatsWriter,
    rows: Vec<FrameRow>,
    series: vtk::Series,
    renderer: Option<png::Renderer>,
    /// The scene's probes and `probes.csv`.
    pub(super) probes: Option<(crate::probes::ProbeSet, crate::export::probes::ProbeWriter)>,
    /// `bodies.csv`, where the scene floats bodies.
    bodies: Option<crate::export::probes::ProbeWriter>,
}

/// The columns of `bodies.csv` per body, after its name and `_`.
pub const BODY_COLUMNS: [&str; 19] = [
    "x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz", "fx", "fy", "fz",
    "tx", "ty", "tz",
];

impl Outputs {
    /// `time`: where the run (re)starts; a resumed run's `probes.csv` keeps its rows up to it.
    pub(super) fn open(
        folder: &RunFolder,
        scene: &Scene,
        params: &crate::params::Params,
        resumed: bool,
        next_frame: usize,
        time: f64,
    ) -> Result<Outputs> {
        let probes = match crate::probes::ProbeSet::new(scene, params) {
            Some(set) => {
                let path = folder.root.join("probes.csv");
                let header = set.header();
                let w = if resumed {
                    crate::export::probes::ProbeWriter::resume(&path, &header, time)?
                } else {
                    crate::export::probes::ProbeWriter::create(&path, &header)?
                };
                Some((set, w))
            }
            None => None,
        };
        let bodies = if scene.body.is_empty() {
            None
        } else {
            let path = folder.root.join("bodies.csv");
            let mut header = String::from("time");
            for (k, b) in scene.body.iter().enumerate() {
                for c in BODY_COLUMNS {
                    header += &format!(",{}_{c}", b.label(k));
                }
            }
            Some(if resumed {
                crate::export::probes::ProbeWriter::resume(&path, &header, time)?
            } else {
                crate::export::probes::ProbeWriter::create(&path, &header)?
            })
        };
        let stats_path = folder.root.join("stats.csv");
        let (stats, rows) = if resumed {
            StatsWriter::resume(&stats_path, next_frame)?
        } else {
            (StatsWriter::create(&stats_path)?, Vec::new())
        };
        let series_path = folder.root.join("frames").join(SERIES);
        let series = if resumed {
            vtk::Series::load(&series_path)
        } else {
            vtk::Series::new()
        };
        Ok(Outputs {
            folder: RunFolder {
                root: folder.root.clone(),
            },
            attributes: Attributes::of(&scene.output),
            stats,
            rows,
            series,
            renderer: scene
                .output
                .has_format(Format::Png)
                .then(|| png::Renderer::new(scene)),
            probes,
            bodies,
        })
    }

    /// `plots.png`, and the contact sheet from the PNG frames on disk.
    pub(super) fn finish(&mut self, scene: &Scene, frames: usize) -> Result<()> {
        if let Some((set, _)) = &self.probes {
            crate::export::probes::plot(
                &self.folder.root.join("probes.csv"),
                &self.folder.root.join("probes.png"),
                set,
            )?;
        }
        plots::write(
            &self.folder.root.join("plots.png"),
            &self.rows,
            scene.solver.max_density_error,
            &format!("wgsph run of '{}'", scene.name),
        )?;
        let n = scene.render.contact_sheet;
        if self.renderer.is_some() && n > 0 && frames > 0 {
            let last = frames - 1;
            // m frames evenly spread over the run, the first and the last included.
            let m = n.min(frames);
            let picks: Vec<usize> = (0..m)
                .map(|k| {
                    if m > 1 {
                        (k * last + (m - 1) / 2) / (m - 1)
                    } else {
                        last
                    }
                })
                .collect();
            let mut thumbs = Vec::new();
            let (mut w, mut h) = (0, 0);
            for k in picks {
                let (rgb, fw, fh) = png::read(&self.folder.frame_path(k, "png"))?;
                let (t, tw, th) = png::half(&rgb, fw, fh);
                (w, h) = (tw, th);
                thumbs.push(t);
            }
            let (sheet, sw, sh) = png::contact_sheet(&thumbs, w, h);
            png::write(&self.folder.root.join("contact_sheet.png"), &sheet, sw, sh)?;
        }
        Ok(())
    }
}

/// The first probe time k · probe_dt after `time` (probes sample at the first step that
/// reaches it); `time` itself with probe_dt = 0 (every step).
pub(super) fn next_probe_time(time: f64, probe_dt: f64) -> f64 {
    if probe_dt > 0.0 {
        ((time + super::TIME_TOLERANCE) / probe_dt).floor() * probe_dt + probe_dt
    } else {
        time
    }
}

impl Outputs {
    /// The probes' row at `time` from the sums at their points into `probes.csv`.
    pub(super) fn probe_row(&mut self, time: f64, sums: &[crate::probes::PointSums]) -> Result<()> {
        if let Some((set, w)) = &mut self.probes {
            let values = set.values(sums, time);
            w.row(time, &values)?;
        }
        Ok(())
    }

    pub(super) fn has_probes(&self) -> bool {
        self.probes.is_some()
    }
}

impl Simulation {
    /// Writes frame `frame` of `snap` in every format the scene asks for and its stats row.
    pub(super) fn frame(
        &self,
        out: Option<&mut Outputs>,
        frame: usize,
        snap: &Snapshot,
        interval: &Accumulator,
        errors: (f64, f64),
        escaped: u64,
    ) -> Result<()> {
        let Some(out) = out else {
            return Ok(());
        };
        let time = self.solver.time();
        let o = &self.scene.output;
        if o.has_format(Format::Ply) {
            ply::write(&out.folder.frame_path(frame, "ply"), snap, &out.attributes)?;
        }
        if o.has_format(Format::Bgeo) {
            let path = out.folder.frame_path(frame, "bgeo");
            bgeo::write(&path, snap, &out.attributes, self.params.particle_radius)?;
        }
        if o.has_format(Format::Vtk) {
            let path = out.folder.frame_path(frame, "vtk");
            vtk::write(&path, snap, time, &out.attributes)?;
            let name = path.file_name().unwrap().to_string_lossy().to_string();
            out.series
                .push(&out.folder.root.join("frames").join(SERIES), &name, time)?;
        }
        if let Some(r) = &out.renderer {
            let poses: Vec<_> = self.solver.bodies().iter().map(|b| b.pose()).collect();
            let rgb = r.render_with(snap, time, &poses);
            png::write(
                &out.folder.frame_path(frame, "png"),
                &rgb,
                r.camera.width,
                r.camera.height,
            )?;
        }
        let (ke, pe) = self.energies(snap);
        let max_speed = snap
            .velocities
            .iter()
            .map(|v| v.length())
            .fold(0.0f32, f32::max);
        let row = FrameRow {
            frame,
            time,
            steps: self.solver.steps(),
            dt: interval.dt_mean(),
            iterations: interval.iterations_mean(),
            density_error_mean: errors.0,
            density_error_max: errors.1,
            kinetic_energy: ke,
            potential_energy: pe,
            max_speed: max_speed as f64,
            escaped,
            particles: snap.positions.len(),
            emitted: interval.emitted,
            removed: interval.removed,
        };
        out.stats.write(&row)?;
        out.rows.push(row);
        if let Some(w) = &mut out.bodies {
            let mut values = Vec::new();
            for body in self.solver.bodies() {
                let (b, spin) = (&body.state, body.spin().to_array());
                for part in [
                    &b.position[..],
                    &b.orientation,
                    &b.velocity,
                    &spin,
                    &b.force,
                    &b.torque,
                ] {
                    values.extend_from_slice(part);
                }
            }
            w.row(time, &values)?;
        }
        // A mesh body's mesh at its pose, for a renderer (Blender, Houdini and ParaView read
        // OBJ): bodies/NAME_NNNNN.obj beside the frames.
        for body in self.solver.bodies() {
            if let Some(obj) = body.posed_obj() {
                let dir = out.folder.root.join("bodies");
                let path = dir.join(format!("{}_{frame:05}.obj", body.name));
                std::fs::create_dir_all(&dir)
                    .and_then(|_| std::fs::write(&path, obj))
                    .map_err(|e| crate::Error::io("cannot write", &path, e))?;
            }
        }
        Ok(())
    }
}

/// Sums of step statistics over an interval.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub(super) struct Accumulator {
    pub(super) steps: u64,
    pub(super) dt: f64,
    pub(super) iterations: u64,
    pub(super) iterations_max: u32,
    pub(super) error_sum: f64,
    pub(super) error_max: f64,
    pub(super) cap_hits: u64,
    pub(super) dt_min_clamps: u64,
    pub(super) retries: u64,
    #[serde(default)]
    pub(super) compression_sum: f64,
    #[serde(default)]
    pub(super) compression_max: f64,
    #[serde(default)]
    pub(super) wall_contacts: u64,
    #[serde(default)]
    pub(super) wall_overshoot_max: f64,
    #[serde(default)]
    pub(super) emitted: u64,
    #[serde(default)]
    pub(super) removed: u64,
}

impl Accumulator {
    pub(super) fn add(&mut self, s: &StepStats) {
        self.steps += 1;
        self.dt += s.dt;
        self.iterations += s.iterations as u64;
        self.iterations_max = self.iterations_max.max(s.iterations);
        self.error_sum += s.density_error_mean;
        self.compression_sum += s.compression_mean;
        self.compression_max = self.compression_max.max(s.compression_max);
        self.error_max = self.error_max.max(s.density_error_max);
        self.cap_hits += s.hit_iteration_cap as u64;
        self.dt_min_clamps += s.clamped_at_dt_min as u64;
        self.retries += s.retries as u64;
        self.wall_contacts += s.wall_contacts as u64;
        self.wall_overshoot_max = self.wall_overshoot_max.max(s.wall_overshoot);
        self.emitted += s.emitted as u64;
        self.removed += s.removed as u64;
    }
    pub(super) fn n(&self) -> f64 {
        self.steps.max(1) as f64
    }
    pub(super) fn dt_mean(&self) -> f64 {
        self.dt / self.n()
    }
    pub(super) fn iterations_mean(&self) -> f64 {
        self.iterations as f64 / self.n()
    }
    pub(super) fn error_mean(&self) -> f64 {
        self.error_sum / self.n()
    }
}
