//! The guard paths, each forced (README, "Output": the guard counters in summary.json; the
//! run's closing warnings): a solve stopped at the iteration cap, a CFL step clamped at
//! dt_min, a step redone with half the Δt, and a particle brought back from outside the walls.
//! The non-finite guard is forced in `solver.rs`.

mod common;

use common::{summary, Case, TINY};

/// `TINY` with `section` (TOML) put before `[physics]`, and `time` appended to `[time]`.
fn tiny(section: &str, time: &str) -> String {
    TINY.replace("[physics]", &format!("{section}\n[physics]"))
        .replace("end = 0.1", &format!("end = 0.1\n{time}"))
}

/// A cap of one iteration: steps stop there before meeting η, are counted, and the run says
/// so at its end.
#[test]
fn a_solve_stopped_at_the_cap_is_counted_and_reported() {
    let case = Case::new(
        "guard-cap",
        &tiny("[solver]\nmin_iterations = 1\nmax_iterations = 1", ""),
    );
    let (out, stderr) = case.run("out", &[]);
    let s = summary(&out);
    eprintln!(
        "cap 1: {} of {} steps at the cap",
        s.iteration_cap_hits, s.steps
    );
    assert!(s.iteration_cap_hits > 0, "no step hit a cap of 1");
    assert!(
        stderr.contains(&format!(
            "warning: {} steps stopped at solver.max_iterations = 1",
            s.iteration_cap_hits
        )),
        "{stderr}"
    );
}

/// A CFL step below dt_min is clamped to it, counted, and reported.
#[test]
fn a_cfl_step_below_dt_min_is_clamped_and_reported() {
    let case = Case::new(
        "guard-dtmin",
        &tiny("", "cfl = 0.05\ndt_min = 0.004\ndt_max = 0.005"),
    );
    let (out, stderr) = case.run("out", &[]);
    let s = summary(&out);
    eprintln!(
        "dt_min 4 ms at CFL 0.05: {} of {} steps clamped, mean Δt {:.2} ms",
        s.dt_min_clamps,
        s.steps,
        1e3 * s.dt_mean
    );
    assert!(s.dt_min_clamps > 0, "no step clamped");
    assert!(s.dt_mean >= 0.004 - 1e-9, "Δt below dt_min: {}", s.dt_mean);
    assert!(
        stderr.contains(&format!(
            "warning: {} steps wanted a CFL time step below time.dt_min = 0.004 s",
            s.dt_min_clamps
        )),
        "{stderr}"
    );
}

/// A block thrown at 3 m/s with a fixed Δt of 10 ms would move three spacings in a step: the
/// step is redone with half the Δt until no particle moves more than one, and counted; the run
/// stays finite and inside its walls.
#[test]
fn a_step_that_moves_too_far_is_retried_with_half_the_dt() {
    let text = TINY
        .replace(
            "max = [0.06, 0.08, 0.03]",
            "max = [0.06, 0.08, 0.03]\nvelocity = [3.0, 0.0, 0.0]",
        )
        .replace("end = 0.1", "end = 0.05\ndt = 0.01")
        .replace("fps = 50", "fps = 20");
    let case = Case::new("guard-retry", &text);
    let (out, _) = case.run("out", &[]);
    let s = summary(&out);
    eprintln!(
        "3 m/s at Δt 10 ms: {} retries in {} steps, mean Δt {:.2} ms",
        s.step_retries,
        s.steps,
        1e3 * s.dt_mean
    );
    assert!(s.step_retries > 0, "no retry");
    assert!(
        s.dt_mean < 0.01,
        "every step took the full Δt: {}",
        s.dt_mean
    );
    assert_eq!(s.escaped_particles, 0);
}

/// A particle found outside the walls is brought back inside in one step, on both paths.
/// The wall contact does it (its v* reaches the wall plane within the step, whatever the
/// depth, so the step ends on the plane); the put-back behind it (`escaped`) then has nothing
/// left to do, and the test holds that too: neither guard may leave the particle outside.
#[test]
fn a_particle_outside_the_walls_is_brought_back_in_one_step() {
    let sc = common::scene(TINY);
    for on_gpu in [false, true] {
        let Some((mut s, params)) = common::solver(&sc, on_gpu) else {
            continue;
        };
        let mut state = s.state().unwrap();
        // Particle 0 sits in the corner; move it 3 spacings below the floor, falling.
        state.positions[0].y = -3.0 * params.spacing();
        state.velocities[0].y = -1.0;
        s.restore(&state).unwrap();
        let st = s.step(1.0).unwrap();
        let snap = s.snapshot().unwrap();
        eprintln!(
            "{}: {} wall contacts, {} put back, particle 0 now at {:?}, v {:?}",
            if on_gpu { "gpu" } else { "cpu" },
            st.wall_contacts,
            st.escaped,
            snap.positions[0],
            snap.velocities[0]
        );
        assert!(
            snap.positions
                .iter()
                .all(|x| x.cmpge(glam::Vec3::ZERO).all()
                    && x.cmple(glam::Vec3::new(0.2, 0.12, 0.03)).all()),
            "a particle is still outside"
        );
        assert!(
            snap.velocities[0].y >= 0.0,
            "still moving out: {:?}",
            snap.velocities[0]
        );
        assert_eq!(st.escaped, 0, "the contact should have brought it back");
    }
}
