//! What comes back from the device: the `info` block (its slots: `info.rs`), the
//! timestamp profiler, the mapped readbacks of frames and stage data.

use glam::Vec3;

use super::context::GpuContext;
use super::data::{VEC2, VEC4, WORD};
use super::iisph::GpuIisph;
use crate::error::{Error, Result};
use crate::state::StageData;

pub(super) use super::info::*;

/// What the host last read from `info`.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Info {
    pub(super) words: [u32; INFO_WORDS],
}

impl Info {
    pub(super) fn f(&self, slot: usize) -> f32 {
        f32::from_bits(self.words[slot])
    }
}

/// Passes timestamped per submission at most.
pub(super) const PROFILED_PASSES: usize = 32;

/// Timestamp queries around every compute pass, summed per stage.
pub(super) struct Profiler {
    pub(super) set: wgpu::QuerySet,
    pub(super) resolve: wgpu::Buffer,
    pub(super) readback: wgpu::Buffer,
    /// Stage of each pass recorded in the submission being built.
    pub(super) labels: std::cell::RefCell<Vec<&'static str>>,
    /// Device seconds per stage so far.
    pub(super) totals: std::cell::RefCell<Vec<(&'static str, f64)>>,
    pub(super) period_ns: f64,
}

impl GpuIisph {
    /// Zeroes every `info` slot (the non-finite marker to !0) at the start of the next
    /// submission.
    pub(super) fn reset_info(&self) {
        let mut words = [0u32; INFO_WORDS];
        words[INFO_BAD] = u32::MAX;
        self.ctx
            .queue
            .write_buffer(&self.bufs.info, 0, bytemuck::cast_slice(&words));
    }

    /// Resets the solve's `info` slots (3–9, 12–13) at the start of the next submission,
    /// keeping the state's maxima and compression from the last commit.
    pub(super) fn reset_solve_info(&self) {
        let mut words = [0u32; 7];
        words[INFO_BAD - INFO_NEW_SPEED] = u32::MAX;
        self.ctx.queue.write_buffer(
            &self.bufs.info,
            (INFO_NEW_SPEED * 4) as u64,
            bytemuck::cast_slice(&words),
        );
        self.ctx.queue.write_buffer(
            &self.bufs.info,
            (INFO_CONTACTS * 4) as u64,
            bytemuck::cast_slice(&[0u32; 2]),
        );
    }

