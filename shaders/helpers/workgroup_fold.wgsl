// Workgroup folds of the `info` slots a particle pass raises for every particle (maxima of
// non-negative floats as their bit patterns, counts): each invocation folds its value into
// workgroup memory, and after one barrier invocation 0 folds the workgroup's result into
// `info`. So a pass makes one global atomic per workgroup and slot instead of one per particle,
// which a GPU serialises on the one address. Maxima and integer sums do not depend on the order,
// so the result is the same. Needs `info` bound; call `flush_*` from uniform control flow.

var<workgroup> wg_fold: array<atomic<u32>, 4>;

fn fold_max(k: u32, bits: u32) {
    atomicMax(&wg_fold[k], bits);
}

fn fold_add(k: u32, count: u32) {
    atomicAdd(&wg_fold[k], count);
}

// Waits for the workgroup's folds (every invocation must call it).
fn folds_done() {
    workgroupBarrier();
}

// After `folds_done`: raises info[slot] to the workgroup's maximum k (0, the floor of every
// such slot, changes nothing).
fn flush_max(t: u32, k: u32, slot: u32) {
    if t == 0u {
        let m = atomicLoad(&wg_fold[k]);
        if m != 0u { atomicMax(&info[slot], m); }
    }
}

// After `folds_done`: adds the workgroup's count k to info[slot].
fn flush_add(t: u32, k: u32, slot: u32) {
    if t == 0u {
        let c = atomicLoad(&wg_fold[k]);
        if c != 0u { atomicAdd(&info[slot], c); }
    }
}
