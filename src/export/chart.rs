//! What every plot shares (`plots.png`, `probes.png`, `validation.png`, the sweep's
//! `speed_vs_error.png`): tick marks for logarithmic axes dense enough to read every point
//! against, and the legend drawn in a strip of its own below each chart, where it cannot
//! cover data.

use plotters::coord::Shift;
use plotters::prelude::*;

/// Height of a legend strip (pixels).
pub const LEGEND_HEIGHT: u32 = 28;

/// How a legend entry is drawn.
#[derive(Clone, Copy, Debug)]
pub enum Mark {
    /// A line of this colour and width.
    Line(RGBColor, u32),
    /// A filled dot.
    Dot(RGBColor),
}

/// Tick values for a logarithmic axis over [lo, hi]: in every decade the multiples 1–9 where
/// the range spans up to one decade, 1–6 and 8 up to two (apart enough to read), 1, 2, 3 and 5
/// up to three, 1 and 3 up to six, else the powers of ten; so a label stands near any point.
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Vec::new();
    }
    let decades = (hi / lo).log10();
    let mantissas: &[f64] = if decades <= 1.0 {
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]
    } else if decades <= 2.0 {
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0]
    } else if decades <= 3.0 {
        &[1.0, 2.0, 3.0, 5.0]
    } else if decades <= 6.0 {
        &[1.0, 3.0]
    } else {
        &[1.0]
    };
    let mut out = Vec::new();
    let mut exponent = lo.log10().floor() as i32;
    while 10f64.powi(exponent) <= hi {
        for m in mantissas {
            let v = m * 10f64.powi(exponent);
            if (lo..=hi).contains(&v) {
                out.push(v);
            }
        }
        exponent += 1;
    }
    out
}

/// A tick label for a value on a logarithmic axis: whole numbers as such, smaller values with
/// the digits they need (0.5, 0.03).
pub fn log_tick_label(v: f64) -> String {
    if v >= 1.0 {
        format!("{v:.0}")
    } else {
        let digits = (-v.log10()).ceil().max(1.0) as usize;
        format!("{v:.digits$}")
    }
}

/// Splits a panel into the chart's area and the legend strip below it.
pub fn split_legend<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
) -> (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>) {
    let height = panel.dim_in_pixel().1;
    panel.split_vertically(height.saturating_sub(LEGEND_HEIGHT))
}

/// Draws `entries` in one row, centred in `strip` (from `split_legend`).
pub fn draw_legend<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    entries: &[(String, Mark)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let font: TextStyle = ("sans-serif", 14).into_font().color(&BLACK);
    let (mark_w, gap) = (22i32, 18i32);
    let widths: Vec<i32> = entries
        .iter()
        .map(|(label, _)| {
            let (w, _) = strip.estimate_text_size(label, &font).unwrap_or((0, 0));
            mark_w + 6 + w as i32
        })
        .collect();
    let total: i32 = widths.iter().sum::<i32>() + gap * (entries.len() as i32 - 1).max(0);
    let (w, h) = strip.dim_in_pixel();
    let y = h as i32 / 2;
    let mut x = ((w as i32 - total) / 2).max(4);
    for ((label, mark), width) in entries.iter().zip(&widths) {
        match *mark {
            Mark::Line(color, width) => strip.draw(&PathElement::new(
                [(x, y), (x + mark_w, y)],
                color.stroke_width(width),
            ))?,
            Mark::Dot(color) => strip.draw(&Circle::new((x + mark_w / 2, y), 5, color.filled()))?,
        }
        strip.draw(&Text::new(
            label.clone(),
            (x + mark_w + 6, y - 7),
            font.clone(),
        ))?;
        x += width + gap;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{log_tick_label, log_ticks};

    /// The sweep's axis (3–100 wall seconds per simulated second) is labelled within every
    /// factor of 1.5, and its labels read as the numbers they are.
    #[test]
    fn log_ticks_label_every_stretch_of_the_range() {
        let ticks = log_ticks(2.5, 110.0);
        assert_eq!(
            ticks,
            [3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 80.0, 100.0],
            "1–6 and 8 in each of 1.6 decades"
        );
        for pair in ticks.windows(2) {
            assert!(pair[1] / pair[0] <= 2.0 + 1e-12, "{pair:?}");
        }
        assert_eq!(
            log_ticks(2.5, 500.0),
            [3.0, 5.0, 10.0, 20.0, 30.0, 50.0, 100.0, 200.0, 300.0, 500.0]
        );
        assert_eq!(log_ticks(3.0, 9.0), [3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
        assert_eq!(log_ticks(1e-7, 1.0).len(), 8, "one per decade over seven");
        assert!(log_ticks(0.0, 1.0).is_empty());
        let labels: Vec<String> = [0.03, 0.5, 3.0, 20.0].map(log_tick_label).into();
        assert_eq!(labels, ["0.03", "0.5", "3", "20"]);
    }
}

/// Pixel offsets (from each anchor to its label's top-left corner) for labels of `sizes`
/// (width, height) beside the points `anchors`: each takes the first of eight places around its
/// point whose box overlaps no label placed before it nor any point, else the least crowded.
pub fn place_labels(anchors: &[(i32, i32)], sizes: &[(i32, i32)]) -> Vec<(i32, i32)> {
    type Rect = (i32, i32, i32, i32);
    let overlap = |a: Rect, b: Rect| a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3;
    let points: Vec<Rect> = anchors
        .iter()
        .map(|&(x, y)| (x - 5, y - 5, x + 5, y + 5))
        .collect();
    let mut placed: Vec<Rect> = Vec::new();
    let mut out = Vec::new();
    for (&(x, y), &(w, h)) in anchors.iter().zip(sizes) {
        let candidates = [
            (7, -h - 3),
            (7, 3),
            (-w - 7, -h - 3),
            (-w - 7, 3),
            (-w / 2, -h - 8),
            (-w / 2, 8),
            (7, -h / 2),
            (-w - 7, -h / 2),
        ];
        let rect = |(dx, dy): (i32, i32)| (x + dx, y + dy, x + dx + w, y + dy + h);
        let clashes = |o: (i32, i32)| {
            placed
                .iter()
                .chain(&points)
                .filter(|&&r| overlap(rect(o), r))
                .count()
        };
        let best = candidates
            .iter()
            .copied()
            .min_by_key(|&o| clashes(o))
            .expect("candidates");
        placed.push(rect(best));
        out.push(best);
    }
    out
}

#[cfg(test)]
mod label_tests {
    use super::place_labels;

    /// Labels of points close together (the sweep's IISPH cluster) do not overlap each other.
    #[test]
    fn labels_of_crowded_points_do_not_overlap() {
        let anchors = [(100, 100), (104, 102), (108, 98), (100, 110), (300, 40)];
        let sizes = [(80, 12); 5];
        let offsets = place_labels(&anchors, &sizes);
        let rects: Vec<(i32, i32, i32, i32)> = anchors
            .iter()
            .zip(&offsets)
            .map(|(&(x, y), &(dx, dy))| (x + dx, y + dy, x + dx + 80, y + dy + 12))
            .collect();
        for i in 0..rects.len() {
            for j in 0..i {
                let (a, b) = (rects[i], rects[j]);
                assert!(
                    !(a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3),
                    "labels {i} and {j} overlap: {a:?} {b:?}"
                );
            }
        }
    }
}
