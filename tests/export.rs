//! Frames and plots: third-party readers load the VTK and PLY frames with the simulator's
//! values, PNG frames show the fluid, and attributes can be left out (resume: `resume.rs`).

use std::path::Path;

mod common;
use common::{reader, temp_dir, Case, TINY};

/// What the simulator holds, for the readers: per particle x y z vx vy vz density pressure as
/// little-endian f32, in id order, in `dir/reference.bin`.
fn write_reference(dir: &Path, snap: &wgsph::Snapshot) -> std::path::PathBuf {
    let mut reference = Vec::with_capacity(snap.positions.len() * 32);
    for i in 0..snap.positions.len() {
        let (x, v) = (snap.positions[i], snap.velocities[i]);
        for f in [
            x.x,
            x.y,
            x.z,
            v.x,
            v.y,
            v.z,
            snap.densities[i],
            snap.pressures[i],
        ] {
            reference.extend_from_slice(&f.to_le_bytes());
        }
    }
    let path = dir.join("reference.bin");
    std::fs::write(&path, reference).unwrap();
    path
}

/// Simulates `text` on the CPU path into `DIR/run` of a fresh folder: (the folder, the run, the
/// state it ended with, which is its last frame's, and that state written for the readers).
fn simulate(
    name: &str,
    text: &str,
) -> (
    std::path::PathBuf,
    std::path::PathBuf,
    wgsph::Snapshot,
    std::path::PathBuf,
) {
    let dir = temp_dir(name);
    let out = dir.join("run");
    let folder = wgsph::export::RunFolder::create(&out, false).unwrap();
    let mut sim = wgsph::Simulation::new(common::scene(text), wgsph::Backend::Cpu).unwrap();
    sim.run(Some(&folder), &mut |_| {}).unwrap();
    let snap = sim.solver.snapshot().unwrap();
    let reference = write_reference(&dir, &snap);
    (dir, out, snap, reference)
}

#[test]
fn independent_readers_load_vtk_and_ply_frames_with_the_simulators_values() {
    let (dir, out, snap, ref_path) = simulate("export-readers", TINY);
    let n = snap.positions.len();
    if !common::have_readers() {
        return;
    }
    let frames = out.join("frames").display().to_string();
    let args = [
        frames,
        "5".into(),
        ref_path.display().to_string(),
        n.to_string(),
    ];
    let (ok, text) = reader("check_frames.py", &args);
    assert!(ok, "third-party readers disagree:\n{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// bgeo frames read back bit-equal through a reader written from the format's description
/// (`tests/readers/read_bgeo.py`, Python's standard library only), with Houdini's attribute
/// names (`v`, `pscale`, `id`) and density and pressure.
#[test]
fn bgeo_frames_read_back_bit_equal_with_houdinis_names() {
    let text = TINY.replace(
        r#"formats = ["ply", "vtk", "png"]"#,
        r#"formats = ["bgeo"]"#,
    );
    let radius = common::scene(&text).physics.particle_radius as f32;
    let (dir, out, snap, ref_path) = simulate("export-bgeo", &text);
    let n = snap.positions.len();
    let bgeo = out.join("frames/frame_00005.bgeo").display().to_string();
    let args = [
        bgeo,
        ref_path.display().to_string(),
        n.to_string(),
        format!("{radius:e}"),
    ];
    let (ok, text) = reader("read_bgeo.py", &args);
    assert!(ok, "the bgeo reader disagrees:\n{text}");

    // splashsurf_lib's own bgeo reader (written for SPlisHSPlasH's files): the same points,
    // attributes and values.
    use splashsurf_lib::io::bgeo_format::{load_bgeo_file, AttributeStorage};
    let file = load_bgeo_file(out.join("frames/frame_00005.bgeo")).unwrap();
    let AttributeStorage::Vector(3, p) = &file.positions else {
        panic!("positions are not a 3-vector attribute")
    };
    let names: Vec<&str> = file
        .attribute_data
        .iter()
        .map(|(n, _)| n.as_str())
        .collect();
    assert_eq!(names, ["v", "pscale", "id", "density", "pressure"]);
    let get = |name: &str| {
        &file
            .attribute_data
            .iter()
            .find(|(n, _)| n == name)
            .unwrap()
            .1
    };
    let (AttributeStorage::Vector(3, v), AttributeStorage::Int(id)) = (get("v"), get("id")) else {
        panic!("v is not a 3-vector or id not an int")
    };
    let (AttributeStorage::Float(rho), AttributeStorage::Float(pr), AttributeStorage::Float(ps)) =
        (get("density"), get("pressure"), get("pscale"))
    else {
        panic!("density, pressure and pscale are floats")
    };
    for i in 0..n {
        let (x, u) = (snap.positions[i], snap.velocities[i]);
        assert_eq!(&p[3 * i..3 * i + 3], &x.to_array(), "position {i}");
        assert_eq!(&v[3 * i..3 * i + 3], &u.to_array(), "velocity {i}");
        assert_eq!(id[i], i as i32);
        assert_eq!(
            (rho[i], pr[i], ps[i]),
            (snap.densities[i], snap.pressures[i], radius)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn png_frames_have_the_size_asked_for_and_show_the_fluid() {
    let case = Case::new("export-png", TINY);
    let (out, _) = case.run("run", &[]);
    for k in [0, 5] {
        let (rgb, w, h) =
            wgsph::export::png::read(&out.join(format!("frames/frame_{k:05}.png"))).unwrap();
        assert_eq!((w, h), (320, 180));
        // The background and the box edges are grey; the fluid is coloured (viridis). Count
        // coloured pixels left of the colour bar.
        let coloured = (0..h as usize)
            .flat_map(|y| (0..(w as usize * 4 / 5)).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let p = &rgb[3 * (y * w as usize + x)..3 * (y * w as usize + x) + 3];
                p.iter().max().unwrap() - p.iter().min().unwrap() > 40
            })
            .count();
        let fraction = coloured as f64 / (w as f64 * 0.8 * h as f64);
        eprintln!("frame {k}: {:.1} % of the image is fluid", 100.0 * fraction);
        assert!(fraction > 0.01, "frame {k} looks blank ({fraction})");
    }
    let (_, w, h) = wgsph::export::png::read(&out.join("contact_sheet.png")).unwrap();
    assert!(w > 320 && h > 80, "contact sheet {w} x {h}");
    let (_, w, h) = wgsph::export::png::read(&out.join("plots.png")).unwrap();
    assert_eq!((w, h), (1200, 800));
}

#[test]
fn attributes_can_be_left_out_of_frames() {
    let case = Case::new("export-attrs", TINY);
    let args = [
        "--format",
        "ply,vtk",
        "--attributes",
        "pressure",
        "--end-time",
        "0.02",
    ];
    let (out, _) = case.run("run", &args);
    let ply = std::fs::read(out.join("frames/frame_00001.ply")).unwrap();
    let header =
        String::from_utf8_lossy(&ply[..ply.windows(10).position(|w| w == b"end_header").unwrap()]);
    assert!(
        header.contains("property float pressure")
            && !header.contains("vx")
            && !header.contains(" id"),
        "{header}"
    );
    let vtk = std::fs::read(out.join("frames/frame_00001.vtk")).unwrap();
    let text = String::from_utf8_lossy(&vtk);
    assert!(
        text.contains("SCALARS pressure")
            && !text.contains("velocity")
            && !text.contains("SCALARS density")
    );
    assert!(!out.join("frames/frame_00001.png").exists());
}
