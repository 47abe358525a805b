//! The whole system on the first 25 s of the default scenario (initialisation, a passer-by,
//! a total occlusion): a pose at every frame, vision and assistance within the bars of
//! issue 9, no corrupted vision pose accepted, vision back within 1 s of each occlusion.

use relais::replay::{default_scenario, run, ReplayOptions, Summary};
use relais_supply_fsm::Transition;

#[test]
fn first_25_seconds_of_the_default_scenario() {
    let files = default_scenario().unwrap();
    let options = ReplayOptions {
        duration_s: Some(25.0),
        ..ReplayOptions::default()
    };
    let replay = run(files, &options).unwrap();
    let s = &replay.summary;
    eprintln!("{s:#?}");
    assert_eq!(s.frames, 250);
    assert_eq!(
        s.first_pose,
        Some(0),
        "the scripted user's alignment initialises at once"
    );
    assert_eq!(s.availability, 1.0);
    // Vision: thesis 2.31 px; the aim is 1 px.
    assert!(s.vision_px.mean <= 1.0, "vision {} px", s.vision_px.mean);
    // Assistance with GP correction and online R_GW: ≤ 25 px and ≤ 1 m.
    assert!(
        s.assistance_px.n > 20,
        "the occlusions hand over to the assistance"
    );
    assert!(
        s.assistance_px.mean <= 25.0,
        "assistance {} px",
        s.assistance_px.mean
    );
    assert!(
        s.assistance_m.mean <= 1.0,
        "assistance {} m",
        s.assistance_m.mean
    );
    assert_eq!(s.false_acceptances, 0);
    // Both occlusions break vision and vision comes back within 1 s of their end.
    let occlusions: Vec<_> = s.recoveries.iter().filter(|r| r.span.1 <= 25.0).collect();
    assert_eq!(occlusions.len(), 2);
    for r in occlusions {
        assert!(r.lost, "{r:?}");
        let back = r.back_after_s.expect("vision comes back");
        assert!(back <= 1.0, "{r:?}");
    }
    let reinits = s
        .transitions
        .iter()
        .filter(|t| t.3 == Transition::ReinitSucceeded.name())
        .count();
    assert_eq!(reinits, 2);
}

/// The default scenario with a walk 1.7× faster (42 m in 60 s): the assistance drifts
/// further during the occlusions, the façade's windows look alike, and still no
/// corrupted pose is accepted and vision comes back after every event.
#[test]
fn a_faster_walk_recovers_from_every_event_without_false_acceptance() {
    let mut scenario = default_scenario().unwrap().scenario;
    scenario.trajectory.periods = [44.0, 31.0];
    let s = &replay_generated(&scenario, "fast-walk");
    assert_eq!(s.availability, 1.0);
    assert_eq!(s.false_acceptances, 0);
    assert!(s.vision_px.mean <= 1.0, "vision {} px", s.vision_px.mean);
    for r in &s.recoveries {
        let back = r.back_after_s.expect("vision comes back");
        assert!(back <= 1.0, "{r:?}");
    }
    assert!(
        s.assistance_m.mean <= 1.5,
        "assistance {} m",
        s.assistance_m.mean
    );
}

/// Scenario seed 5, whose assistance is 74 px off when the total occlusion ends: the
/// re-initialisation must find the façade bay the points are on, not the look-alike
/// next one (with 50 px zones it locked onto that, 3.75 m off, and 69 corrupted vision
/// poses were accepted in these 30 s).
#[test]
fn reinitialisation_after_a_long_drift_is_not_fooled_by_the_next_bay() {
    let scenario = relais_sim::Scenario::default_with(5, 30.0).unwrap();
    let s = &replay_generated(&scenario, "seed5");
    assert_eq!(s.availability, 1.0);
    assert_eq!(s.false_acceptances, 0, "{:?}", s.transitions);
    assert!(s.vision_px.mean <= 1.0, "vision {} px", s.vision_px.mean);
    let reinits = s
        .transitions
        .iter()
        .filter(|t| t.3 == Transition::ReinitSucceeded.name())
        .count();
    assert!(reinits >= 2, "{:?}", s.transitions);
}

/// Scenario seed 2 with the faster walk: the assistance is a façade bay off when the
/// total occlusion ends, and the re-initialisation's homography maps the reference view
/// onto the next bay. Its shift by the model's own spacing that more model points bear out
/// puts it back (`Vision::best_lattice_shift`); without it the pose on the next bay was
/// accepted at 23.0 s, and in 60 s 123 corrupted vision poses.
#[test]
fn a_reinitialisation_onto_the_next_bay_is_shifted_back() {
    recovers_on_walk(2, [44.0, 31.0], &ReplayOptions::default());
}

