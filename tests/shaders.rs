//! Every composed shader parses and validates with naga, and each WGSL uniform struct has the
//! size and member offsets of its Rust twin. Needs no adapter.

use naga::valid::{Capabilities, GlobalUse, ValidationFlags, Validator};
use wgsph::gpu::shaders::{common, Access, Family, FAMILIES, STORAGE_BUFFERS};

fn parse(source: &str, name: &str) -> naga::Module {
    naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)))
}

fn validate(family: &Family) -> (naga::Module, naga::valid::ModuleInfo, String) {
    let source = family.source();
    let module = parse(&source, family.name);
    // Only a tiled or subgroup family uses subgroup operations (the solver compiles it only
    // for a device that has them).
    let capabilities = if family.needs_subgroups() {
        Capabilities::default() | Capabilities::SUBGROUP
    } else {
        Capabilities::default()
    };
    let info = Validator::new(ValidationFlags::all(), capabilities)
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}: {}", family.name, e.emit_to_string(&source)));
    (module, info, source)
}

#[test]
fn every_family_parses_and_validates() {
    for family in FAMILIES {
        let (module, _, _) = validate(&family);
        for entry in family.entry_points {
            assert!(
                module.entry_points.iter().any(|e| e.name == *entry),
                "{}: entry point {entry} missing",
                family.name
            );
        }
        assert_eq!(
            module.entry_points.len(),
            family.entry_points.len(),
            "{}: the host must know every entry point",
            family.name
        );
    }
}

/// Every binding a family declares is used by one of its entry points, and every read-write
/// one is written by one (atomics excepted: WGSL allows them only read-write), so a family binds
/// nothing it does not need and marks read-only everything it only reads.
#[test]
fn every_family_binds_what_it_uses_read_only_where_it_only_reads() {
    let mut read_only = 0;
    for family in FAMILIES {
        let (module, info, _) = validate(&family);
        for (handle, var) in module.global_variables.iter() {
            let Some(binding) = &var.binding else {
                continue;
            };
            let name = var.name.clone().unwrap_or_default();
            let mut used = GlobalUse::empty();
            for k in 0..module.entry_points.len() {
                used |= info.get_entry_point(k)[handle];
            }
            assert!(
                !used.is_empty(),
                "{}: binds {name} (group {}, binding {}) but no entry point uses it",
                family.name,
                binding.group,
                binding.binding
            );
            if binding.group != 0 {
                continue;
            }
            let (declared, access) = family.bindings[binding.binding as usize];
            assert_eq!(
                declared, name,
                "{}: binding {}",
                family.name, binding.binding
            );
            let atomic = matches!(
                &module.types[var.ty].inner,
                naga::TypeInner::Array { base, .. } if matches!(module.types[*base].inner, naga::TypeInner::Atomic(_))
            );
            match access {
                Access::ReadWrite if !atomic => assert!(
                    used.contains(GlobalUse::WRITE),
                    "{}: {name} is bound read-write but only read",
                    family.name
                ),
                Access::Read => read_only += 1,
                _ => {}
            }
        }
    }
    // The families together bind most of their storage read-only.
    assert!(read_only >= 30, "{read_only} read-only bindings");
}

#[test]
fn the_adapter_needs_as_many_storage_buffers_as_the_largest_family_binds() {
    let most = FAMILIES.iter().map(|f| f.storage_buffers()).max().unwrap();
    assert_eq!(STORAGE_BUFFERS, most);
    assert_eq!(wgsph::gpu::context::STORAGE_BUFFERS, most);
    for family in FAMILIES {
        let storage = family
            .bindings
            .iter()
            .filter(|(_, a)| *a != Access::Uniform)
            .count() as u32;
        assert_eq!(family.storage_buffers(), storage, "{}", family.name);
    }
}

