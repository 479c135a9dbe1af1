//! `wgsph preview`: a scene's frame 0 without simulating, with its probes drawn on it (each
//! point as a cross with its name, a pressure probe's normal as a short line into the fluid,
//! a height gauge's line from floor to ceiling), so that a probe or a mesh can be placed
//! without a run.

use glam::Vec3;
use plotters::prelude::*;

use super::png::Renderer;
use crate::sampling::Sampled;
use crate::scene::{ProbeKind, Scene};
use crate::state::Snapshot;

/// The RGB8 image of `scene`'s set-up particles `sampled` with its probes, and its size.
pub fn render(scene: &Scene, sampled: &Sampled) -> (Vec<u8>, u32, u32) {
    let renderer = Renderer::new(scene);
    let n = sampled.fluid_positions.len();
    let rho0 = scene.physics.rest_density as f32;
    let snapshot = Snapshot {
        ids: (0..n as u32).collect(),
        positions: sampled.fluid_positions.clone(),
        velocities: sampled.fluid_velocities.clone(),
        densities: vec![rho0; n],
        pressures: sampled.fluid_pressures.clone(),
    };
    let mut rgb = renderer.render(&snapshot, 0.0);
    let (w, h) = (renderer.camera.width, renderer.camera.height);
    draw_probes(&mut rgb, (w, h), &renderer, scene);
    (rgb, w, h)
}

/// The probes over the image: crosses, normals and gauge lines in a dark magenta, with names.
fn draw_probes(rgb: &mut [u8], size: (u32, u32), renderer: &Renderer, scene: &Scene) {
    super::png::register_font();
    let root = BitMapBackend::with_buffer(rgb, size).into_drawing_area();
    let color = RGBColor(170, 0, 120);
    let cam = &renderer.camera;
    let at = |p: Vec3| cam.project(p).map(|(x, y, _)| (x as i32, y as i32));
    let v = |a: [f64; 3]| Vec3::from_array(a.map(|c| c as f32));
    let d = scene.spacing() as f32;
    let font = ("sans-serif", 13).into_font().color(&color);
    // Names beside their marks, placed so that none overlaps another.
    let mut names: Vec<(String, (i32, i32))> = Vec::new();
    for probe in &scene.probe {
        let Some(kind) = ProbeKind::parse(&probe.kind) else {
            continue;
        };
        let point = match kind {
            ProbeKind::Force => {
                // At the centre of the named obstacle's box.
                let Some(o) = scene
                    .obstacle
                    .iter()
                    .find(|o| o.name.as_deref() == probe.obstacle.as_deref())
                else {
                    continue;
                };
                let b = o.aabb();
                0.5 * (v(b.min) + v(b.max))
            }
            _ => v(probe.at),
        };
        if kind == ProbeKind::Height {
            let lo = Vec3::new(point.x, scene.domain.min[1] as f32, point.z);
            let hi = Vec3::new(point.x, scene.domain.max[1] as f32, point.z);
            if let (Some(a), Some(b)) = (at(lo), at(hi)) {
                let _ = root.draw(&PathElement::new(vec![a, b], color.stroke_width(2)));
                names.push((probe.name.clone(), b));
            }
            continue;
        }
        let Some((x, y)) = at(point) else {
            continue;
        };
        let arm = 6;
        let _ = root.draw(&PathElement::new(
            vec![(x - arm, y - arm), (x + arm, y + arm)],
            color.stroke_width(2),
        ));
        let _ = root.draw(&PathElement::new(
            vec![(x - arm, y + arm), (x + arm, y - arm)],
            color.stroke_width(2),
        ));
        if let (ProbeKind::Pressure, Some(normal)) = (kind, probe.normal) {
            let tip = point + 5.0 * d * v(normal).normalize_or_zero();
            if let Some(t) = at(tip) {
                let _ = root.draw(&PathElement::new(vec![(x, y), t], color.stroke_width(2)));
                let _ = root.draw(&Circle::new(t, 3, color.filled()));
            }
        }
        names.push((probe.name.clone(), (x, y)));
    }
    // Emitters: each layer site as a dot, the normal as a line from the centre.
    let flows = crate::flows::Flows::of(scene);
    for (k, nozzle) in flows.nozzles.iter().enumerate() {
        for &site in &nozzle.sites {
            if let Some(p) = at(site) {
                let _ = root.draw(&Circle::new(p, 1, color.filled()));
            }
        }
        if let (Some(a), Some(b)) = (
            at(nozzle.center),
            at(nozzle.center + 5.0 * d * nozzle.normal),
        ) {
            let _ = root.draw(&PathElement::new(vec![a, b], color.stroke_width(2)));
            let name = scene.emitter[k]
                .name
                .clone()
                .unwrap_or_else(|| format!("emitter[{k}]"));
            names.push((name, a));
        }
    }
    let anchors: Vec<(i32, i32)> = names.iter().map(|(_, a)| *a).collect();
    let sizes: Vec<(i32, i32)> = names
        .iter()
        .map(|(n, _)| (7 * n.chars().count() as i32, 13))
        .collect();
    let offsets = super::chart::place_labels(&anchors, &sizes);
    for ((name, (x, y)), (dx, dy)) in names.into_iter().zip(offsets) {
        let _ = root.draw(&Text::new(name, (x + dx, y + dy), font.clone()));
    }
    let _ = root.present();
}
