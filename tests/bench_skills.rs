//! `bench skills` in small: the skills the benchmark holds at its target run from a
//! few randomised starts (seeds the benchmark's default `0..19` does not use) and must
//! succeed, judged by the perceived state; an unknown skill is refused by name.

use cogent::bench::skills::{measure, run_one};

/// Skills held to the target in CI, with their seeds (outside the bench's `0..19`).
const HELD: [(&str, [u64; 2]); 3] = [
    ("NavigateKitchen", [1001, 1002]),
    ("TurnOnSinkFaucet", [1001, 1002]),
    ("CloseDrawer", [1001, 1002]),
];

#[test]
fn the_held_skills_succeed_from_fresh_randomised_starts() {
    for (skill, seeds) in HELD {
        for seed in seeds {
            let r = run_one(skill, Some(seed)).unwrap_or_else(|e| panic!("{skill} {seed}: {e}"));
            assert!(r.success, "{skill} seed {seed}: {}", r.why);
            assert!(r.sim_s > 0.5, "{skill} seed {seed}: ran for {} s only", r.sim_s);
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_run_and_figures_count_runs() {
    let a = run_one("NavigateKitchen", Some(1003)).unwrap_or_else(|e| panic!("{e}"));
    let b = run_one("NavigateKitchen", Some(1003)).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(a, b);
    let f = measure(1004, 1004, Some("NavigateKitchen")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(f.len(), 1);
    assert_eq!((f[0].skill.as_str(), f[0].runs), ("NavigateKitchen", 1));
    assert!(f[0].median_sim_s > 0.5 && f[0].nominal_sim_s > 0.5, "{f:?}");
    let e = run_one("Juggle", Some(1)).err().unwrap_or_default();
    assert!(e.contains("Juggle"), "{e}");
}

/// CloseDoor on the oven (every seed that is 2 modulo 4): its bottom-hinged door, fallen open
/// to its stop, is lifted shut by the fingertips from below, judged by the perceived angle.
#[test]
fn the_oven_door_fallen_open_is_lifted_shut() {
    for seed in [1002, 1006] {
        let r = run_one("CloseDoor", Some(seed)).unwrap_or_else(|e| panic!("{seed}: {e}"));
        assert!(r.success, "CloseDoor seed {seed}: {}", r.why);
    }
}