/// (size, [(member, offset)]) of a struct in a module, from naga's layouter.
fn layout(module: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    for (handle, ty) in module.types.iter() {
        if ty.name.as_deref() == Some(name) {
            if let naga::TypeInner::Struct { members, span } = &ty.inner {
                assert_eq!(layouter[handle].size, *span);
                let offsets = members
                    .iter()
                    .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                    .collect();
                return (*span, offsets);
            }
        }
    }
    panic!("struct {name} not found");
}

/// Checks that `encase` lays `$value` out as naga lays out the WGSL struct `$name`: the same
/// size, one WGSL member per Rust field, and each field's bytes at its member's offset (every
/// field holds a different value, so a swapped or shifted member shows), in whole 16-byte rows.
macro_rules! check_uniform {
    ($module:expr, $name:literal, $value:expr, [$($field:ident),+ $(,)?]) => {{
        let value = $value;
        let (size, members) = layout($module, $name);
        assert_eq!(
            encase::ShaderType::size(&value).get(),
            size as u64,
            "{} size",
            $name
        );
        let bytes = wgsph::gpu::iisph::uniform_bytes(&value);
        // Whole 16-byte rows: a row past the buffer's end would read as zeros.
        assert_eq!(bytes.len(), (size as usize).next_multiple_of(16), "{} bytes", $name);
        let fields = [$(stringify!($field)),+];
        assert_eq!(members.len(), fields.len(), "{}: members {members:?}", $name);
        $(
            let (_, offset) = members
                .iter()
                .find(|(n, _)| n == stringify!($field))
                .unwrap_or_else(|| panic!("{}.{} missing in WGSL", $name, stringify!($field)));
            let field = bytemuck::bytes_of(&value.$field);
            let at = *offset as usize;
            assert_eq!(&bytes[at..at + field.len()], field, "{}.{}", $name, stringify!($field));
        )+
    }};
}

#[test]
fn wgsl_structs_match_their_rust_twins() {
    use glam::{UVec4, Vec4};
    let module = parse(&common(), "common");
    check_uniform!(
        &module,
        "Params",
        wgsph::Params {
            gravity: Vec4::new(1.0, 2.0, 3.0, 4.0),
            grid_origin: Vec4::new(5.0, 6.0, 7.0, 8.0),
            grid_dims: UVec4::new(9, 10, 11, 12),
            domain_min: Vec4::new(13.0, 14.0, 15.0, 16.0),
            domain_max: Vec4::new(17.0, 18.0, 19.0, 20.0),
            wall_min: Vec4::new(49.0, 50.0, 51.0, 52.0),
            wall_max: Vec4::new(53.0, 54.0, 55.0, 56.0),
            particle_radius: 21.0,
            support_radius: 22.0,
            particle_mass: 23.0,
            rest_density: 24.0,
            viscosity: 25.0,
            omega: 26.0,
            warm_start: 28.0,
            gradient_correction: 29.0,
            error_measure: 30,
            fluid_count: 33,
            boundary_count: 34,
            inv_cell_size: 35.0,
            kernel_k: 36.0,
            kernel_l: 37.0,
            method: 38,
            equation: 39,
            stiffness: 40.0,
            sound_speed: 41.0,
            boundary_psi: 42.0,
            kernel_shape: 43,
            shifting: 44.0,
            shift_min_density: 45.0,
            interior_lo: 46.0,
            interior_hi: 47.0,
            laplacian_factor: 48.0,
            expand_at_walls: 57,
            eddy_length2: 58.0,
        },
        [
            gravity,
            grid_origin,
            grid_dims,
            domain_min,
            domain_max,
            wall_min,
            wall_max,
            particle_radius,
            support_radius,
            particle_mass,
            rest_density,
            viscosity,
            omega,
            warm_start,
            gradient_correction,
            error_measure,
            fluid_count,
            boundary_count,
            inv_cell_size,
            kernel_k,
            kernel_l,
            method,
            equation,
            stiffness,
            sound_speed,
            boundary_psi,
            kernel_shape,
            shifting,
            shift_min_density,
            interior_lo,
            interior_hi,
            laplacian_factor,
            expand_at_walls,
            eddy_length2,
        ]
    );
    check_uniform!(
        &module,
        "StepUniform",
        wgsph::gpu::iisph::StepUniform {
            dt: 1.0,
            sub_dt: 2.0,
            tiny: 3.0,
            finish: 4,
            inv_dt: 5.0,
            eta: 6.0,
            min_iterations: 7,
            compression_rate: 8.0,
            expansion_rate: 9.0,
            exchange: 10,
        },
        [
            dt,
            sub_dt,
            tiny,
            finish,
            inv_dt,
            eta,
            min_iterations,
            compression_rate,
            expansion_rate,
            exchange
        ]
    );
    check_uniform!(
        &module,
        "ScanLevel",
        wgsph::gpu::iisph::ScanLevel {
            count: 1,
            offset: 2,
            sums: 3,
        },
        [count, offset, sums]
    );
}

