//! The WGSL families and how each becomes pipelines. A family is one stage's shader file
//! (`shaders/<stage>.wgsl`, named as the stage's `cpu/<stage>.rs` and `gpu/<stage>.rs`) with
//! the helper files it needs (`shaders/helpers/`: no entry points of their own), its
//! entry points, and the buffers it binds, each marked uniform, read-only or read-write. The
//! binding declarations of its WGSL and its bind-group layout are both generated from that one
//! list, so they cannot disagree, and `tests/shaders.rs` checks with naga that every binding
//! is used and that every read-write one is written. The families themselves are declared
//! with `family!` beside their host code in `gpu/<stage>.rs`.

use super::data::Buffers;

/// How a family binds a buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    Uniform,
    /// Read-only storage.
    Read,
    /// Read-write storage (atomics are always read-write in WGSL).
    ReadWrite,
}

/// A compute shader family: what composes its source, what it binds, its entry points.
#[derive(Clone, Copy, Debug)]
pub struct Family {
    pub name: &'static str,
    /// The family's own files (helpers first), composed after `common.wgsl` and the bindings.
    pub body: &'static str,
    /// Group 0, in binding order: each buffer's name (as in `Buffers` and the WGSL) and access.
    pub bindings: &'static [(&'static str, Access)],
    /// Whether group 1 holds the scan's level uniform (with a dynamic offset).
    pub scan_levels: bool,
    pub entry_points: &'static [&'static str],
    /// Whether the family walks in subgroup tiles: its source ends with the tile functions
    /// generated for the subgroup size (`tile_functions`), and it needs the device's
    /// subgroup operations.
    pub tiled: bool,
    /// Whether the family uses subgroup operations without tiles (one subgroup per workgroup,
    /// of the `SUBGROUP` lanes its pipelines are given).
    pub subgroups: bool,
}

impl Family {
    /// Whether the family needs the device's subgroup operations.
    pub const fn needs_subgroups(&self) -> bool {
        self.tiled || self.subgroups
    }

    /// The composed WGSL: the shared definitions, the generated bindings, the family's files
    /// (for a tiled family, with tiles of `DEFAULT_TILE` lanes).
    pub fn source(&self) -> String {
        self.source_for(DEFAULT_TILE)
    }

    /// The composed WGSL, a tiled family's with tiles of `tile` lanes.
    pub fn source_for(&self, tile: u32) -> String {
        let mut out = format!("{}\n{}\n{}", common(), self.declarations(), self.body);
        if self.tiled {
            out += &tile_functions(tile);
        }
        out
    }

    /// The WGSL declarations of the family's bindings.
    pub fn declarations(&self) -> String {
        let mut out = format!(
            "// The `{}` family's bindings (generated, `gpu/shaders.rs`).\n",
            self.name
        );
        for (k, &(name, access)) in self.bindings.iter().enumerate() {
            let ty = super::data::wgsl_type(name)
                .unwrap_or_else(|| panic!("family {}: no buffer named {name}", self.name));
            let space = match access {
                Access::Uniform => "uniform",
                Access::Read => "storage, read",
                Access::ReadWrite => "storage, read_write",
            };
            out += &format!("@group(0) @binding({k}) var<{space}> {name}: {ty};\n");
        }
        if self.scan_levels {
            out += "@group(1) @binding(0) var<uniform> level: ScanLevel;\n";
        }
        out
    }

    /// How many storage buffers the family binds.
    pub const fn storage_buffers(&self) -> u32 {
        let mut count = 0;
        let mut k = 0;
        while k < self.bindings.len() {
            if !matches!(self.bindings[k].1, Access::Uniform) {
                count += 1;
            }
            k += 1;
        }
        count
    }

