//! An offline renderer that needs no GPU and no display: particles as shaded spheres
//! (z-buffered splats) seen by a perspective camera, coloured by speed, pressure or density on
//! the viridis scale with a labelled colour bar; the domain walls and obstacles drawn faintly as
//! box edges. One PNG per frame and a contact sheet of a few frames.

use std::path::Path;
use std::sync::Once;

use glam::Vec3;
use plotters::prelude::*;

use super::write_atomic;
use crate::error::{Error, Result};
use crate::scene::{Aabb, ColorBy, Scene};
use crate::state::Snapshot;

static FONT: Once = Once::new();

/// Registers the embedded DejaVu Sans (assets/, with its licence) as plotters' "sans-serif".
pub fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/DejaVuSans.ttf");
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .unwrap_or_else(|_| panic!("the embedded font is a valid TrueType file"));
    });
}

/// Viridis at five stops (from matplotlib's published table).
const VIRIDIS: [[f32; 3]; 5] = [
    [68.0, 1.0, 84.0],
    [59.0, 82.0, 139.0],
    [33.0, 145.0, 140.0],
    [94.0, 201.0, 98.0],
    [253.0, 231.0, 37.0],
];

fn colormap(t: f32) -> Vec3 {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * 4.0;
    let k = (t as usize).min(3);
    let f = t - k as f32;
    let a = Vec3::from(VIRIDIS[k]);
    let b = Vec3::from(VIRIDIS[k + 1]);
    (a + (b - a) * f) / 255.0
}

/// A pinhole camera.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    pub eye: Vec3,
    right: Vec3,
    up: Vec3,
    forward: Vec3,
    /// Pixels per unit of tan(angle).
    focal: f32,
    pub width: u32,
    pub height: u32,
}

impl Camera {
    pub fn look_at(eye: Vec3, target: Vec3, fov_deg: f32, width: u32, height: u32) -> Camera {
        let forward = (target - eye).normalize();
        let world_up = if forward.y.abs() > 0.99 {
            Vec3::Z
        } else {
            Vec3::Y
        };
        let right = forward.cross(world_up).normalize();
        let up = right.cross(forward);
        let focal = 0.5 * height as f32 / (0.5 * fov_deg.to_radians()).tan();
        Camera {
            eye,
            right,
            up,
            forward,
            focal,
            width,
            height,
        }
    }

    /// Screen position (pixels) and depth of a point; None behind the camera.
    pub fn project(&self, p: Vec3) -> Option<(f32, f32, f32)> {
        let d = p - self.eye;
        let z = d.dot(self.forward);
        if z <= 1e-4 {
            return None;
        }
        let sx = 0.5 * self.width as f32 + self.focal * d.dot(self.right) / z;
        let sy = 0.5 * self.height as f32 - self.focal * d.dot(self.up) / z;
        Some((sx, sy, z))
    }
}

/// Everything needed to draw frames of one run.
pub struct Renderer {
    pub camera: Camera,
    color_by: ColorBy,
    range: [f32; 2],
    radius: f32,
    /// The domain and the box obstacles, each with its motion (drawn at its pose), then the
    /// floating bodies (drawn at the poses `render` is given).
    boxes: Vec<(Aabb, Option<crate::motion::Motion>)>,
    bodies: Vec<Aabb>,
    /// Mesh obstacles, drawn as shaded solids.
    meshes: Vec<std::sync::Arc<crate::geometry::TriMesh>>,
    label: String,
}

