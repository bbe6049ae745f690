//! Friction energy (MODEL.md §8): plans that trade time against the energy the belts lose.
//! Every number is checked against `ringsweep solve` run on each segment's belt speeds.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

/// `ringsweep args`, which must succeed, as JSON.
fn ringsweep(args: &[&str]) -> serde_json::Value {
    let (ok, json, stderr) = common::ringsweep_json(args);
    assert!(ok, "ringsweep {}: {stderr}", args.join(" "));
    json
}

fn number(value: &serde_json::Value, key: &str) -> f64 {
    value[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number {key} in {value}"))
}

/// Σ power × duration over the plan's segments, the power from `solve` at each
/// segment's speeds.
fn energy_by_solve(preset: &str, plan: &serde_json::Value) -> f64 {
    plan["segments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|segment| {
            let speeds: Vec<String> = segment["speeds_mm_s"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| s.as_f64().unwrap().to_string())
                .collect();
            let speeds = speeds.join(",");
            let solved = ringsweep(&["solve", preset, "--speeds", &speeds, "--json"]);
            number(&solved, "power_mw") * number(segment, "duration_s")
        })
        .sum()
}

const CASES: [(&str, &str); 4] = [
    ("three-rings-sphere", "0,1,0,90"),
    ("three-rings-sphere", "1,1,0,120"),
    ("two-rings-sphere", "0,0,1,90"),
    ("pinch-sphere", "1,0,0,60"),
];

/// `plan --cost time|energy`: energy_mj is Σ power × duration (power from `solve`) within
/// 2 %, both plans land, the time plan is no slower and the energy plan uses no more
/// energy.
#[test]
fn time_and_energy_plans_account_their_energy_and_trade_one_for_the_other() {
    for (preset, target) in CASES {
        let plan =
            |cost: &str| ringsweep(&["plan", preset, "--target", target, "--cost", cost, "--json"]);
        let (time, energy) = (plan("time"), plan("energy"));
        for (name, p) in [("time", &time), ("energy", &energy)] {
            let reported = number(p, "energy_mj");
            let by_solve = energy_by_solve(preset, p);
            eprintln!(
                "{preset} {target} --cost {name}: {:.3} s, {reported:.3} mJ (solve: {by_solve:.3} mJ), {} segments, {:.3} deg off",
                number(p, "total_time_s"),
                p["segments"].as_array().unwrap().len(),
                number(p, "final_error_deg")
            );
            assert!(
                (reported - by_solve).abs() <= 0.02 * by_solve,
                "{preset} {target} {name}: energy_mj {reported}, by solve {by_solve}"
            );
            assert_eq!(p["within_tolerance"], true, "{preset} {target} {name}");
            assert_eq!(p["cost"], name);
            let segments_energy: f64 = p["segments"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| number(s, "energy_mj"))
                .sum();
            assert!((segments_energy - reported).abs() <= 1e-9 * reported.max(1.0));
        }
        assert!(
            number(&time, "total_time_s") <= number(&energy, "total_time_s"),
            "{preset} {target}: the time plan is slower"
        );
        assert!(
            number(&energy, "energy_mj") <= number(&time, "energy_mj"),
            "{preset} {target}: the energy plan uses more energy"
        );
    }
}

/// `plan --pareto`: at least one plan, every one landed, sorted by time with energy
/// strictly falling (so none dominates another), each energy accounted as `solve` says.
#[test]
fn the_pareto_list_is_sorted_and_non_dominated() {
    for (preset, target) in [CASES[0], CASES[2]] {
        let report = ringsweep(&["plan", preset, "--target", target, "--pareto", "--json"]);
        let plans = report["plans"].as_array().unwrap();
        assert!(!plans.is_empty());
        for p in plans {
            assert_eq!(p["within_tolerance"], true);
            let by_solve = energy_by_solve(preset, p);
            assert!((number(p, "energy_mj") - by_solve).abs() <= 0.02 * by_solve);
        }
        for pair in plans.windows(2) {
            let (a, b) = (&pair[0], &pair[1]);
            assert!(number(a, "total_time_s") <= number(b, "total_time_s"));
            assert!(
                number(b, "energy_mj") < number(a, "energy_mj"),
                "{preset}: a slower plan that saves no energy is dominated"
            );
        }
        let fastest = ringsweep(&[
            "plan", preset, "--target", target, "--cost", "time", "--json",
        ]);
        eprintln!(
            "{preset} {target}: {} Pareto plans from {:.3} s / {:.3} mJ to {:.3} s / {:.3} mJ; time plan {:.3} s",
            plans.len(),
            number(&plans[0], "total_time_s"),
            number(&plans[0], "energy_mj"),
            number(plans.last().unwrap(), "total_time_s"),
            number(plans.last().unwrap(), "energy_mj"),
            number(&fastest, "total_time_s"),
        );
    }
}
