//! The `info` block: the words the passes fold their maxima, counts and flags into, which the
//! host reads back after every submission. One list below makes both the host's slot
//! constants and the WGSL's (`wgsl_constants`, composed into every family), so the two cannot
//! disagree. Maxima of non-negative floats are kept as their bit patterns, which order like
//! the floats, so `atomicMax` gives a deterministic float maximum.

macro_rules! info_slots {
    ($($(#[doc = $doc:literal])+ $name:ident,)+) => {
        #[allow(non_camel_case_types, clippy::upper_case_acronyms)]
        #[repr(usize)]
        enum Slot {
            $($name,)+
        }
        $(
            $(#[doc = $doc])+
            pub const $name: usize = Slot::$name as usize;
        )+
        /// Every slot in order: its name (the same in Rust and WGSL) and what it holds.
        pub const INFO_SLOTS: &[(&str, &str)] = &[$((stringify!($name), concat!($($doc),+)),)+];
    };
}

info_slots! {
    /// max |v + Δt g| after the sort
    INFO_CFL_SPEED,
    /// max |v|
    INFO_SPEED,
    /// max Gershgorin bound of the viscosity operator
    INFO_VISC_RATE,
    /// max |v_new| after integration
    INFO_NEW_SPEED,
    /// min (id << 2 | quantity) of a non-finite value, or !0
    INFO_BAD,
    /// particles put back inside the domain
    INFO_ESCAPED,
    /// Jacobi iterations of this solve
    INFO_ITERATIONS,
    /// 1 once the solve met η after its fewest iterations
    INFO_CONVERGED,
    /// the stopping measure after the last iteration
    INFO_ERR_MEAN,
    /// the largest single-particle error after the last iteration
    INFO_ERR_MAX,
    /// actual mean compression after the sort
    INFO_COMPRESSION_MEAN,
    /// actual largest compression after the sort
    INFO_COMPRESSION_MAX,
    /// particles the wall contact stopped on a wall plane
    INFO_CONTACTS,
    /// the deepest overshoot it prevented (m)
    INFO_OVERSHOOT,
    /// Σ p after the sort, in `reduction::sum`'s order (the host divides: p̄ for the time step)
    INFO_PRESSURE_SUM,
    /// Σ of the interior particles' gradient moments
    INFO_MOMENT_SUM,
    /// how many particles are interior
    INFO_INTERIOR,
    /// max (u − lo) of the fluid's heights u = x·up after the sort (`step_rules::up_range`)
    INFO_HEIGHT_TOP,
    /// max (hi − u)
    INFO_HEIGHT_BOTTOM,
    /// particles and wall samples whose list overflowed
    INFO_LIST_OVERFLOWS,
    /// the fluid particles a commit's sort kept (with emitters, sinks or open faces)
    INFO_LIVE,
}

/// Words in the `info` block.
pub const INFO_WORDS: usize = INFO_SLOTS.len();

/// The slots as WGSL constants, with what each holds.
pub fn wgsl_constants() -> String {
    let mut out = String::from("// Slots of the `info` buffer (generated, `gpu/info.rs`).\n");
    for (k, (name, doc)) in INFO_SLOTS.iter().enumerate() {
        out += &format!("const {name}: u32 = {k}u; // {doc}\n");
    }
    out
}
