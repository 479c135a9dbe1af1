// The size of the passes over the active wall samples, computed on the device from their
// count (`boundary.wgsl`'s `compact_active`). A family of its own: a dispatch may not bind the
// buffer it takes its size from.

// The workgroups of a pass over the active samples into active_args, the indirect
// dispatch's arguments (split over y past the 65,535 every adapter allows along x).
@compute @workgroup_size(1)
fn active_dispatch() {
    let groups = (atomicLoad(&active_count[0]) + WG - 1u) / WG;
    active_args[0] = min(groups, 65535u);
    active_args[1] = (groups + 65534u) / 65535u;
    active_args[2] = 1u;
}
