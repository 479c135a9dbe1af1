//! The sweep's plot: error against cost, both on log axes, one series per solver.

use std::path::Path;

use plotters::prelude::*;

use super::SweepRow;
use crate::error::{Error, Result};
use crate::export::chart::{
    draw_legend, log_tick_label, log_ticks, place_labels, split_legend, Mark,
};

/// `speed_vs_error.png`: error (log) against cost (log), one series per solver, the Pareto
/// front joined; left the largest particle compression over the run, right the mean.
pub fn plot(path: &Path, rows: &[SweepRow], title: &str) -> Result<()> {
    crate::export::png::register_font();
    let (w, h) = (1400u32, 650u32);
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    draw(&mut rgb, (w, h), rows, title).map_err(|e| Error::Output {
        path: path.to_path_buf(),
        message: format!("could not draw the sweep plot: {e}"),
    })?;
    crate::export::png::write(path, &rgb, w, h)
}

fn draw(
    rgb: &mut [u8],
    size: (u32, u32),
    rows: &[SweepRow],
    title: &str,
) -> std::result::Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::with_buffer(rgb, size).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let panels = root.split_evenly((1, 2));
    let cost = |r: &SweepRow| r.wall_per_sim_second.max(1e-3);
    type Measure = (&'static str, fn(&SweepRow) -> f64);
    let measures: [Measure; 2] = [
        ("largest particle compression over the run", |r| {
            r.density_error_max.max(1e-6)
        }),
        ("mean compression, averaged over steps", |r| {
            r.density_error_mean.max(1e-6)
        }),
    ];
    let legend = [
        (
            "Pareto front".to_string(),
            Mark::Line(RGBColor(120, 120, 120), 2),
        ),
        ("IISPH (η, CFL λ)".to_string(), Mark::Dot(BLUE)),
        ("WCSPH (c, CFL λ)".to_string(), Mark::Dot(RED)),
    ];
    for (panel, (name, err)) in panels.iter().zip(measures) {
        let (panel, strip) = split_legend(panel);
        draw_legend(&strip, &legend)?;
        let (c0, c1) = rows.iter().fold((f64::MAX, 0.0f64), |(a, b), r| {
            (a.min(cost(r)), b.max(cost(r)))
        });
        let (e0, e1) = rows.iter().fold((f64::MAX, 0.0f64), |(a, b), r| {
            (a.min(err(r)), b.max(err(r)))
        });
        let (x0, x1, y0, y1) = (c0 / 1.5, c1 * 1.5, e0 / 1.5, e1 * 1.5);
        let mut chart = ChartBuilder::on(&panel)
            .caption(name, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(
                (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
                (y0..y1).log_scale().with_key_points(log_ticks(y0, y1)),
            )?;
        chart
            .configure_mesh()
            .x_desc("wall seconds per simulated second (log)")
            .y_desc("fraction of ρ0 (log)")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .x_label_formatter(&|v| log_tick_label(*v))
            .draw()?;
        // The Pareto front of this panel's measure.
        let on_front = |i: usize| {
            !rows.iter().enumerate().any(|(j, o)| {
                j != i
                    && cost(o) <= cost(&rows[i])
                    && err(o) <= err(&rows[i])
                    && (cost(o) < cost(&rows[i]) || err(o) < err(&rows[i]))
            })
        };
        let mut front: Vec<(f64, f64)> = (0..rows.len())
            .filter(|&i| on_front(i))
            .map(|i| (cost(&rows[i]), err(&rows[i])))
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart.draw_series(LineSeries::new(
            front.clone(),
            RGBColor(120, 120, 120).stroke_width(2),
        ))?;
        chart.draw_series(
            front
                .iter()
                .map(|&p| Circle::new(p, 9, BLACK.stroke_width(1))),
        )?;
        let shown: Vec<&SweepRow> = rows.iter().filter(|r| r.same_as.is_none()).collect();
        for (solver, color) in [("iisph", BLUE), ("wcsph", RED)] {
            let pts: Vec<(f64, f64)> = shown
                .iter()
                .filter(|r| r.solver == solver)
                .map(|r| (cost(r), err(r)))
                .collect();
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 5, color.filled())))?;
        }
        // Labels beside their points, each where it overlaps no label placed before it.
        let texts: Vec<String> = shown
            .iter()
            .map(|r| format!("{} λ{}", r.setting, r.cfl))
            .collect();
        let anchors: Vec<(i32, i32)> = shown
            .iter()
            .map(|r| chart.backend_coord(&(cost(r), err(r))))
            .collect();
        let sizes: Vec<(i32, i32)> = texts
            .iter()
            .map(|t| (6 * t.chars().count() as i32, 12))
            .collect();
        let offsets = place_labels(&anchors, &sizes);
        for ((r, text), offset) in shown.iter().zip(&texts).zip(offsets) {
            let color = if r.solver == "iisph" { BLUE } else { RED };
            chart.draw_series(std::iter::once(
                EmptyElement::at((cost(r), err(r)))
                    + Text::new(
                        text.clone(),
                        offset,
                        ("sans-serif", 11).into_font().color(&color),
                    ),
            ))?;
        }
    }
    root.present()?;
    Ok(())
}