impl Renderer {
    pub fn new(scene: &Scene) -> Renderer {
        let r = &scene.render;
        let lo = Vec3::from_array(scene.domain.min.map(|v| v as f32));
        let hi = Vec3::from_array(scene.domain.max.map(|v| v as f32));
        let center = 0.5 * (lo + hi);
        let target = r
            .target
            .map_or(center, |t| Vec3::from_array(t.map(|v| v as f32)));
        let fov = r.fov as f32;
        let eye = match r.eye {
            Some(e) => Vec3::from_array(e.map(|v| v as f32)),
            None => {
                // From the front, a little raised and to the side, far enough that every corner
                // of the domain fits with a margin.
                let dir = Vec3::new(0.25, 0.3, 1.0).normalize();
                let probe = Camera::look_at(target + dir, target, fov, r.width, r.height);
                let tv = (0.5 * fov.to_radians()).tan() * 0.9;
                // Narrower horizontally: the colour bar takes the right edge.
                let th = 0.8 * tv * r.width as f32 / r.height as f32;
                let mut dist = 0.0f32;
                for k in 0..8 {
                    let c = Vec3::new(
                        if k & 1 == 0 { lo.x } else { hi.x },
                        if k & 2 == 0 { lo.y } else { hi.y },
                        if k & 4 == 0 { lo.z } else { hi.z },
                    ) - target;
                    let along = -c.dot(probe.forward);
                    dist = dist
                        .max(c.dot(probe.right).abs() / th - along)
                        .max(c.dot(probe.up).abs() / tv - along);
                }
                target + dir * dist.max(1e-3)
            }
        };
        let g = Vec3::from_array(scene.physics.gravity.map(|v| v as f32)).length();
        let height = scene
            .fluid
            .iter()
            .map(|b| (b.aabb().max[1] - b.aabb().min[1]) as f32)
            .fold(0.0f32, f32::max);
        let rho0 = scene.physics.rest_density as f32;
        let (default, label) = match r.color_by {
            ColorBy::Pressure => ([0.0, rho0 * g * height], "pressure (Pa)"),
            ColorBy::Density => ([0.99 * rho0, 1.01 * rho0], "density (kg/m³)"),
            ColorBy::Speed => ([0.0, (scene.speed_scale() as f32).max(1e-3)], "speed (m/s)"),
        };
        let mut boxes = vec![(scene.domain.aabb(), scene.domain.motion.clone())];
        boxes.extend(
            scene
                .obstacle
                .iter()
                .filter(|o| o.geometry.is_none())
                .map(|o| (o.aabb(), scene.obstacle_motion(o))),
        );
        let meshes = scene
            .obstacle
            .iter()
            .filter_map(|o| o.geometry.clone())
            .collect();
        let bodies = scene.body.iter().map(|b| b.as_obstacle().aabb()).collect();
        Renderer {
            camera: Camera::look_at(eye, target, fov, r.width, r.height),
            color_by: r.color_by,
            range: r.range.map_or(default, |[a, b]| [a as f32, b as f32]),
            radius: scene.physics.particle_radius as f32,
            boxes,
            bodies,
            meshes,
            label: label.into(),
        }
    }

    fn value(&self, s: &Snapshot, i: usize) -> f32 {
        match self.color_by {
            ColorBy::Pressure => s.pressures[i],
            ColorBy::Density => s.densities[i],
            ColorBy::Speed => s.velocities[i].length(),
        }
    }

    /// Renders a snapshot into an RGB8 buffer.
    pub fn render(&self, s: &Snapshot, time: f64) -> Vec<u8> {
        self.render_with(s, time, &[])
    }

