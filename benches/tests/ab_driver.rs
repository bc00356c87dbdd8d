//! The driver of `cargo xtask ab` (`xtask/templates/ab-driver.rs.in`) builds against the workspace,
//! with both of its sides the working tree's crates, and says the results are the same where
//! they are: the closed and the open loop of the core search give the same bits, and so do two
//! deciders of one fixture.

extern crate pmcts_benches as base_benches;
extern crate pmcts_benches as new_benches;
extern crate pmcts_core as base_core;
extern crate pmcts_core as new_core;
extern crate pmcts_motion as base_motion;
extern crate pmcts_motion as new_motion;
extern crate pmcts_sim as base_sim;
extern crate pmcts_sim as new_sim;

include!("../../xtask/templates/ab-driver.rs.in");

core!(base, base_benches, base_core, closed_loop);
core!(new, new_benches, new_core, new);
decision!(decision_base, base_benches, base_sim, base_motion);
decision!(decision_new, new_benches, new_sim, new_motion);

#[test]
fn the_core_searchs_two_loops_give_the_same_results_in_every_unit() {
    let comparison = compare(4, 1, base::unit(), new::unit());
    // The first unit, and (1 + 4) pairs of bursts of at least one unit each.
    assert!(comparison.units >= 6, "{} units", comparison.units);
    assert_eq!(comparison.same, comparison.units);
    assert!(comparison.base_seconds > 0.0 && comparison.new_seconds > 0.0);
    let [median, low, high] = comparison.ratio;
    assert!(low <= median && median <= high);
}

#[test]
fn two_deciders_of_one_fixture_give_the_same_choices() {
    let comparison = compare(2, 0, decision_base::unit(), decision_new::unit());
    assert!(comparison.units >= 3);
    assert_eq!(comparison.same, comparison.units);
}

#[test]
fn the_digest_sees_a_different_result() {
    let mut calls = 0u64;
    let drifting: Box<dyn FnMut() -> u64> = Box::new(move || {
        calls += 1;
        digest(Some(0), [(calls, &[1.0][..])].into_iter())
    });
    let steady: Box<dyn FnMut() -> u64> =
        Box::new(|| digest(Some(0), [(1, &[1.0][..])].into_iter()));
    let comparison = compare(2, 0, steady, drifting);
    // Only the first unit of each side saw one visit.
    assert_eq!(
        comparison.same, 1,
        "{} of {} the same",
        comparison.same, comparison.units
    );
}