    /// Begins a compute pass; with profiling on, its start and end are timestamped and its
    /// time is added to `stage`.
    pub(super) fn begin_pass<'e>(
        &self,
        enc: &'e mut wgpu::CommandEncoder,
        label: &'static str,
        stage: &'static str,
    ) -> wgpu::ComputePass<'e> {
        let writes = self.profiler.as_ref().and_then(|p| {
            let mut labels = p.labels.borrow_mut();
            if labels.len() >= PROFILED_PASSES {
                return None;
            }
            let k = labels.len() as u32;
            labels.push(stage);
            Some(wgpu::ComputePassTimestampWrites {
                query_set: &p.set,
                beginning_of_pass_write_index: Some(2 * k),
                end_of_pass_write_index: Some(2 * k + 1),
            })
        });
        enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(label),
            timestamp_writes: writes,
        })
    }

    /// Timestamps every compute pass from now on (when the adapter has timestamp queries),
    /// for `stage_seconds`. Costs one more readback per submission.
    pub fn enable_profiling(&mut self) -> bool {
        if !self.ctx.timestamps || self.profiler.is_some() {
            return self.profiler.is_some();
        }
        let device = &self.ctx.device;
        let bytes = 16 * PROFILED_PASSES as u64;
        self.profiler = Some(Profiler {
            set: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("wgsph.timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 2 * PROFILED_PASSES as u32,
            }),
            resolve: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("wgsph.timestamps.resolve"),
                size: bytes,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            }),
            readback: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("wgsph.timestamps.readback"),
                size: bytes,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            labels: std::cell::RefCell::new(Vec::new()),
            totals: std::cell::RefCell::new(Vec::new()),
            period_ns: self.ctx.queue.get_timestamp_period() as f64,
        });
        true
    }

    pub(super) fn submit_and_read_info(&self, enc: wgpu::CommandEncoder) -> Result<Info> {
        Ok(self.submit_and_read_info_with(enc, None)?.0)
    }

    /// Submits `enc` and reads `info` back, with the first `bytes` of `extra` (a MAP_READ
    /// buffer the submission has filled) in the same wait.
    pub(super) fn submit_and_read_info_with(
        &self,
        mut enc: wgpu::CommandEncoder,
        extra: Option<(&wgpu::Buffer, u64)>,
    ) -> Result<(Info, Option<Vec<u32>>)> {
        let bytes = WORD * INFO_WORDS as u64;
        enc.copy_buffer_to_buffer(&self.bufs.info, 0, &self.bufs.info_readback, 0, bytes);
        let timed = self
            .profiler
            .as_ref()
            .map_or(0, |p| p.labels.borrow().len());
        if let (Some(p), true) = (&self.profiler, timed > 0) {
            let n = 2 * timed as u32;
            enc.resolve_query_set(&p.set, 0..n, &p.resolve, 0);
            enc.copy_buffer_to_buffer(&p.resolve, 0, &p.readback, 0, 8 * n as u64);
        }
        self.ctx.queue.submit([enc.finish()]);
        if let (Some(p), true) = (&self.profiler, timed > 0) {
            let words = read_mapped(&self.ctx, &p.readback, 16 * timed as u64)?;
            let stamps: &[u64] = bytemuck::cast_slice(&words);
            let mut labels = p.labels.borrow_mut();
            let mut totals = p.totals.borrow_mut();
            for (k, stage) in labels.iter().enumerate() {
                let ns = stamps[2 * k + 1].saturating_sub(stamps[2 * k]) as f64 * p.period_ns;
                match totals.iter_mut().find(|(s, _)| s == stage) {
                    Some(t) => t.1 += 1e-9 * ns,
                    None => totals.push((stage, 1e-9 * ns)),
                }
            }
            labels.clear();
        }
        let mut reads = vec![(&self.bufs.info_readback, bytes)];
        reads.extend(extra);
        let mut words = read_mapped_all(&self.ctx, &reads)?.into_iter();
        let mut info = Info::default();
        info.words
            .copy_from_slice(bytemuck::cast_slice(&words.next().expect("info's words")));
        Ok((info, words.next()))
    }

    /// Mean wall seconds of one host round trip (an empty submission, then mapping the 80-byte
    /// `info` block back): what each convergence check between Jacobi batches costs.
    pub fn round_trip_seconds(&self, trips: u32) -> Result<f64> {
        let start = std::time::Instant::now();
        for _ in 0..trips {
            let enc = self.encoder("wgsph.round_trip");
            self.submit_and_read_info(enc)?;
        }
        Ok(start.elapsed().as_secs_f64() / trips.max(1) as f64)
    }

    /// The sorted state and the per-stage arrays as they are now.
    pub fn stage_data(&self) -> Result<StageData> {
        let n = self.n as u64;
        let ids: Vec<u32> = self.read(&self.bufs.id, WORD * n)?;
        let cell_start: Vec<u32> = self.read(&self.bufs.scan, WORD * (self.cells as u64 + 1))?;
        let rho: Vec<f32> = self.read(&self.bufs.rho, WORD * n)?;
        let ppe_rows: Vec<[f32; 2]> = self.read(&self.bufs.ppe_rows, VEC2 * n)?;
        let pressure: Vec<f32> = self.read(&self.bufs.p, WORD * n)?;
        let a_p: Vec<[f32; 4]> = self.read(&self.bufs.a_p, VEC4 * n)?;
        let positions: Vec<[f32; 4]> = self.read(&self.bufs.x, VEC4 * n)?;
        Ok(StageData {
            ids,
            cell_start,
            positions: positions
                .iter()
                .map(|a| Vec3::new(a[0], a[1], a[2]))
                .collect(),
            density: rho,
            source: ppe_rows.iter().map(|a| a[0]).collect(),
            diagonal: ppe_rows.iter().map(|a| a[1]).collect(),
            pressure,
            pressure_accel: a_p.iter().map(|a| Vec3::new(a[0], a[1], a[2])).collect(),
            iterations: 0,
        })
    }

    pub(super) fn read<T: bytemuck::Pod>(
        &self,
        buffer: &wgpu::Buffer,
        bytes: u64,
    ) -> Result<Vec<T>> {
        // No fluid yet (a scene that only pours) reads nothing.
        if bytes == 0 {
            return Ok(Vec::new());
        }
        let staging = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("wgsph.readback"),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self.encoder("wgsph.readback");
        enc.copy_buffer_to_buffer(buffer, 0, &staging, 0, bytes);
        self.ctx.queue.submit([enc.finish()]);
        let words = read_mapped(&self.ctx, &staging, bytes)?;
        Ok(bytemuck::cast_slice(&words).to_vec())
    }
}

/// Maps a MAP_READ buffer after the queue's work is done and copies out its first `bytes`.
pub(super) fn read_mapped(ctx: &GpuContext, buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<u32>> {
    Ok(read_mapped_all(ctx, &[(buffer, bytes)])?.remove(0))
}

/// Maps several MAP_READ buffers in one wait for the queue and copies out the first bytes of
/// each, in order.
pub(super) fn read_mapped_all(
    ctx: &GpuContext,
    buffers: &[(&wgpu::Buffer, u64)],
) -> Result<Vec<Vec<u32>>> {
    let mut pending = Vec::new();
    for &(buffer, bytes) in buffers {
        let slice = buffer.slice(0..bytes);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        pending.push((buffer, slice, rx));
    }
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| Error::Unsupported(format!("GPU device lost while waiting: {e}")))?;
    let mut out = Vec::new();
    for (buffer, slice, rx) in pending {
        rx.recv()
            .map_err(|_| Error::Unsupported("GPU readback was dropped".into()))?
            .map_err(|e| Error::Unsupported(format!("GPU readback failed: {e}")))?;
        let words = {
            let view = slice.get_mapped_range().map_err(|e| {
                Error::Unsupported(format!("GPU readback could not be mapped: {e}"))
            })?;
            bytemuck::cast_slice::<u8, u32>(&view).to_vec()
        };
        buffer.unmap();
        out.push(words);
    }
    Ok(out)
}
