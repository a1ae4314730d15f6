use super::*;

/// `GraspRuns` fed `steps` (`#` a grasp, `.` none): (longest, current).
fn runs(steps: &str) -> (u32, u32) {
    let mut r = GraspRuns::default();
    for c in steps.chars() {
        r.push(c == '#');
    }
    (r.longest(), r.current())
}

#[test]
fn grasp_runs_count_the_longest_and_the_last_run() {
    assert_eq!(runs(""), (0, 0));
    assert_eq!(runs("...."), (0, 0));
    assert_eq!(runs("#"), (1, 1));
    assert_eq!(runs("##.###.#"), (3, 1));
    assert_eq!(runs("####.##"), (4, 2));
    assert_eq!(runs("##.##."), (2, 0));
    assert_eq!(runs(&"#".repeat(200)), (200, 200));
}

#[test]
fn held_needs_a_long_run_and_a_grasp_at_the_end() {
    assert_eq!(HELD_MIN_RUN_STEPS, 100);
    assert!(is_held(100, true));
    assert!(is_held(200, true));
    assert!(!is_held(99, true));
    assert!(!is_held(200, false));
    assert!(!is_held(0, false));
}

#[test]
fn the_default_outcome_has_no_grasp_and_no_approach() {
    let o = TrialOutcome::default();
    assert_eq!(
        (o.grasp_steps, o.longest_grasp_run, o.grasped_at_end, o.held),
        (0, 0, false, false)
    );
    assert_eq!(o.min_distance_m, f64::INFINITY);
}
