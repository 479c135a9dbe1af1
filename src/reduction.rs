//! The fixed-order f32 sum both paths take where a sum steers the run (the mean pressure that
//! limits Δt and sets how fast compression is removed): the GPU's workgroup reduction
//! (`shaders/helpers/workgroup_sum.wgsl`) done in the same order on the CPU, so that the two
//! paths reach the same bits and a fixed-Δt run stays the same run on both.

/// Values per workgroup of a reduction (`RED_WG` in `common.wgsl`).
pub const RED_WG: u32 = 256;

/// Invocations that add a run of `RED_WG / RED_LANES` values each in a workgroup's first level
/// (`RED_LANES` in `workgroup_sum.wgsl`).
pub const RED_LANES: u32 = 16;

/// One workgroup's sum of `v` (at most `RED_WG` values, the rest 0): `RED_LANES` runs added in
/// order, then the runs in order.
fn workgroup_sum(v: &[f32]) -> f32 {
    let run = (RED_WG / RED_LANES) as usize;
    let at = |k: usize| v.get(k).copied().unwrap_or(0.0);
    let mut total = 0.0f32;
    for r in 0..RED_LANES as usize {
        let mut a = at(r * run);
        for k in r * run + 1..(r + 1) * run {
            a += at(k);
        }
        total = if r == 0 { a } else { total + a };
    }
    total
}

/// Σ `values` as the GPU adds them: each workgroup's `RED_WG` values by `workgroup_sum`, then
/// invocation t of one workgroup adds the partials t, t + `RED_WG`, … in order, and those
/// `RED_WG` values are summed as a workgroup's.
pub fn sum(values: &[f32]) -> f32 {
    let wg = RED_WG as usize;
    let partials: Vec<f32> = values.chunks(wg).map(workgroup_sum).collect();
    let folded: Vec<f32> = (0..wg)
        .map(|t| {
            partials
                .iter()
                .skip(t)
                .step_by(wg)
                .fold(0.0f32, |a, &p| a + p)
        })
        .collect();
    workgroup_sum(&folded)
}

#[cfg(test)]
mod tests {
    use super::sum;

    /// The order is the GPU's, and it is a sum: exact for integers, within f32 rounding of the
    /// f64 sum otherwise.
    #[test]
    fn the_fixed_order_sum_is_a_sum() {
        let ints: Vec<f32> = (0..100_000).map(|k| (k % 7) as f32).collect();
        let exact: f64 = ints.iter().map(|&v| v as f64).sum();
        assert_eq!(sum(&ints) as f64, exact);
        let mixed: Vec<f32> = (0..70_001).map(|k| 1.0 + 1e-3 * (k as f32).sin()).collect();
        let reference: f64 = mixed.iter().map(|&v| v as f64).sum();
        assert!((sum(&mixed) as f64 / reference - 1.0).abs() < 1e-6);
        assert_eq!(sum(&[]), 0.0);
    }
}