    /// `render` with the floating bodies at `poses` (scene order; none drawn without).
    pub fn render_with(&self, s: &Snapshot, time: f64, poses: &[crate::motion::Pose]) -> Vec<u8> {
        let cam = &self.camera;
        let (w, h) = (cam.width as usize, cam.height as usize);
        let mut rgb = vec![0f32; w * h * 3];
        // A light vertical gradient behind everything.
        for y in 0..h {
            let c = 0.97 - 0.12 * y as f32 / h as f32;
            for x in 0..w {
                rgb[3 * (y * w + x)..3 * (y * w + x) + 3].copy_from_slice(&[c, c, c + 0.01]);
            }
        }
        let mut depth = vec![f32::INFINITY; w * h];
        let light = Vec3::new(-0.4, 0.6, 0.7).normalize();
        let half = (light + Vec3::Z).normalize();
        let span = (self.range[1] - self.range[0]).max(f32::MIN_POSITIVE);
        self.draw_meshes(&mut rgb, &mut depth, light);
        for (i, &p) in s.positions.iter().enumerate() {
            let Some((sx, sy, z)) = cam.project(p) else {
                continue;
            };
            let rad = (cam.focal * self.radius / z).max(0.7);
            let base = colormap((self.value(s, i) - self.range[0]) / span);
            let (x0, x1) = ((sx - rad).floor().max(0.0) as i64, (sx + rad).ceil() as i64);
            let (y0, y1) = ((sy - rad).floor().max(0.0) as i64, (sy + rad).ceil() as i64);
            for py in y0..=y1.min(h as i64 - 1) {
                for px in x0..=x1.min(w as i64 - 1) {
                    let dx = (px as f32 + 0.5 - sx) / rad;
                    let dy = (py as f32 + 0.5 - sy) / rad;
                    let d2 = dx * dx + dy * dy;
                    if d2 > 1.0 {
                        continue;
                    }
                    let nz = (1.0 - d2).sqrt();
                    let zd = z - nz * self.radius;
                    let k = py as usize * w + px as usize;
                    if zd >= depth[k] {
                        continue;
                    }
                    depth[k] = zd;
                    let n = Vec3::new(dx, -dy, nz);
                    let diffuse = n.dot(light).max(0.0);
                    let spec = n.dot(half).max(0.0).powi(24);
                    let c = base * (0.35 + 0.65 * diffuse) + Vec3::splat(0.25 * spec);
                    rgb[3 * k..3 * k + 3].copy_from_slice(&c.to_array());
                }
            }
        }
        self.draw_boxes(&mut rgb, &depth, time, poses);
        let mut bytes: Vec<u8> = rgb
            .iter()
            .map(|&c| (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8)
            .collect();
        self.overlay(&mut bytes, time);
        bytes
    }

    /// Mesh obstacles as light grey solids, each triangle flat-shaded and depth-buffered
    /// (drawn before the particles, which the depth test then puts in front or behind).
    fn draw_meshes(&self, rgb: &mut [f32], depth: &mut [f32], light: Vec3) {
        let cam = &self.camera;
        let (w, h) = (cam.width as usize, cam.height as usize);
        for mesh in &self.meshes {
            for t in &mesh.triangles {
                let [a, b, c] = t.map(|k| mesh.vertices[k as usize].as_vec3());
                let (Some(pa), Some(pb), Some(pc)) =
                    (cam.project(a), cam.project(b), cam.project(c))
                else {
                    continue;
                };
                let n = (b - a).cross(c - a).normalize_or_zero();
                let mut nc = Vec3::new(n.dot(cam.right), n.dot(cam.up), -n.dot(cam.forward));
                if nc.z < 0.0 {
                    nc = -nc;
                }
                let shade = Vec3::splat(0.78) * (0.4 + 0.6 * nc.dot(light).max(0.0));
                let area = (pb.0 - pa.0) * (pc.1 - pa.1) - (pc.0 - pa.0) * (pb.1 - pa.1);
                if area.abs() < 1e-9 {
                    continue;
                }
                let x0 = pa.0.min(pb.0).min(pc.0).floor().max(0.0) as usize;
                let x1 = (pa.0.max(pb.0).max(pc.0).ceil() as usize).min(w.saturating_sub(1));
                let y0 = pa.1.min(pb.1).min(pc.1).floor().max(0.0) as usize;
                let y1 = (pa.1.max(pb.1).max(pc.1).ceil() as usize).min(h.saturating_sub(1));
                for py in y0..=y1 {
                    for px in x0..=x1 {
                        let (x, y) = (px as f32 + 0.5, py as f32 + 0.5);
                        let wa = ((pb.0 - x) * (pc.1 - y) - (pc.0 - x) * (pb.1 - y)) / area;
                        let wb = ((pc.0 - x) * (pa.1 - y) - (pa.0 - x) * (pc.1 - y)) / area;
                        let wc = 1.0 - wa - wb;
                        if wa < 0.0 || wb < 0.0 || wc < 0.0 {
                            continue;
                        }
                        let z = wa * pa.2 + wb * pb.2 + wc * pc.2;
                        let k = py * w + px;
                        if z < depth[k] {
                            depth[k] = z;
                            rgb[3 * k..3 * k + 3].copy_from_slice(&shade.to_array());
                        }
                    }
                }
            }
        }
    }

    /// Box edges at `time` (a moving box at its pose), depth-tested, faint grey (behind the
    /// fluid fainter still).
    fn draw_boxes(&self, rgb: &mut [f32], depth: &[f32], time: f64, poses: &[crate::motion::Pose]) {
        let cam = &self.camera;
        let (w, h) = (cam.width as usize, cam.height as usize);
        let moved = self
            .boxes
            .iter()
            .map(|(b, m)| (b, m.as_ref().map(|m| m.pose(time))));
        let floating = self.bodies.iter().zip(poses).map(|(b, p)| (b, Some(*p)));
        for (b, pose) in moved.chain(floating) {
            let lo = Vec3::from_array(b.min.map(|v| v as f32));
            let hi = Vec3::from_array(b.max.map(|v| v as f32));
            let corner = |k: usize| {
                let c = Vec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                );
                pose.map_or(c, |p| p.place(c))
            };
            for a in 0..8usize {
                for bit in [1usize, 2, 4] {
                    if a & bit != 0 {
                        continue;
                    }
                    let (p, q) = (corner(a), corner(a | bit));
                    let (Some(sp), Some(sq)) = (cam.project(p), cam.project(q)) else {
                        continue;
                    };
                    let len = ((sq.0 - sp.0).hypot(sq.1 - sp.1)).ceil().max(1.0) as usize * 2;
                    for t in 0..=len {
                        let f = t as f32 / len as f32;
                        let Some((x, y, z)) = cam.project(p + (q - p) * f) else {
                            continue;
                        };
                        if x < 0.0 || y < 0.0 || x >= w as f32 || y >= h as f32 {
                            continue;
                        }
                        let k = y as usize * w + x as usize;
                        let alpha = if z <= depth[k] { 0.45 } else { 0.12 };
                        for c in 0..3 {
                            rgb[3 * k + c] = rgb[3 * k + c] * (1.0 - alpha) + 0.35 * alpha;
                        }
                    }
                }
            }
        }
    }