    /// The family's bind-group layout (group 0).
    pub(crate) fn layout(&self, device: &wgpu::Device) -> wgpu::BindGroupLayout {
        let entries: Vec<wgpu::BindGroupLayoutEntry> = self
            .bindings
            .iter()
            .enumerate()
            .map(|(k, &(_, access))| wgpu::BindGroupLayoutEntry {
                binding: k as u32,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: match access {
                        Access::Uniform => wgpu::BufferBindingType::Uniform,
                        Access::Read => wgpu::BufferBindingType::Storage { read_only: true },
                        Access::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                    },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            })
            .collect();
        device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(&format!("wgsph.layout.{}", self.name)),
            entries: &entries,
        })
    }

    /// The family's bind group over `buffers`, given in binding order (the macro passes them
    /// by field name, so a binding without a buffer does not compile).
    pub(crate) fn bind_group(
        &self,
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        buffers: &[&wgpu::Buffer],
    ) -> wgpu::BindGroup {
        assert_eq!(buffers.len(), self.bindings.len());
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(k, buf)| wgpu::BindGroupEntry {
                binding: k as u32,
                resource: buf.as_entire_binding(),
            })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("wgsph.group.{}", self.name)),
            layout,
            entries: &entries,
        })
    }

    /// One pipeline per entry point, against this family's layout (and the scan's levels).
    pub(crate) fn pipelines(
        &self,
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        levels: &wgpu::BindGroupLayout,
        options: &KernelOptions,
    ) -> Vec<wgpu::ComputePipeline> {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(&format!("wgsph.{}", self.name)),
            source: wgpu::ShaderSource::Wgsl(self.source_for(options.software_subgroup).into()),
        });
        let groups: Vec<Option<&wgpu::BindGroupLayout>> = if self.scan_levels {
            vec![Some(layout), Some(levels)]
        } else {
            vec![Some(layout)]
        };
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(&format!("wgsph.pipeline_layout.{}", self.name)),
            bind_group_layouts: &groups,
            immediate_size: 0,
        });
        let [ff, fw, wf] = options.list_capacity;
        let constants = [
            ("WG", options.workgroup as f64),
            ("LIST_FF", ff as f64),
            ("LIST_FW", fw as f64),
            ("LIST_WF", wf as f64),
            ("KERNEL_SHAPE", options.kernel_shape as f64),
            ("SUBGROUP", options.software_subgroup.max(1) as f64),
            ("HALVES", options.list_halves as u32 as f64),
        ];
        self.entry_points
            .iter()
            .map(|entry| {
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(&format!("wgsph.{}.{entry}", self.name)),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        ..Default::default()
                    },
                    cache: None,
                })
            })
            .collect()
    }
}

