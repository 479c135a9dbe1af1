//! `plots.png`: the health of a run at a glance, from its `stats.csv` rows: density error (mean
//! and largest particle, log scale, with the target η), iterations per step, Δt, and kinetic,
//! potential and total energy, each against simulated time.

use std::path::Path;

use plotters::prelude::*;

use super::chart::{draw_legend, log_ticks, split_legend, Mark};
use super::stats::FrameRow;
use crate::error::{Error, Result};

const W: u32 = 1200;
const H: u32 = 800;

/// Draws the four panels and writes them atomically.
pub fn write(path: &Path, rows: &[FrameRow], eta: f64, title: &str) -> Result<()> {
    super::png::register_font();
    let mut rgb = vec![255u8; (W * H * 3) as usize];
    draw(&mut rgb, rows, eta, title).map_err(|e| Error::Output {
        path: path.to_path_buf(),
        message: format!("could not draw the plots: {e}"),
    })?;
    super::png::write(path, &rgb, W, H)
}

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

fn draw(rgb: &mut [u8], rows: &[FrameRow], eta: f64, title: &str) -> DrawResult {
    let root = BitMapBackend::with_buffer(rgb, (W, H)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 24))?;
    let panels = root.split_evenly((2, 2));
    // Skip frame 0 for step quantities (no steps yet).
    let steps: Vec<&FrameRow> = rows.iter().filter(|r| r.frame > 0).collect();
    let t_end = rows.last().map_or(1.0, |r| r.time).max(1e-9);

    // Density error, log scale.
    {
        let pos = |v: f64| v.max(1e-7);
        let hi = steps
            .iter()
            .map(|r| pos(r.density_error_max))
            .fold(eta.max(1e-6), f64::max)
            * 2.0;
        let (panel, strip) = split_legend(&panels[0]);
        let grey = RGBColor(150, 150, 150);
        let legend = [
            ("target η".to_string(), Mark::Line(grey, 3)),
            ("mean".to_string(), Mark::Line(BLUE, 1)),
            ("largest particle".to_string(), Mark::Line(RED, 1)),
        ];
        draw_legend(&strip, &legend)?;
        let mut chart = ChartBuilder::on(&panel)
            .caption("density error (fraction of ρ0)", ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(
                0.0..t_end,
                (1e-7..hi).log_scale().with_key_points(log_ticks(1e-7, hi)),
            )?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()?;
        chart.draw_series(LineSeries::new(
            [(0.0, eta), (t_end, eta)],
            grey.stroke_width(3),
        ))?;
        chart.draw_series(LineSeries::new(
            steps.iter().map(|r| (r.time, pos(r.density_error_mean))),
            &BLUE,
        ))?;
        chart.draw_series(LineSeries::new(
            steps.iter().map(|r| (r.time, pos(r.density_error_max))),
            &RED,
        ))?;
    }
    // Iterations.
    {
        let hi = steps.iter().map(|r| r.iterations).fold(1.0, f64::max) * 1.1;
        let mut chart = ChartBuilder::on(&panels[1])
            .caption("Jacobi iterations per step", ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, 0.0..hi)?;
        chart.configure_mesh().x_desc("t (s)").draw()?;
        chart.draw_series(LineSeries::new(
            steps.iter().map(|r| (r.time, r.iterations)),
            &BLUE,
        ))?;
    }
    // Δt.
    {
        let hi = steps.iter().map(|r| 1e3 * r.dt).fold(1e-3, f64::max) * 1.1;
        let mut chart = ChartBuilder::on(&panels[2])
            .caption("time step Δt (ms)", ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, 0.0..hi)?;
        chart.configure_mesh().x_desc("t (s)").draw()?;
        chart.draw_series(LineSeries::new(
            steps.iter().map(|r| (r.time, 1e3 * r.dt)),
            &BLUE,
        ))?;
    }
    // Energies, relative to the initial total.
    {
        let e0 = rows
            .first()
            .map_or(0.0, |r| r.kinetic_energy + r.potential_energy);
        let series = |f: &dyn Fn(&FrameRow) -> f64| -> Vec<(f64, f64)> {
            rows.iter().map(|r| (r.time, f(r))).collect()
        };
        let ke = series(&|r| r.kinetic_energy);
        let pe = series(&|r| r.potential_energy - e0);
        let total = series(&|r| r.kinetic_energy + r.potential_energy - e0);
        let all = ke.iter().chain(&pe).chain(&total).map(|p| p.1);
        let (lo, hi) = all.fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        let pad = 0.05 * (hi - lo).max(1e-9);
        let (panel, strip) = split_legend(&panels[3]);
        let series = [
            (ke, RED, "kinetic"),
            (pe, BLUE, "potential"),
            (total, BLACK, "total"),
        ];
        let legend: Vec<(String, Mark)> = series
            .iter()
            .map(|(_, color, name)| (name.to_string(), Mark::Line(*color, 1)))
            .collect();
        draw_legend(&strip, &legend)?;
        let mut chart = ChartBuilder::on(&panel)
            .caption(
                "energy (J, potential and total relative to the start)",
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
        chart.configure_mesh().x_desc("t (s)").draw()?;
        for (data, color, _) in series {
            chart.draw_series(LineSeries::new(data, &color))?;
        }
    }
    root.present()?;
    Ok(())
}
