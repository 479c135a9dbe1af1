//! `probes.csv` and `probes.png`: what a run writes of its probes (`crate::probes` reads them
//! from the fluid).

use std::io::Write;
use std::path::{Path, PathBuf};

use super::chart::{draw_legend, split_legend, Mark};
use crate::probes::ProbeSet;
use crate::scene::ProbeKind;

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
    super::png::register_font();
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
            let rgb = |k: usize| {
                let (r, g, b) = Palette99::pick(k).rgb();
                RGBColor(r, g, b)
            };
            let (panel, strip) = split_legend(panel);
            let legend: Vec<(String, Mark)> = cols
                .iter()
                .enumerate()
                .map(|(k, &c)| (columns[c].0.clone(), Mark::Line(rgb(k), 2)))
                .collect();
            draw_legend(&strip, &legend)?;
            let vals = rows
                .iter()
                .flat_map(|r| cols.iter().filter_map(|&c| r.get(c + 1)));
            let (lo, hi) = vals.fold((0.0f64, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
            let pad = 0.05 * (hi - lo).max(1e-9);
            let caption = match kind {
                ProbeKind::Pressure => "pressure (Pa)",
                ProbeKind::Height => "height (m)",
                ProbeKind::Velocity => "velocity (m/s)",
                ProbeKind::Force if cols.iter().any(|&c| columns[c].0.ends_with("_tx")) => {
                    "force (N), torque (N m)"
                }
                ProbeKind::Force => "force (N)",
            };
            let mut chart = ChartBuilder::on(&panel)
                .caption(caption, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
            chart.configure_mesh().x_desc("t (s)").draw()?;
            for (k, &c) in cols.iter().enumerate() {
                chart.draw_series(LineSeries::new(
                    rows.iter().filter_map(|r| Some((r[0], *r.get(c + 1)?))),
                    rgb(k).stroke_width(2),
                ))?;
            }
        }
        root.present()?;
        Ok(())
    };
    draw(&mut rgb).map_err(|e| crate::error::Error::Output {
        path: png_path.to_path_buf(),
        message: format!("could not draw the probes: {e}"),
    })?;
    super::png::write(png_path, &rgb, w, h)
}
