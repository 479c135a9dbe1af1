// The poses of the domain and the obstacles for the contact (`poses`: 7 rows per slot, slot 0
// the domain, then each box, then each mesh field; `gpu/motion.rs` writes them). Row 0 is
// (centre, 1 when the slot moves), then the offset, velocity, spin and the rotation's
// columns. The twin of `motion::Pose`, in glam's arithmetic (a matrix times a vector summed
// column by column, the transpose's as dot products), so the frames agree with the CPU's.

struct Pose {
    center: vec3<f32>,
    offset: vec3<f32>,
    velocity: vec3<f32>,
    spin: vec3<f32>,
    rx: vec3<f32>,
    ry: vec3<f32>,
    rz: vec3<f32>,
}

// Whether the slot moves: read alone first, so a still one loads one row.
fn pose_moves(slot: u32) -> bool {
    return poses[7u * slot].w != 0.0;
}

fn pose_of(slot: u32) -> Pose {
    let b = 7u * slot;
    return Pose(poses[b].xyz, poses[b + 1u].xyz, poses[b + 2u].xyz,
                poses[b + 3u].xyz, poses[b + 4u].xyz, poses[b + 5u].xyz, poses[b + 6u].xyz);
}

// The slots of box k and mesh field k.
fn box_slot(k: u32) -> u32 {
    return 1u + k;
}

fn field_slot(k: u32) -> u32 {
    return 1u + obstacle_count() + k;
}

// glam's Vec3::cross, term by term.
fn cross_glam(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(a.y * b.z - b.y * a.z, a.z * b.x - b.z * a.x, a.x * b.y - b.x * a.y);
}

// R v (glam's Mat3 * Vec3) and Rᵀ v (its transpose's).
fn rotate(p: Pose, v: vec3<f32>) -> vec3<f32> {
    var r = p.rx * v.x;
    r = r + p.ry * v.y;
    r = r + p.rz * v.z;
    return r;
}

fn rotate_back(p: Pose, v: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(p.rx.x * v.x + p.rx.y * v.y + p.rx.z * v.z,
                     p.ry.x * v.x + p.ry.y * v.y + p.ry.z * v.z,
                     p.rz.x * v.x + p.rz.y * v.y + p.rz.z * v.z);
}

// The body's velocity at x (`Pose::velocity_at`).
fn pose_velocity_at(p: Pose, x: vec3<f32>) -> vec3<f32> {
    return p.velocity + cross_glam(p.spin, x - p.center - p.offset);
}

// x in the body's frame (`Pose::to_body`).
fn pose_to_body(p: Pose, x: vec3<f32>) -> vec3<f32> {
    return p.center + rotate_back(p, x - p.center - p.offset);
}

// The body's point at the place of x a further dt on (`Pose::to_step_end`), and back
// (`Pose::from_step_end`).
fn pose_to_step_end(p: Pose, x: vec3<f32>, dt: f32) -> vec3<f32> {
    return pose_to_body(p, x - dt * pose_velocity_at(p, x));
}

fn pose_from_step_end(p: Pose, xl: vec3<f32>, dt: f32) -> vec3<f32> {
    let y = p.offset + p.center + rotate(p, xl - p.center);
    return y + dt * pose_velocity_at(p, y);
}
