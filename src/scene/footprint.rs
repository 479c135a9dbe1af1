//! What a scene will cost before it is set up: its particle counts, the memory it needs on the
//! host and the device, and a first estimate of the wall time, so that a run too large for this
//! machine is refused with figures instead of being killed hours in (`docs/method.md#footprint`).

use super::Scene;

/// Host bytes a run holds whatever its size: the program, the renderer's buffers, the output
/// writers (measured: 24 MB for the 9,000-particle dam break without frames, 80 MB with them).
const HOST_BASE: f64 = 70e6;
/// Host bytes per fluid particle on the CPU path: its arrays and neighbour lists (measured by
/// peak RSS on the dam break at 9,000 to 135,000 particles: 1,376 B; rounded up).
const HOST_PER_FLUID: f64 = 1_500.0;
/// Host bytes per wall sample (positions, volumes, the cell sort).
const HOST_PER_WALL: f64 = 32.0;
/// Device bytes per fluid particle and per wall sample on the GPU path (fitted to
/// `wgsph bench`'s device bytes of the dam break and the double dam break: 330 and 105 B).
const DEVICE_PER_FLUID: f64 = 400.0;
const DEVICE_PER_WALL: f64 = 110.0;
/// Fluid particle-steps per second and CPU thread, at the default η (the dam break: 1,149
/// steps of 9,000 particles in 12.3 s on 2 threads, first solve and frames included).
const PARTICLE_STEPS_PER_THREAD: f64 = 4.2e5;
/// What the BCC crystal (`lattice = "bcc"`, support 2.4 d, 58 neighbours against 26) costs
/// over the simple cubic lattice, measured on the dam break (`BENCHMARKS.md`): host bytes per
/// fluid particle (2,323 against 1,346 B at 72,000 particles), device bytes per particle
/// (1,423 against 1,179) and wall time (11.2–11.5 against 6.4–6.5 s).
const BCC_HOST: f64 = 1.73;
const BCC_DEVICE: f64 = 1.21;
const BCC_TIME: f64 = 1.74;
/// A run estimated longer than this (s) needs `--yes`.
pub const LONG_RUN: f64 = 3600.0;

/// What a scene will need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    pub fluid: f64,
    pub boundary: f64,
    /// Bytes on the host (the CPU path's, or the GPU path's host side).
    pub host_bytes: f64,
    /// Bytes on the device, on the GPU path.
    pub device_bytes: f64,
    /// Time steps to the scene's end: the CFL step at the speed of a fall from the fluid's
    /// height, at most `dt_max` (or the fixed Δt).
    pub steps: f64,
    /// Wall seconds on `threads` CPU threads.
    pub cpu_seconds: f64,
}

impl Footprint {
    /// The estimate for `scene` on `threads` CPU threads.
    pub fn of(scene: &Scene, threads: usize) -> Footprint {
        // The emitters' particles count as if none left: u A (end − start) / d³ each.
        let emitted: f64 = scene
            .emitter
            .iter()
            .map(|e| {
                let area = match e.size.as_slice() {
                    [w, h] => w * h,
                    [diameter] => std::f64::consts::PI * 0.25 * diameter * diameter,
                    _ => 0.0,
                };
                let duration = (e.end.unwrap_or(scene.time.end) - e.start).max(0.0);
                area * e.speed * duration / scene.spacing().powi(3)
            })
            .sum();
        let fluid = scene.estimated_fluid_particles() + emitted;
        let boundary = (scene.estimated_particles() - scene.estimated_fluid_particles()).max(0.0);
        let d = scene.spacing();
        let top = scene
            .fluid
            .iter()
            .map(|f| f.aabb().max[1])
            .chain(scene.emitter.iter().map(|e| e.center[1]))
            .fold(scene.domain.min[1], f64::max);
        let g = scene.gravity_norm();
        let speed = (2.0 * g * (top - scene.domain.min[1])).sqrt();
        let t = &scene.time;
        let dt = match t.dt {
            Some(dt) => dt,
            None if speed > 0.0 => (t.cfl * d / speed).clamp(t.dt_min, t.dt_max),
            None => t.dt_max,
        };
        let steps = (t.end / dt).ceil();
        let (host, device, time) = match scene.physics.lattice {
            crate::lattice::Lattice::Cubic => (1.0, 1.0, 1.0),
            crate::lattice::Lattice::Bcc => (BCC_HOST, BCC_DEVICE, BCC_TIME),
        };
        Footprint {
            fluid,
            boundary,
            host_bytes: HOST_BASE + host * HOST_PER_FLUID * fluid + HOST_PER_WALL * boundary,
            device_bytes: device * (DEVICE_PER_FLUID * fluid + DEVICE_PER_WALL * boundary),
            steps,
            cpu_seconds: time * fluid * steps / (PARTICLE_STEPS_PER_THREAD * threads.max(1) as f64),
        }
    }

    /// The particle radius at which the host side fits in `available` bytes (a tenth to
    /// spare): the counts go as r⁻³.
    pub fn radius_within(&self, scene: &Scene, available: f64) -> f64 {
        let r = scene.physics.particle_radius;
        let room = (0.9 * available - HOST_BASE).max(1.0);
        let need = self.host_bytes - HOST_BASE;
        r * (need / room).cbrt()
    }

    /// One line: counts, memory, time.
    pub fn describe(&self, available: Option<f64>, on_gpu: bool, threads: usize) -> String {
        let mut s = format!(
            "about {} fluid + {} wall particles; memory about {} on the host",
            count(self.fluid),
            count(self.boundary),
            bytes(self.host_bytes)
        );
        if let Some(a) = available {
            s += &format!(" ({} available)", bytes(a));
        }
        if on_gpu {
            s += &format!(", {} on the device", bytes(self.device_bytes));
        }
        s += &format!(
            "; about {} steps, {} of wall time on the CPU path's {threads} threads",
            count(self.steps),
            duration(self.cpu_seconds)
        );
        s
    }
}

/// The memory this machine has free (MemAvailable of /proc/meminfo), where it can be read.
pub fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

fn count(x: f64) -> String {
    match x {
        x if x >= 1e6 => format!("{:.1} M", x / 1e6),
        x if x >= 1e4 => format!("{:.0} k", x / 1e3),
        x => format!("{x:.0}"),
    }
}

/// Bytes as MB or GB.
pub fn bytes(b: f64) -> String {
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else {
        format!("{:.0} MB", b / 1e6)
    }
}

/// Seconds as s, min or h.
pub fn duration(s: f64) -> String {
    match s {
        s if s >= 7200.0 => format!("{:.1} h", s / 3600.0),
        s if s >= 120.0 => format!("{:.0} min", s / 60.0),
        s => format!("{s:.0} s"),
    }
}
