//! The WGSL modules, each a family file composed after the shared `common.wgsl`, the one
//! bind-group declaration `bindings.wgsl` and, where a family reduces, `reduce.wgsl`.

/// A compute shader family and its composed source.
#[derive(Clone, Copy, Debug)]
pub struct Family {
    pub name: &'static str,
    pub source: &'static str,
    pub entry_points: &'static [&'static str],
}

/// Declares a family: its composed source (`Family`) and the struct of its pipelines, one
/// field per entry point with the entry point's name, so a mistyped entry point is a compile
/// error on the host and a failing naga test (`tests/shaders.rs`) against the WGSL.
macro_rules! family {
    ($konst:ident, $pipelines:ident, $name:literal, [$($file:literal),+], [$($entry:ident),* $(,)?]) => {
        pub const $konst: Family = Family {
            name: $name,
            source: concat!(
                include_str!("../../shaders/common.wgsl"),
                "\n",
                include_str!("../../shaders/bindings.wgsl"),
                $("\n", include_str!(concat!("../../shaders/", $file)),)+
            ),
            entry_points: &[$(stringify!($entry)),*],
        };

        #[doc = concat!("The pipelines of the `", $name, "` family, one per entry point.")]
        pub struct $pipelines {
            $(pub $entry: wgpu::ComputePipeline,)*
        }

        impl $pipelines {
            pub fn new(device: &wgpu::Device, layout: &wgpu::PipelineLayout, constants: &[(&str, f64)]) -> Self {
                let module = create_module(device, &$konst);
                Self {
                    $($entry: create_pipeline(device, layout, &module, $name, stringify!($entry), constants),)*
                }
            }
        }
    };
}

family!(
    GRID,
    GridPipelines,
    "grid",
    ["grid.wgsl"],
    [count_cells, scatter, sort_cells, reorder]
);
family!(
    SCAN,
    ScanPipelines,
    "scan",
    ["scan.wgsl"],
    [scan_counts, scan_level, scan_add]
);
family!(
    DENSITY,
    DensityPipelines,
    "density",
    ["reduce.wgsl", "density.wgsl"],
    [
        density,
        boundary_weights,
        viscosity_rate,
        compression,
        reduce_compression,
        gradient_moment,
        reduce_moment,
        pressure_sum,
        reduce_pressure,
    ]
);
family!(
    ADVECT,
    AdvectPipelines,
    "advect",
    ["advect.wgsl"],
    [
        predict_gravity,
        viscosity_to_tmp,
        viscosity_to_star,
        wall_contact,
        source_diagonal,
        state_equation,
    ]
);
family!(
    IISPH,
    IisphPipelines,
    "iisph",
    ["reduce.wgsl", "iisph.wgsl"],
    [
        boundary_pressure,
        pressure_accel,
        jacobi,
        reduce_error,
        boundary_pressure_final,
        pressure_accel_final,
    ]
);
family!(
    INTEGRATE,
    IntegratePipelines,
    "integrate",
    ["integrate.wgsl"],
    [integrate, confine]
);

/// Every family's pipelines, built once per solver.
pub struct Pipelines {
    pub grid: GridPipelines,
    pub scan: ScanPipelines,
    pub density: DensityPipelines,
    pub advect: AdvectPipelines,
    pub iisph: IisphPipelines,
    pub integrate: IntegratePipelines,
}

impl Pipelines {
    /// Compiles every family with the particle passes' workgroup size `workgroup` (the WGSL
    /// `override WG`).
    pub fn new(device: &wgpu::Device, layout: &wgpu::PipelineLayout, workgroup: u32) -> Self {
        let constants = [("WG", workgroup as f64)];
        Pipelines {
            grid: GridPipelines::new(device, layout, &constants),
            scan: ScanPipelines::new(device, layout, &constants),
            density: DensityPipelines::new(device, layout, &constants),
            advect: AdvectPipelines::new(device, layout, &constants),
            iisph: IisphPipelines::new(device, layout, &constants),
            integrate: IntegratePipelines::new(device, layout, &constants),
        }
    }
}

fn create_module(device: &wgpu::Device, family: &Family) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(&format!("wgsph.{}", family.name)),
        source: wgpu::ShaderSource::Wgsl(family.source.into()),
    })
}

fn create_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    family: &str,
    entry: &str,
    constants: &[(&str, f64)],
) -> wgpu::ComputePipeline {
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(&format!("wgsph.{family}.{entry}")),
        layout: Some(layout),
        module,
        entry_point: Some(entry),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants,
            ..Default::default()
        },
        cache: None,
    })
}

/// Every family, in the order of a step.
pub const FAMILIES: [Family; 6] = [GRID, SCAN, DENSITY, ADVECT, IISPH, INTEGRATE];

/// The shared definitions alone (no bindings), for validation and layout tests.
pub const COMMON: &str = include_str!("../../shaders/common.wgsl");
