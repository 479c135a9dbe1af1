//! The commands around a run: `mesh`, `validate`, `sweep`, `bench`.

use std::io::IsTerminal;
use std::path::PathBuf;

use wgsph::export::RunFolder;
use wgsph::{Scene, Simulation};

use crate::args::{BenchArgs, Case, MeshArgs, PreviewArgs, ValidateArgs};
use crate::backend_of;

pub(crate) fn mesh(args: MeshArgs) -> wgsph::Result<()> {
    let (frames, _) = wgsph::mesh::run_frames(&args.run);
    let count = frames
        .iter()
        .filter(|f| args.frames.is_none_or(|(a, b)| (a..=b).contains(*f)))
        .count();
    let show = std::io::stderr().is_terminal() && !args.quiet;
    let bar = indicatif::ProgressBar::new(count as u64);
    if show {
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:30.cyan/blue} {pos}/{len} frames [{elapsed_precise}, ~{eta} left]",
            )
            .expect("valid template"),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let made = wgsph::mesh::mesh_run(
        &args.run,
        args.frames,
        args.format,
        None,
        args.overwrite,
        &|| bar.inc(1),
    )?;
    bar.finish_and_clear();
    let triangles: usize = made.iter().map(|m| m.triangles).sum();
    tell!(
        "wgsph: {} meshes ({} triangles in all) in {}",
        made.len(),
        triangles,
        args.run.join("meshes").display()
    );
    Ok(())
}

pub(crate) fn validate(args: ValidateArgs) -> wgsph::Result<()> {
    let Case::Lobovsky = args.case;
    let mut scene = Scene::load("lobovsky")?;
    if let Some(r) = args.particle_radius {
        scene.physics.particle_radius = r;
    }
    if let Some(l) = args.lattice {
        scene.physics.lattice = l;
    }
    if let Some(a) = args.shifting {
        scene.solver.shifting = a;
    }
    if args.dt.is_some() {
        scene.time.dt = args.dt;
    }
    if let Some(c) = args.cfl {
        scene.time.cfl = c;
    }
    if let Some(nu) = args.viscosity {
        scene.physics.viscosity = nu;
    }
    if let Some(cs) = args.smagorinsky {
        scene.physics.smagorinsky = cs;
    }
    scene.validate("lobovsky (with command-line overrides)")?;
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("out").join("validate-lobovsky"));
    let root = RunFolder::create(&out, args.overwrite)?;
    let folder = RunFolder::create(&root.root.join("run"), args.overwrite)?;
    let r = scene.physics.particle_radius;
    // What moves the wall pressure's mean and noise (`docs/wall-pressure.md`), named in the report.
    let eddy = match scene.physics.smagorinsky {
        cs if cs > 0.0 => format!(", the Smagorinsky eddy viscosity at C_s = {cs}"),
        _ => String::new(),
    };
    let settings = format!(
        "the {} lattice, ν = {} m²/s{eddy}, shifting {}, {}",
        scene.physics.lattice.name(),
        scene.physics.viscosity,
        scene.solver.shifting,
        match scene.time.dt {
            Some(dt) => format!("a fixed Δt of {dt} s"),
            None => format!("the adaptive Δt at CFL {}", scene.time.cfl),
        }
    );
    let mut sim = Simulation::new(scene, backend_of(args.backend))?;
    tell!(
        "wgsph: validating against Lobovsky et al. 2014: {} fluid particles, r = {r} m, to t = {} s",
        sim.solver.fluid_count(),
        sim.scene.time.end
    );
    let summary = sim.run(Some(&folder), &mut |_| {})?;
    let probes = folder.root.join("probes.csv");
    let text = std::fs::read_to_string(&probes).map_err(|e| wgsph::Error::Output {
        path: probes.clone(),
        message: e.to_string(),
    })?;
    let (rows, traces) = wgsph::validate::compare(&text)?;
    let note = format!(
        "`wgsph validate lobovsky` at r = {r} m on the {} path ({settings}): {} fluid particles, {} steps, {:.1} wall seconds.",
        summary.backend, summary.fluid_particles, summary.steps, summary.wall_seconds
    );
    wgsph::validate::write(&root.root, &rows, &traces, &note)?;
    for row in &rows {
        say!(
            "{:<3} {:<60} simulation {:>8.4}  experiment {:>8.4}  difference {:+.4}{}",
            row.probe,
            row.metric,
            row.simulation,
            row.experiment,
            row.difference,
            match row.passes() {
                Some(true) => "  pass",
                Some(false) => "  FAIL",
                None => "",
            }
        );
    }
    tell!(
        "validation.csv, validation.md and validation.png are in {}",
        root.root.display()
    );
    // A row outside its bound fails the command, so that scripts and CI can rely on it.
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| r.passes() == Some(false))
        .map(|r| format!("{} {} ({:+.4})", r.probe, r.metric, r.difference))
        .collect();
    if failed.is_empty() {
        Ok(())
    } else {
        Err(wgsph::Error::Unsupported(format!(
            "validation failed: {} of {} bounded rows outside their bounds: {}",
            failed.len(),
            rows.iter().filter(|r| r.bound.is_some()).count(),
            failed.join("; ")
        )))
    }
}

