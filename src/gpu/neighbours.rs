//! Neighbours on the GPU: the counting sort of the fluid into the grid's (cell, id) order, the
//! twin of `cpu/neighbours.rs` (and `grid::Grid`). Later passes walk the cells around a
//! particle in sorted order (`shaders/helpers/spans.wgsl`), so their sums add in the CPU's order.

use super::iisph::{GpuIisph, RED_WG};
use super::shaders::family;

family!(
    /// Count, multi-level scan, scatter, per-cell sort by id, reorder (`neighbours.wgsl`).
    NEIGHBOURS,
    NeighbourKernels,
    "neighbours",
    files: ["helpers/workgroup_fold.wgsl", "helpers/flows.wgsl", "neighbours.wgsl"],
    uniform: [params, step_u],
    read: [x_new, v_new, p_tmp, id_tmp, flows],
    write: [x, v, p, id, cell_count, scan, order, info],
    scan_levels: true,
    entries: [count_cells, scan_counts, scan_level, scan_add, scatter, sort_cells, reorder],
);

family!(
    /// The cell counts' scan one subgroup per workgroup, without barriers, for a software
    /// adapter with fixed-size subgroups (`scan_lanes.wgsl`): the same integers as the levels.
    SCAN_LANES,
    ScanLaneKernels,
    "scan_lanes",
    files: ["scan_lanes.wgsl"],
    uniform: [params],
    read: [],
    write: [cell_count, scan],
    scan_levels: true,
    entries: [scan_block_sums, scan_block_totals, scan_block_prefix],
    subgroups: true,
);

/// Cells per block of the subgroup scan (`SCAN_BLOCK` in `scan_lanes.wgsl`).
pub const SCAN_BLOCK: u32 = 1024;

impl GpuIisph {
    /// Sorts the integration's output (x_new, v_new, p_tmp, id_tmp) into the state (x, v, p,
    /// id) and reduces the speeds the next Δt needs.
    pub(super) fn encode_sort(&self, enc: &mut wgpu::CommandEncoder) {
        let (k, g) = (&self.kernels.neighbours, &self.groups.neighbours);
        enc.clear_buffer(&self.bufs.cell_count, 0, None);
        {
            let mut pass = self.begin_pass(enc, "wgsph.neighbours.count_scan", "sort");
            // The family's layout has the scan level in group 1: every pass sets one.
            pass.set_bind_group(1, &self.groups.levels, &[0]);
            self.particles(&mut pass, g, &k.count_cells);
            self.encode_scan(&mut pass);
        }
        // The counts serve again as the scatter's per-cell cursors.
        enc.clear_buffer(&self.bufs.cell_count, 0, None);
        let mut pass = self.begin_pass(enc, "wgsph.neighbours.sort", "sort");
        pass.set_bind_group(1, &self.groups.levels, &[0]);
        self.particles(&mut pass, g, &k.scatter);
        if !self.flows.is_empty() {
            // The sort kept cell_start[cells] particles (it drops what left): that is the
            // live count of every later pass, set on the device, and the host's after its
            // read-back, so a step waits for no count of its own.
            drop(pass);
            let kept = super::data::WORD * self.cells as u64;
            let b = &self.bufs;
            enc.copy_buffer_to_buffer(&b.scan, kept, &b.params, self.count_offset, 4);
            let live = (super::info::INFO_LIVE * 4) as u64;
            enc.copy_buffer_to_buffer(&b.scan, kept, &b.info, live, 4);
            pass = self.begin_pass(enc, "wgsph.neighbours.sort_kept", "sort");
            pass.set_bind_group(1, &self.groups.levels, &[0]);
        }
        self.dispatch(&mut pass, g, &k.sort_cells, self.cells, self.workgroup);
        self.particles(&mut pass, g, &k.reorder);
    }

    /// The cell counts' exclusive prefix into cell_start: one subgroup per block of cells
    /// where the solver runs the subgroup scan (`scan_lanes.wgsl`), else the levels.
    fn encode_scan(&self, pass: &mut wgpu::ComputePass<'_>) {
        let k = &self.kernels.neighbours;
        if let (Some(lanes), Some(group), Some(size)) = (
            &self.kernels.scan_lanes,
            &self.groups.scan_lanes,
            self.software_subgroup(),
        ) {
            let blocks = self.levels[0].count.div_ceil(SCAN_BLOCK);
            pass.set_bind_group(1, &self.groups.levels, &[0]);
            self.dispatch(pass, group, &lanes.scan_block_sums, blocks * size, size);
            self.dispatch(pass, group, &lanes.scan_block_totals, size, size);
            self.dispatch(pass, group, &lanes.scan_block_prefix, blocks * size, size);
            return;
        }
        for (level, l) in self.levels.iter().enumerate() {
            let entry = if level == 0 {
                &k.scan_counts
            } else {
                &k.scan_level
            };
            self.scan_dispatch(pass, entry, l.count, level);
        }
        for level in (0..self.levels.len() - 1).rev() {
            self.scan_dispatch(pass, &k.scan_add, self.levels[level].count, level);
        }
    }

    /// One dispatch of a scan level over `threads` entries.
    fn scan_dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        pipeline: &wgpu::ComputePipeline,
        threads: u32,
        level: usize,
    ) {
        let offset = level as u32 * self.level_stride;
        pass.set_bind_group(1, &self.groups.levels, &[offset]);
        self.dispatch(pass, &self.groups.neighbours, pipeline, threads, RED_WG);
    }
}