/// Declares a family (`Family`) and the struct of its kernels: its bind-group layout and one
/// pipeline field per entry point, named as the entry point, so a mistyped entry point is a
/// compile error on the host and a failing naga test against the WGSL; a binding is a field
/// of `Buffers`, so a mistyped one does not compile either.
macro_rules! family {
    (
        $(#[$doc:meta])*
        $konst:ident, $kernels:ident, $name:literal,
        files: [$($file:literal),+ $(,)?],
        uniform: [$($uniform:ident),* $(,)?],
        read: [$($read:ident),* $(,)?],
        write: [$($write:ident),* $(,)?],
        scan_levels: $levels:literal,
        entries: [$($entry:ident),+ $(,)?]
        $(, tiled: $tiled:literal)?
        $(, subgroups: $subgroups:literal)? $(,)?
    ) => {
        $(#[$doc])*
        pub const $konst: $crate::gpu::shaders::Family = $crate::gpu::shaders::Family {
            name: $name,
            body: concat!($(include_str!(concat!("../../shaders/", $file)), "\n",)+),
            bindings: &[
                $((stringify!($uniform), $crate::gpu::shaders::Access::Uniform),)*
                $((stringify!($read), $crate::gpu::shaders::Access::Read),)*
                $((stringify!($write), $crate::gpu::shaders::Access::ReadWrite),)*
            ],
            scan_levels: $levels,
            entry_points: &[$(stringify!($entry)),+],
            tiled: false $(|| $tiled)?,
            subgroups: false $(|| $subgroups)?,
        };

        #[doc = concat!("The kernels of the `", $name, "` family: its layout and one pipeline per entry point.")]
        pub struct $kernels {
            layout: wgpu::BindGroupLayout,
            $(pub $entry: wgpu::ComputePipeline,)+
        }

        impl $kernels {
            pub(crate) fn new(device: &wgpu::Device, levels: &wgpu::BindGroupLayout, options: &$crate::gpu::shaders::KernelOptions) -> Self {
                let layout = $konst.layout(device);
                let mut pipelines = $konst.pipelines(device, &layout, levels, options).into_iter();
                Self {
                    layout,
                    $($entry: pipelines.next().unwrap(),)+
                }
            }

            /// The family's bind group over the scene's buffers.
            pub(crate) fn bind_group(&self, device: &wgpu::Device, b: &$crate::gpu::data::Buffers) -> wgpu::BindGroup {
                $konst.bind_group(device, &self.layout, &[$(&b.$uniform,)* $(&b.$read,)* $(&b.$write,)*])
            }
        }
    };
}
pub(crate) use family;

use super::{
    bodies, boundary, density, integrate, jacobi, neighbours, predict, probes, reduce, source,
};

/// Every family, in the order of a step (the tiled density in place of the density on a
/// software adapter with fixed-size subgroups).
pub const FAMILIES: [Family; 14] = [
    neighbours::NEIGHBOURS,
    neighbours::SCAN_LANES,
    density::DENSITY,
    density::DENSITY_TILED,
    boundary::BOUNDARY,
    boundary::ACTIVE_ARGS,
    predict::PREDICT,
    source::SOURCE,
    jacobi::JACOBI,
    integrate::INTEGRATE,
    integrate::SHIFT,
    reduce::REDUCE,
    probes::PROBES,
    bodies::BODIES,
];

/// The most storage buffers one family binds: what the adapter must allow per shader stage.
pub const STORAGE_BUFFERS: u32 = {
    let mut most = 0;
    let mut k = 0;
    while k < FAMILIES.len() {
        let n = FAMILIES[k].storage_buffers();
        if n > most {
            most = n;
        }
        k += 1;
    }
    most
};

/// The pipeline-overridable constants: the particle passes' workgroup size (`WG`) and the
/// neighbour lists' capacities (`LIST_FF`, `LIST_FW`, `LIST_WF`, at most the defaults the
/// buffers are sized for) and the kernel's shape (`KERNEL_SHAPE`, always the solver's own).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KernelOptions {
    pub workgroup: u32,
    pub list_capacity: [u32; 3],
    /// `Params::kernel_shape` (`KERNEL_SHAPE`): 0 the cubic spline, 1 Wendland C2. The solver
    /// sets it from its parameters (`GpuIisph::with_options`).
    pub kernel_shape: u32,
    /// Whether the software adapter's subgroup passes may run: the density walking in subgroup
    /// tiles and the scan one subgroup per block (on a software adapter with fixed-size
    /// subgroups, `GpuIisph::with_options`); a test turns it off to compare them with the
    /// lane-by-lane walk and the multi-level scan.
    pub software_subgroups: bool,
    /// The lanes of the software subgroup passes, a tile's and the subgroup scan's workgroups'
    /// (`SUBGROUP`): the device's subgroup size, or 0 where they do not run (the walk lane by
    /// lane and the levels; the solver sets it from the device and `software_subgroups`,
    /// `GpuIisph::with_options`).
    pub software_subgroup: u32,
    /// Whether the lists of fluid indices hold two 16-bit entries a word (`HALVES`): asked
    /// for by default, and kept by the solver only where every fluid index fits in 16 bits
    /// (`GpuIisph::with_options`); a test turns it off to compare the two layouts.
    pub list_halves: bool,
}

/// The tile size a tiled family's source is composed with when no device names one (for
/// validation).
pub const DEFAULT_TILE: u32 = 8;

/// The tile functions of a tiled walk (`density_tiled.wgsl`) for tiles of `tile` lanes: each
/// hands the tile's candidates, slots base + t, to the candidate test in slot order, with the
/// position lane t loaded broadcast from lane t (a slot past the row's end is no lane's
/// neighbour: it lies beyond every lane's own span), then lists the tile's hits. WGSL names a
/// broadcast's lane by a constant, so the calls are written out.
pub fn tile_functions(tile: u32) -> String {
    let mut out = format!(
        "\n// Generated for tiles of {tile} lanes (`gpu::shaders::tile_functions`).\nconst TILE: u32 = {tile}u;\n"
    );
    for kind in ["fluid", "wall"] {
        out += &format!("fn {kind}_tile(base: u32, xc: vec3<f32>) {{\n    var hits = 0u;\n");
        for t in 0..tile {
            out += &format!(
                "    hits |= {kind}_candidate(base + {t}u, subgroupBroadcast(xc, {t}u), {t}u);\n"
            );
        }
        out += &format!("    {kind}_list(base, hits);\n}}\n");
    }
    out
}

impl Default for KernelOptions {
    fn default() -> Self {
        KernelOptions {
            workgroup: super::iisph::DEFAULT_WORKGROUP,
            list_capacity: [
                super::data::LIST_FF,
                super::data::LIST_FW,
                super::data::LIST_WF,
            ],
            kernel_shape: 1,
            software_subgroups: true,
            software_subgroup: 0,
            list_halves: true,
        }
    }
}

/// Every family's kernels and the scan levels' layout, built once per solver.
pub struct Kernels {
    pub neighbours: neighbours::NeighbourKernels,
    /// The barrier-free scan one subgroup per block, where `KernelOptions::software_subgroup`
    /// names a size (a software adapter with fixed-size subgroups).
    pub scan_lanes: Option<neighbours::ScanLaneKernels>,
    pub density: density::DensityKernels,
    /// The density walking in subgroup tiles, where `KernelOptions::software_subgroup` names a size.
    pub density_tiled: Option<density::DensityTiledKernels>,
    pub boundary: boundary::BoundaryKernels,
    pub active_args: boundary::ActiveArgsKernels,
    pub predict: predict::PredictKernels,
    pub source: source::SourceKernels,
    pub jacobi: jacobi::JacobiKernels,
    pub integrate: integrate::IntegrateKernels,
    pub shift: integrate::ShiftKernels,
    pub reduce: reduce::ReduceKernels,
    pub probes: probes::ProbeKernels,
    pub bodies: bodies::BodyKernels,
    levels: wgpu::BindGroupLayout,
}

/// Each family's bind group over one scene's buffers, and the scan levels' group.
pub struct BindGroups {
    pub neighbours: wgpu::BindGroup,
    pub scan_lanes: Option<wgpu::BindGroup>,
    pub density: wgpu::BindGroup,
    pub density_tiled: Option<wgpu::BindGroup>,
    pub boundary: wgpu::BindGroup,
    pub active_args: wgpu::BindGroup,
    pub predict: wgpu::BindGroup,
    pub source: wgpu::BindGroup,
    pub jacobi: wgpu::BindGroup,
    pub integrate: wgpu::BindGroup,
    pub shift: wgpu::BindGroup,
    pub reduce: wgpu::BindGroup,
    pub probes: wgpu::BindGroup,
    pub bodies: wgpu::BindGroup,
    pub levels: wgpu::BindGroup,
}

impl Kernels {
    /// Compiles every family with `options`' overridable constants.
    pub fn new(device: &wgpu::Device, options: &KernelOptions) -> Self {
        let levels = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("wgsph.layout.scan_level"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let (l, wg) = (&levels, options);
        Kernels {
            neighbours: neighbours::NeighbourKernels::new(device, l, wg),
            scan_lanes: (options.software_subgroup > 0)
                .then(|| neighbours::ScanLaneKernels::new(device, l, wg)),
            density: density::DensityKernels::new(device, l, wg),
            density_tiled: (options.software_subgroup > 0)
                .then(|| density::DensityTiledKernels::new(device, l, wg)),
            boundary: boundary::BoundaryKernels::new(device, l, wg),
            active_args: boundary::ActiveArgsKernels::new(device, l, wg),
            predict: predict::PredictKernels::new(device, l, wg),
            source: source::SourceKernels::new(device, l, wg),
            jacobi: jacobi::JacobiKernels::new(device, l, wg),
            integrate: integrate::IntegrateKernels::new(device, l, wg),
            shift: integrate::ShiftKernels::new(device, l, wg),
            reduce: reduce::ReduceKernels::new(device, l, wg),
            probes: probes::ProbeKernels::new(device, l, wg),
            bodies: bodies::BodyKernels::new(device, l, wg),
            levels,
        }
    }

    /// The bind groups of every family over `bufs`.
    pub(crate) fn bind_groups(&self, device: &wgpu::Device, bufs: &Buffers) -> BindGroups {
        BindGroups {
            neighbours: self.neighbours.bind_group(device, bufs),
            scan_lanes: self.scan_lanes.as_ref().map(|k| k.bind_group(device, bufs)),
            density: self.density.bind_group(device, bufs),
            density_tiled: self
                .density_tiled
                .as_ref()
                .map(|k| k.bind_group(device, bufs)),
            boundary: self.boundary.bind_group(device, bufs),
            active_args: self.active_args.bind_group(device, bufs),
            predict: self.predict.bind_group(device, bufs),
            source: self.source.bind_group(device, bufs),
            jacobi: self.jacobi.bind_group(device, bufs),
            integrate: self.integrate.bind_group(device, bufs),
            shift: self.shift.bind_group(device, bufs),
            reduce: self.reduce.bind_group(device, bufs),
            probes: self.probes.bind_group(device, bufs),
            bodies: self.bodies.bind_group(device, bufs),
            levels: device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("wgsph.group.scan_level"),
                layout: &self.levels,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &bufs.levels,
                        offset: 0,
                        size: std::num::NonZeroU64::new(
                            super::data::uniform_bytes(&super::data::ScanLevel::default()).len()
                                as u64,
                        ),
                    }),
                }],
            }),
        }
    }
}

/// `common.wgsl`: the structs, kernels and cell maths every family shares.
const COMMON: &str = include_str!("../../shaders/helpers/common.wgsl");

/// The shared definitions alone (no bindings): `common.wgsl` and the constants generated from
/// their Rust sources (the `info` slots, the shift's cap), for every family and for validation.
pub fn common() -> String {
    let [lo, hi] = crate::params::SHIFT_SURFACE_BAND;
    format!(
        "{COMMON}\n{}// Particle shifting's cap (spacings) and surface band (generated, `params`).\n\
         const SHIFT_CAP: f32 = {:?};\nconst SHIFT_FADE: f32 = {:?};\nconst SHIFT_SURFACE_LO: f32 = {lo:?};\nconst SHIFT_SURFACE_HI: f32 = {hi:?};\n\
         // The emitters' inflow depth (spacings, generated, `flows`).\nconst INFLOW_LAYERS: f32 = {:?};\n",
        super::info::wgsl_constants(),
        crate::params::SHIFT_CAP,
        crate::params::SHIFT_FADE,
        crate::flows::INFLOW_LAYERS
    )
}