/// The default of the WGSL override `name` in `module`.
fn override_default(module: &naga::Module, name: &str) -> naga::Literal {
    let (_, o) = module
        .overrides
        .iter()
        .find(|(_, o)| o.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("override {name} missing in common.wgsl"));
    match module.global_expressions[o.init.expect("a default")] {
        naga::Expression::Literal(l) => l,
        ref e => panic!("{name} is not a literal: {e:?}"),
    }
}

/// The value of the WGSL constant `name` in `module`, as u32 or f32 bits.
fn constant(module: &naga::Module, name: &str) -> naga::Literal {
    let (_, c) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("constant {name} missing in common.wgsl"));
    match module.global_expressions[c.init] {
        naga::Expression::Literal(l) => l,
        ref e => panic!("{name} is not a literal: {e:?}"),
    }
}

/// Every constant the host and the shaders share has one value: the `info` slots, the
/// reduction width, the interior density of the gradient moment.
#[test]
fn shared_constants_match_their_rust_twins() {
    let module = parse(&common(), "common");
    // The `info` slots are generated from one Rust list: each is its index there.
    for (slot, (name, _)) in wgsph::gpu::iisph::INFO_SLOTS.iter().enumerate() {
        assert_eq!(
            constant(&module, name),
            naga::Literal::U32(slot as u32),
            "{name}"
        );
    }
    assert_eq!(
        wgsph::gpu::info::INFO_LIVE,
        wgsph::gpu::iisph::INFO_SLOTS.len() - 1,
        "INFO_LIVE is the last slot"
    );
    assert_eq!(
        constant(&module, "RED_WG"),
        naga::Literal::U32(wgsph::gpu::iisph::RED_WG)
    );
    // The CPU's copy of the reduction order (`reduction::sum`) has the shader's lane count.
    let lanes = include_str!("../shaders/helpers/workgroup_sum.wgsl");
    assert!(
        lanes.contains(&format!(
            "const RED_LANES: u32 = {}u;",
            wgsph::reduction::RED_LANES
        )),
        "RED_LANES differs between reduction.rs and workgroup_sum.wgsl"
    );
    assert_eq!(
        constant(&module, "INTERIOR_DENSITY"),
        naga::Literal::F32(wgsph::kernel::INTERIOR_DENSITY)
    );
    // The neighbour lists' capacities size their buffers on the host.
    for (name, capacity) in [
        ("LIST_FF", wgsph::gpu::iisph::LIST_FF),
        ("LIST_FW", wgsph::gpu::iisph::LIST_FW),
        ("LIST_WF", wgsph::gpu::iisph::LIST_WF),
    ] {
        assert_eq!(
            override_default(&module, name),
            naga::Literal::U32(capacity),
            "{name}"
        );
    }
    // The subgroup scan's block size, by which the host sizes its dispatches.
    let family = wgsph::gpu::neighbours::SCAN_LANES;
    let scan = parse(&family.source(), family.name);
    assert_eq!(
        constant(&scan, "SCAN_BLOCK"),
        naga::Literal::U32(wgsph::gpu::neighbours::SCAN_BLOCK)
    );
}
