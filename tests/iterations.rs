//! IISPH iteration counts on the double dam break against the published solver's range
//! (VALIDATION.md: SPlisHSPlasH 2.19 takes 2.8 mean / 8 max iterations at η = 0.1 % and
//! 8.5 / 22 at 0.01 %; a new implementation far above ~12 mean is suspect).

use wgsph::scene::ErrorMeasure;
use wgsph::{Backend, Scene, Simulation};

fn mean_iterations(measure: ErrorMeasure, eta: f64) -> f64 {
    let mut scene = Scene::preset("double-dam-break").unwrap();
    scene.solver.max_density_error = eta;
    scene.solver.error_measure = measure;
    let mut sim = Simulation::new(scene, Backend::Cpu).unwrap();
    let summary = sim.run(None, &mut |_| {}).unwrap();
    println!(
        "{measure:?}, η = {eta}: {:.2} mean / {} max iterations, mean density error {:.4} %",
        summary.iterations_mean,
        summary.iterations_max,
        100.0 * summary.density_error_mean
    );
    assert_eq!(summary.iteration_cap_hits, 0);
    assert!(summary.density_error_mean <= eta);
    summary.iterations_mean
}

#[test]
fn double_dam_break_iterations_are_in_the_published_range() {
    let compression = mean_iterations(ErrorMeasure::Compression, 0.001);
    let signed = mean_iterations(ErrorMeasure::Signed, 0.001);
    let tight = mean_iterations(ErrorMeasure::Compression, 0.0001);
    // No solve takes fewer than `min_iterations` (2), so the range's floor can never fail and
    // is not asserted: fewer iterations at the same η are better. What is asserted is that
    // none is slower than the published range, and (`volume.rs`) that the density the
    // positions give is within η.
    assert!(compression <= 12.0, "compression: {compression}");
    assert!(signed <= 12.0, "signed: {signed}");
    assert!(tight <= 12.0, "compression at η = 0.01 %: {tight}");
    // Letting expansion cancel compression can only stop sooner; a tighter η needs more.
    assert!(signed <= compression && compression < tight);
}
