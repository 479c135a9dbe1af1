//! Every composed shader parses and validates with naga, and each WGSL uniform struct has the
//! size and member offsets of its Rust twin. Needs no adapter.

use naga::valid::{Capabilities, GlobalUse, ValidationFlags, Validator};
use wgsph::gpu::shaders::{Access, Family, COMMON, FAMILIES, STORAGE_BUFFERS};

fn parse(source: &str, name: &str) -> naga::Module {
    naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)))
}

fn validate(family: &Family) -> (naga::Module, naga::valid::ModuleInfo, String) {
    let source = family.source();
    let module = parse(&source, family.name);
    let info = Validator::new(ValidationFlags::all(), Capabilities::default())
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

macro_rules! offset_of_all {
    ($t:ty, [$($field:ident),*]) => {
        vec![$((stringify!($field).to_string(), std::mem::offset_of!($t, $field) as u32)),*]
    };
}

#[test]
fn wgsl_structs_match_their_rust_twins() {
    let module = parse(COMMON, "common");
    let (size, members) = layout(&module, "Params");
    assert_eq!(size as usize, std::mem::size_of::<wgsph::Params>());
    let rust = offset_of_all!(
        wgsph::Params,
        [
            gravity,
            grid_origin,
            grid_dims,
            domain_min,
            domain_max,
            particle_radius,
            support_radius,
            particle_mass,
            rest_density,
            viscosity,
            omega,
            max_density_error,
            warm_start,
            gradient_correction,
            error_measure,
            min_iterations,
            max_iterations,
            fluid_count,
            boundary_count,
            inv_cell_size,
            kernel_k,
            kernel_l,
            method,
            equation,
            stiffness,
            sound_speed,
            boundary_psi
        ]
    );
    for (name, offset) in &rust {
        let wgsl = members
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("Params.{name} missing in WGSL"));
        assert_eq!(wgsl.1, *offset, "Params.{name}");
    }
    // The padding members are the only ones without a Rust name.
    assert_eq!(members.len(), rust.len() + 2);

    let (size, members) = layout(&module, "StepUniform");
    assert_eq!(
        size as usize,
        std::mem::size_of::<wgsph::gpu::iisph::StepUniform>()
    );
    let rust = offset_of_all!(
        wgsph::gpu::iisph::StepUniform,
        [dt, sub_dt, tiny, finish, inv_dt, eta]
    );
    // Then two padding words.
    assert_eq!(members[..rust.len()], rust[..]);
    assert_eq!(members.len(), rust.len() + 2);

    let (size, members) = layout(&module, "ScanLevel");
    assert_eq!(
        size as usize,
        std::mem::size_of::<wgsph::gpu::iisph::ScanLevel>()
    );
    let rust = offset_of_all!(wgsph::gpu::iisph::ScanLevel, [count, offset, sums, _pad]);
    assert_eq!(members, rust);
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
    let module = parse(COMMON, "common");
    for (name, slot) in wgsph::gpu::iisph::INFO_SLOTS {
        assert_eq!(
            constant(&module, name),
            naga::Literal::U32(slot as u32),
            "{name}"
        );
    }
    assert_eq!(
        constant(&module, "INFO_INTERIOR"),
        naga::Literal::U32(wgsph::gpu::iisph::INFO_SLOTS.len() as u32 - 1),
        "INFO_INTERIOR is the last slot"
    );
    assert_eq!(
        constant(&module, "RED_WG"),
        naga::Literal::U32(wgsph::gpu::iisph::RED_WG)
    );
    assert_eq!(
        constant(&module, "INTERIOR_DENSITY"),
        naga::Literal::F32(wgsph::kernel::INTERIOR_DENSITY)
    );
}