    /// Colour bar with its range, and the simulated time.
    fn overlay(&self, bytes: &mut [u8], time: f64) {
        register_font();
        let (w, h) = (self.camera.width, self.camera.height);
        let root = BitMapBackend::with_buffer(bytes, (w, h)).into_drawing_area();
        let bar_h = (h as f32 * 0.5) as i32;
        let bar_w = (w as f32 * 0.018).max(6.0) as i32;
        let x0 = w as i32 - bar_w - (w as f32 * 0.07) as i32;
        let y0 = (h as i32 - bar_h) / 2;
        for y in 0..bar_h {
            let c = colormap(1.0 - y as f32 / bar_h as f32) * 255.0;
            let color = RGBColor(c.x as u8, c.y as u8, c.z as u8);
            let _ = root.draw(&Rectangle::new(
                [(x0, y0 + y), (x0 + bar_w, y0 + y + 1)],
                color.filled(),
            ));
        }
        let size = (h as f64 * 0.032).max(9.0);
        let font = ("sans-serif", size)
            .into_font()
            .color(&RGBColor(40, 40, 40));
        let fmt = |v: f32| {
            if v.abs() >= 1e4 || (v != 0.0 && v.abs() < 1e-2) {
                format!("{v:.2e}")
            } else {
                format!("{v:.3}")
            }
        };
        let tx = x0 + bar_w + 4;
        let _ = root.draw(&Text::new(fmt(self.range[1]), (tx, y0 - 2), font.clone()));
        let _ = root.draw(&Text::new(
            fmt(self.range[0]),
            (tx, y0 + bar_h - size as i32 + 2),
            font.clone(),
        ));
        let _ = root.draw(&Text::new(
            self.label.clone(),
            (x0 - (size * 3.0) as i32, y0 - (2.2 * size) as i32),
            font.clone(),
        ));
        let _ = root.draw(&Text::new(
            format!("t = {time:.3} s"),
            ((size * 0.8) as i32, (size * 0.6) as i32),
            font,
        ));
        let _ = root.present();
    }
}

