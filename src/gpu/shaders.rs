//! The WGSL modules, each a family file composed after the shared `common.wgsl`, the one
//! bind-group declaration `bindings.wgsl` and, where a family reduces, `reduce.wgsl`.

/// A compute shader family and its composed source.
#[derive(Clone, Copy, Debug)]
pub struct Family {
    pub name: &'static str,
    pub source: &'static str,
    pub entry_points: &'static [&'static str],
}

macro_rules! family {
    ($name:literal, [$($file:literal),+], [$($entry:literal),* $(,)?]) => {
        Family {
            name: $name,
            source: concat!(
                include_str!("../../shaders/common.wgsl"),
                "\n",
                include_str!("../../shaders/bindings.wgsl"),
                $("\n", include_str!(concat!("../../shaders/", $file)),)+
            ),
            entry_points: &[$($entry),*],
        }
    };
}

pub const GRID: Family = family!(
    "grid",
    ["grid.wgsl"],
    ["count_cells", "scatter", "sort_cells", "reorder"]
);
pub const SCAN: Family = family!(
    "scan",
    ["scan.wgsl"],
    ["scan_counts", "scan_level", "scan_add"]
);
pub const DENSITY: Family = family!(
    "density",
    ["reduce.wgsl", "density.wgsl"],
    [
        "density",
        "boundary_weights",
        "viscosity_rate",
        "compression",
        "reduce_compression",
        "gradient_moment",
        "reduce_moment",
        "pressure_sum",
        "reduce_pressure"
    ]
);
pub const ADVECT: Family = family!(
    "advect",
    ["advect.wgsl"],
    [
        "predict_gravity",
        "viscosity_to_tmp",
        "viscosity_to_star",
        "wall_contact",
        "source_diagonal",
        "state_equation"
    ]
);
pub const IISPH: Family = family!(
    "iisph",
    ["reduce.wgsl", "iisph.wgsl"],
    [
        "boundary_pressure",
        "pressure_accel",
        "jacobi",
        "reduce_error",
        "boundary_pressure_final",
        "pressure_accel_final",
    ]
);
pub const INTEGRATE: Family = family!("integrate", ["integrate.wgsl"], ["integrate", "confine"]);

/// Every family, in the order of a step.
pub const FAMILIES: [Family; 6] = [GRID, SCAN, DENSITY, ADVECT, IISPH, INTEGRATE];

/// The shared definitions alone (no bindings), for validation and layout tests.
pub const COMMON: &str = include_str!("../../shaders/common.wgsl");