pub(crate) fn bench(args: BenchArgs) -> wgsph::Result<()> {
    let mut scene = Scene::load(&args.scene)?;
    if let Some(eta) = args.eta {
        scene.solver.max_density_error = eta;
    }
    if let Some(n) = args.iterations {
        scene.solver.min_iterations = n;
        scene.solver.max_iterations = n;
    }
    scene.validate(&scene.name.clone())?;
    let sizes: Vec<Option<usize>> = if args.particles.is_empty() {
        vec![None]
    } else {
        args.particles.iter().map(|&n| Some(n)).collect()
    };
    let mut rows = Vec::new();
    for size in sizes {
        let mut s = scene.clone();
        if let Some(n) = size {
            s.physics.particle_radius = wgsph::bench::radius_for(&scene, n);
        }
        let mut timed = Vec::new();
        for &b in &args.backend {
            timed.push(wgsph::bench::Timed::new(
                &s,
                backend_of(b),
                args.from,
                args.warmup,
            )?);
        }
        for _ in 0..args.rounds {
            for t in &mut timed {
                t.round(args.steps)?;
            }
        }
        for t in timed {
            let row = t.finish()?;
            if args.json {
                say!("{}", serde_json::to_string(&row).expect("row serialises"));
            } else {
                tell!(
                    "{} on {}: {} particles, {:.2} ms/step",
                    row.backend,
                    row.device,
                    row.fluid_particles,
                    row.ms_per_step
                );
            }
            rows.push(row);
        }
    }
    if !args.json {
        say!(
            "scene '{}', eta {} %, {} timed steps after {} warm-up steps{}{}\n",
            scene.name,
            100.0 * scene.solver.max_density_error,
            args.steps * args.rounds,
            args.warmup,
            if args.from > 0.0 {
                format!(" from t = {} s", args.from)
            } else {
                String::new()
            },
            if args.rounds > 1 {
                format!(
                    ", in {} rounds of {} taken in turn",
                    args.rounds, args.steps
                )
            } else {
                String::new()
            }
        );
        say_raw!("{}", wgsph::bench::table(&rows));
        say_raw!("{}", wgsph::bench::ratio_lines(&rows));
        say_raw!("{}", wgsph::bench::stage_table(&rows));
    }
    Ok(())
}

/// `wgsph preview`: the scene set up, not simulated; a probe that would read nothing is said,
/// not refused, so that the image shows where it is.
pub(crate) fn preview(args: PreviewArgs) -> wgsph::Result<()> {
    let mut scene = Scene::load(&args.scene)?;
    if let Some(r) = args.particle_radius {
        scene.physics.particle_radius = r;
    }
    scene.validate(&format!("{} (with command-line overrides)", scene.name))?;
    let threads = rayon::current_num_threads();
    let estimate = wgsph::footprint::Footprint::of(&scene, threads);
    tell!(
        "wgsph: {}",
        estimate.describe(wgsph::footprint::available_memory(), false, threads)
    );
    let sampled = wgsph::sampling::sample(&scene);
    if let Some(problem) = wgsph::sampling::probe_problem(&scene, &sampled.sdfs) {
        tell!("warning: {problem}");
    }
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{}-preview.png", scene.name)));
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| wgsph::Error::Output {
            path: dir.to_path_buf(),
            message: format!("cannot be created ({e}): choose a writable --out"),
        })?;
    }
    let (rgb, w, h) = wgsph::export::preview::render(&scene, &sampled);
    wgsph::export::png::write(&out, &rgb, w, h)?;
    say!(
        "Preview of '{}': {} fluid + {} wall particles, {} probes, in {}.",
        scene.name,
        sampled.fluid_positions.len(),
        sampled.boundary_positions.len(),
        scene.probe.len(),
        out.display()
    );
    Ok(())
}