/// Encodes an RGB8 buffer as PNG.
pub fn encode(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut enc = ::png::Encoder::new(&mut out, width, height);
        enc.set_color(::png::ColorType::Rgb);
        enc.set_depth(::png::BitDepth::Eight);
        let fail = |e: ::png::EncodingError| Error::Output {
            path: "<png>".into(),
            message: format!("PNG encoding failed: {e}"),
        };
        let mut writer = enc.write_header().map_err(fail)?;
        writer.write_image_data(rgb).map_err(fail)?;
    }
    Ok(out)
}

pub fn write(path: &Path, rgb: &[u8], width: u32, height: u32) -> Result<()> {
    write_atomic(path, &encode(rgb, width, height)?)
}

/// Reads an RGB8 PNG (as written by `write`).
pub fn read(path: &Path) -> Result<(Vec<u8>, u32, u32)> {
    let fail = |m: String| Error::Output {
        path: path.to_path_buf(),
        message: m,
    };
    let file = std::fs::File::open(path).map_err(|e| Error::io("cannot open", path, e))?;
    let mut reader = ::png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .map_err(|e| fail(format!("is not a readable PNG: {e}")))?;
    let mut buf = vec![0u8; reader.output_buffer_size().unwrap_or(0)];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| fail(format!("is not a readable PNG: {e}")))?;
    if info.color_type != ::png::ColorType::Rgb || info.bit_depth != ::png::BitDepth::Eight {
        return Err(fail("is not an 8-bit RGB PNG".into()));
    }
    buf.truncate(info.buffer_size());
    Ok((buf, info.width, info.height))
}

/// Half-size copy of an RGB8 image (2 × 2 box filter).
pub fn half(rgb: &[u8], width: u32, height: u32) -> (Vec<u8>, u32, u32) {
    let (w2, h2) = ((width / 2).max(1), (height / 2).max(1));
    let mut out = vec![0u8; (w2 * h2 * 3) as usize];
    for y in 0..h2 as usize {
        for x in 0..w2 as usize {
            for c in 0..3 {
                let mut sum = 0u32;
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let sx = (2 * x + dx).min(width as usize - 1);
                    let sy = (2 * y + dy).min(height as usize - 1);
                    sum += rgb[3 * (sy * width as usize + sx) + c] as u32;
                }
                out[3 * (y * w2 as usize + x) + c] = (sum / 4) as u8;
            }
        }
    }
    (out, w2, h2)
}

/// Lays out thumbnails (all the same size) in a grid of up to three columns.
pub fn contact_sheet(thumbs: &[Vec<u8>], width: u32, height: u32) -> (Vec<u8>, u32, u32) {
    let cols = thumbs.len().clamp(1, 3) as u32;
    let rows = (thumbs.len() as u32).div_ceil(cols).max(1);
    let gap = 4u32;
    let (sw, sh) = (
        cols * width + (cols + 1) * gap,
        rows * height + (rows + 1) * gap,
    );
    let mut out = vec![255u8; (sw * sh * 3) as usize];
    for (k, t) in thumbs.iter().enumerate() {
        let (cx, cy) = (k as u32 % cols, k as u32 / cols);
        let (ox, oy) = (gap + cx * (width + gap), gap + cy * (height + gap));
        for y in 0..height {
            let src = &t[(3 * y * width) as usize..(3 * (y + 1) * width) as usize];
            let at = (3 * ((oy + y) * sw + ox)) as usize;
            out[at..at + src.len()].copy_from_slice(src);
        }
    }
    (out, sw, sh)
}
