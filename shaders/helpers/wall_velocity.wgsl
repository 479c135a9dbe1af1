// A wall sample's velocity (`b_v`, in b_x's order): zero for still walls, whose `b_v` is one
// row (`gpu/motion.rs`), so a scene without motion reads nothing per pair.
fn wall_velocity(b: u32) -> vec3<f32> {
    if arrayLength(&b_v) < 2u { return vec3<f32>(0.0); }
    return b_v[b].xyz;
}
