//! The short-range list is exact at the end of every accepted step of the
//! default method (multirate) on the paper scene: before stop 27, 8 of the
//! 349 macro steps of this run ended with an in-range pair (down to a
//! 58 nm gap, inside the van der Waals range) missing from the frozen list,
//! because a macro step may move each unknown by half the skin
//! (docs/DESIGN.md §17, "Stop 27").

use capfilm::scene::Scene;
use capfilm_studies::performance::neighbors::short_list_at_step_ends;

#[test]
fn the_default_methods_list_is_exact_at_every_step_end() {
    let r = Scene::from_toml_with_sets(
        capfilm::scene::DEFAULT_SCENE,
        "the embedded default scene",
        &["output.t_end_s=1e-5".to_string()],
    )
    .unwrap()
    .resolve()
    .unwrap();
    let e = short_list_at_step_ends(&r).unwrap();
    assert!(e.steps > 100, "{} steps", e.steps);
    assert_eq!(
        e.missing, 0,
        "{} of {} steps ended with {} in-range pairs missing (smallest gap {:e} m)",
        e.steps_with_missing, e.steps, e.missing, e.smallest_missing_gap_m
    );
}