/// The same check on seed 1's faster walk with re-initialisation zones of 50 px, narrower
/// than the assistance's error after the total occlusion: the zones hold the next bay's
/// corners more than the points' own, and the lattice shift and the model-support check
/// still accept no corrupted pose (with the zones alone, 65 in these 30 s, 346 in 60 s).
#[test]
fn narrow_reinitialisation_zones_are_not_fooled_by_the_next_bay() {
    let mut options = ReplayOptions::default();
    options.settings.reinit_zone_px = 50.0;
    recovers_on_walk(1, [44.0, 31.0], &options);
}

/// Seed 6 walked 3.5× faster (periods 23, 13 s): during the partial occlusion a shift of
/// the re-initialised pose by half a window put every model point on a T-junction of the
/// window frames, a corner too, and was taken; the model's descriptors tell the junctions
/// from the crosses (without them, 429 corrupted vision poses in 60 s).
#[test]
fn a_pose_half_a_window_off_is_told_by_the_model_descriptors() {
    recovers_on_walk(6, [23.0, 13.0], &ReplayOptions::default());
}

/// The default seed walked 5× faster (periods 16, 9.4 s): the re-initialisation's reference
/// view, taken in the partial occlusion, holds 9 points, below the validation's 10, and its
/// right poses were refused for 5 s although they confirmed 20 of 20 model points. Solved
/// again from every point the pose confirms, vision is back before the occlusion ends.
#[test]
fn a_reference_of_few_points_is_completed_from_the_model() {
    recovers_on_walk(2010, [16.0, 9.4], &ReplayOptions::default());
}

/// The first 30 s of scenario `seed` with the walk's `periods` (s), replayed with
/// `options`: no corrupted vision pose, vision back within 1 s of the end of every event,
/// the total occlusion's included.
fn recovers_on_walk(seed: u64, periods: [f64; 2], options: &ReplayOptions) {
    let mut scenario = relais_sim::Scenario::default_with(seed, 30.0).unwrap();
    scenario.trajectory.periods = periods;
    let tag = format!("seed{seed}-walk{}-{}", periods[0], periods[1]);
    let s = &replay_generated_with(&scenario, &tag, options);
    assert_eq!(s.availability, 1.0);
    assert_eq!(s.false_acceptances, 0, "{:?}", s.transitions);
    assert!(s.vision_px.mean <= 1.0, "vision {} px", s.vision_px.mean);
    let total = s.recoveries.iter().find(|r| r.event == "TotalOcclusion");
    assert!(total.is_some_and(|r| r.lost), "{:?}", s.recoveries);
    for r in s.recoveries.iter().filter(|r| r.span.1 <= 29.0) {
        let back = r.back_after_s.expect("vision comes back");
        assert!(back <= 1.0, "{r:?}");
    }
}

/// Generates `scenario` into a temporary directory named after `tag`, replays it with the
/// default options and returns the summary.
fn replay_generated(scenario: &relais_sim::Scenario, tag: &str) -> Summary {
    replay_generated_with(scenario, tag, &ReplayOptions::default())
}

/// [`replay_generated`] with `options`.
fn replay_generated_with(
    scenario: &relais_sim::Scenario,
    tag: &str,
    options: &ReplayOptions,
) -> Summary {
    let dir = std::env::temp_dir().join(format!("relais-{tag}-{}", std::process::id()));
    relais_sim::generate(scenario, &dir).unwrap();
    let files = relais_sim::ScenarioFiles::load(&dir).unwrap();
    let replay = run(files, options).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    replay.summary
}

/// Seed 2 walked 5× faster (periods 16, 9.4 s): after the abrupt motion the camera looks
/// at the façade 7–19° away from the reference view's direction, and each 75 px zone's
/// look-alike window corners make the descriptor matches ambiguous. Every try failed for
/// 8.5 s, also with the assistance only 5–12 px off; zones of 40 px, tried next in the same
/// frame (`Settings::reinit_narrow_zone_px`), find the pose within about a second of the
/// event (0.7 s with the SURF descriptor's plain normalisation, 1.0 s with its signed
/// square roots, in the full replay of `scripts/replay-seeds`).
#[test]
fn a_view_from_another_direction_is_reinitialised_in_narrower_zones() {
    let mut scenario = relais_sim::Scenario::default_with(2, 45.0).unwrap();
    scenario.trajectory.periods = [16.0, 9.4];
    let s = &replay_generated(&scenario, "seed2-walk16-9.4-45s");
    assert_eq!(s.false_acceptances, 0, "{:?}", s.transitions);
    let abrupt = s.recoveries.iter().find(|r| r.event == "AbruptMotion");
    let back = abrupt.and_then(|r| r.back_after_s);
    assert!(back.is_some_and(|b| b <= 1.5), "{:?}", s.recoveries);
}
