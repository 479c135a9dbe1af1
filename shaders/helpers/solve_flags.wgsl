// The solve's flags, for the families whose passes run inside or at the end of a solve
// (boundary, jacobi, integrate). Needs `info` and `step_u` bound.

// Whether the pressure solve of this step is still iterating.
fn solving() -> bool {
    return atomicLoad(&info[INFO_CONVERGED]) == 0u;
}

// The passes after the loop (final p_b, final a^p, integration) run in the batch that ends the
// solve: when it converged, or when the host marks the batch as the last.
fn finishing() -> bool {
    return atomicLoad(&info[INFO_CONVERGED]) != 0u || step_u.finish != 0u;
}
