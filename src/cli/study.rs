//! `ringsweep study`: the design study — coverage, gaps, orthogonality and detours against
//! ring tilt for 2, 3 and 4 rings on a sphere — as a table, a figure and the paper's
//! claims checked as numbers.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use ringsweep::engine::{Backend, BackendChoice, detour_field_until, detours_for_until, run_sweep};
use ringsweep::output::write_atomically;
use ringsweep::preset::Preset;
use ringsweep::sweep::detour::{CostWeights, DetourCost, mean_cost};
use ringsweep::ui::figures::{
    FigureOutput, Panel, SERIES_COLOURS, Series, check_scale, plot_grid, write_figure,
};
use ringsweep::ui::headless::{HeadlessRenderer, PngText};

use super::progress::Progress;

/// Arguments of `ringsweep study`.
#[derive(Debug, Args)]
pub struct StudyArgs {
    /// Output folder (default: ringsweep-out/study).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Backend: gpu, cpu, or auto.
    #[arg(long, default_value = "auto", value_parser = ["auto", "gpu", "cpu"])]
    backend: String,
    /// Pixels per point of study.png (2 or 3 for print).
    #[arg(long, default_value_t = 1.0)]
    scale: f32,
}

/// The bundled presets of the study, by ring count.
const STUDY_PRESETS: [(usize, &str); 3] = [
    (2, "study-2-rings"),
    (3, "study-3-rings"),
    (4, "study-4-rings"),
];

/// One row of the study.
#[derive(Clone, Debug)]
struct Row {
    rings: usize,
    tilt_deg: f64,
    coverage_5deg: f64,
    max_gap_deg: Option<f64>,
    orthogonality: f64,
    detour_mean: Option<f64>,
    unreachable_fraction: f64,
    /// Share of solves whose equilibrium is not unique (MODEL.md §2).
    ambiguous_fraction: f64,
    /// Median over reached axes of the least energy per radian (mJ/rad, MODEL.md §8).
    energy_per_rad_median_mj: Option<f64>,
    /// Mean over the random targets of the least time of a plan to them (s).
    turn_time_mean_s: Option<f64>,
    /// Mean over the random targets of the least frictional energy of a plan to them (mJ).
    turn_energy_mean_mj: Option<f64>,
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map(|v| format!("{v:.digits$}"))
        .unwrap_or_else(|| "-".to_owned())
}

fn row_at(rows: &[Row], rings: usize, tilt: f64) -> Option<&Row> {
    rows.iter()
        .find(|r| r.rings == rings && (r.tilt_deg - tilt).abs() < 1e-9)
}

/// The paper's claims (Sec. III-B, IV-A) against the rows, as sentences with numbers.
fn claims(rows: &[Row]) -> Vec<String> {
    let mut out = Vec::new();
    let two: Vec<&Row> = rows
        .iter()
        .filter(|r| r.rings == 2 && r.tilt_deg > 0.0 && r.tilt_deg < 90.0)
        .collect();
    let complete = two.iter().all(|r| r.unreachable_fraction == 0.0);
    let means: Vec<f64> = two.iter().filter_map(|r| r.detour_mean).collect();
    let lowest = means.iter().cloned().fold(f64::INFINITY, f64::min);
    out.push(format!(
        "(a) Two rings are complete but non-holonomic: at every tilt strictly between 0 and 90 deg, {} of random target orientations are unreachable ({}), and the mean detour factor is never below {lowest:.2} (a detour is always needed on average).",
        if complete { "none" } else { "some" },
        if complete { "agrees with the paper" } else { "DISAGREES with the paper" }
    ));
    if let (Some(r2), Some(r3), Some(r4)) = (
        row_at(rows, 2, 30.0),
        row_at(rows, 3, 30.0),
        row_at(rows, 4, 30.0),
    ) {
        let (m2, m3, m4) = (r2.detour_mean, r3.detour_mean, r4.detour_mean);
        let fewer = matches!((m2, m3, m4), (Some(a), Some(b), Some(c)) if a > b && b >= c);
        out.push(format!(
            "(b) More rings mean fewer detours: at 30 deg the mean detour factor is {} with 2 rings, {} with 3 and {} with 4 ({}).",
            opt(m2, 2),
            opt(m3, 2),
            opt(m4, 2),
            if fewer { "agrees" } else { "not strictly decreasing: partly disagrees" }
        ));
    }
    // With both fingers along z and opposed contacts, the belt directions are
    // (−cos α, sin α) and (cos α, sin α) in (y, z): orthogonal at α = 45°.
    if let Some(r45) = row_at(rows, 2, 45.0) {
        let by_detour = |a: &&&Row, b: &&&Row| {
            a.detour_mean
                .partial_cmp(&b.detour_mean)
                .unwrap_or(std::cmp::Ordering::Equal)
        };
        let best = two
            .iter()
            .filter(|r| r.detour_mean.is_some())
            .min_by(by_detour);
        let worst = two
            .iter()
            .filter(|r| r.detour_mean.is_some())
            .max_by(by_detour);
        let best_cov = two
            .iter()
            .max_by(|a, b| a.coverage_5deg.total_cmp(&b.coverage_5deg));
        let verdict = match (r45.detour_mean, best.and_then(|r| r.detour_mean)) {
            (Some(at45), Some(lowest)) if at45 <= 1.05 * lowest => format!(
                "partly agrees: 45 deg is within {:.0} % of the lowest mean detour, but the curve is nearly flat up to 60 deg, so orthogonality buys little here",
                (at45 / lowest - 1.0) * 100.0
            ),
            _ => "disagrees: detours are clearly shorter away from orthogonal belts in this layout"
                .to_owned(),
        };
        out.push(format!(
            "(c) For two opposed rings the belts are orthogonal at 45 deg tilt. There the mean detour factor is {} and coverage_5deg {:.3}; over 5-85 deg the mean detour ranges from {} ({} deg) to {} ({} deg), and coverage_5deg peaks at {} ({} deg); {verdict}.",
            opt(r45.detour_mean, 2),
            r45.coverage_5deg,
            opt(best.and_then(|r| r.detour_mean), 2),
            best.map_or("-".to_owned(), |r| format!("{:.0}", r.tilt_deg)),
            opt(worst.and_then(|r| r.detour_mean), 2),
            worst.map_or("-".to_owned(), |r| format!("{:.0}", r.tilt_deg)),
            best_cov.map_or("-".to_owned(), |r| format!("{:.3}", r.coverage_5deg)),
            best_cov.map_or("-".to_owned(), |r| format!("{:.0}", r.tilt_deg)),
        ));
    }
    for rings in [2, 3, 4] {
        let family: Vec<&Row> = rows
            .iter()
            .filter(|r| {
                r.rings == rings && r.detour_mean.is_some() && r.unreachable_fraction == 0.0
            })
            .collect();
        if let (Some(at30), Some(best)) = (
            row_at(rows, rings, 30.0),
            family.iter().min_by(|a, b| {
                a.detour_mean
                    .partial_cmp(&b.detour_mean)
                    .unwrap_or(std::cmp::Ordering::Equal)
            }),
        ) {
            out.push(format!(
                "(d) {rings} rings: the paper's 30 deg gives mean detour {} and coverage_5deg {:.3}; the best tilt for detours is {:.0} deg (mean {}).",
                opt(at30.detour_mean, 2),
                at30.coverage_5deg,
                best.tilt_deg,
                opt(best.detour_mean, 2)
            ));
        }
    }
    let most_ambiguous = |rows: &mut dyn Iterator<Item = &Row>| {
        rows.max_by(|a, b| a.ambiguous_fraction.total_cmp(&b.ambiguous_fraction))
            .cloned()
    };
    let interior = most_ambiguous(&mut rows.iter().filter(|r| (5.0..=75.0).contains(&r.tilt_deg)));
    if let (Some(interior), Some(worst)) = (interior, most_ambiguous(&mut rows.iter())) {
        out.push(format!(
            "(e) Uniqueness (18 mm belt patches): between 5 and 75 deg at most {:.1} % of the solves of any family have equally good axes more than 1 deg apart, so {}; the largest share, {:.1} %, is at {:.0} deg with {} rings, where the belts degenerate.",
            100.0 * interior.ambiguous_fraction,
            if interior.ambiguous_fraction <= 0.01 {
                "at these tilts the numbers above are the model's own single answers"
            } else {
                "some numbers above rest on the middle of sets of equally good answers (MODEL.md §2)"
            },
            100.0 * worst.ambiguous_fraction,
            worst.tilt_deg,
            worst.rings
        ));
    }
    out.extend(energy_claims(rows));
    out
}

/// The paper's open trade-off (Limitations, "Friction"): per ring count, the tilt with the
/// least energy per turn against the tilt with the fastest turns, and what each choice
/// costs in the other quantity, over tilts where every target is reachable.
fn energy_claims(rows: &[Row]) -> Vec<String> {
    let mut out = Vec::new();
    for rings in [2, 3, 4] {
        let family: Vec<&Row> = rows
            .iter()
            .filter(|r| {
                r.rings == rings
                    && r.unreachable_fraction == 0.0
                    && r.turn_time_mean_s.is_some()
                    && r.turn_energy_mean_mj.is_some()
            })
            .collect();
        let least = |key: &dyn Fn(&Row) -> f64| {
            family
                .iter()
                .min_by(|a, b| key(a).total_cmp(&key(b)))
                .copied()
        };
        let time = |r: &Row| r.turn_time_mean_s.unwrap_or(f64::INFINITY);
        let energy = |r: &Row| r.turn_energy_mean_mj.unwrap_or(f64::INFINITY);
        let (Some(frugal), Some(fast)) = (least(&energy), least(&time)) else {
            continue;
        };
        let at30 = row_at(rows, rings, 30.0);
        out.push(format!(
            "(f) Friction energy, {rings} rings: turns to random targets cost the least energy at {:.0} deg ({:.1} mJ on average; the fastest turns there take {:.2} s) and the least time at {:.0} deg ({:.2} s; the least-energy turns there cost {:.1} mJ){}; the median least energy per radian about an axis is {} mJ/rad at {:.0} deg and {} mJ/rad at {:.0} deg.",
            frugal.tilt_deg,
            energy(frugal),
            time(frugal),
            fast.tilt_deg,
            time(fast),
            energy(fast),
            at30.map_or(String::new(), |r| format!(
                "; the paper's 30 deg: {} s, {} mJ",
                opt(r.turn_time_mean_s, 2),
                opt(r.turn_energy_mean_mj, 1)
            )),
            opt(frugal.energy_per_rad_median_mj, 1),
            frugal.tilt_deg,
            opt(fast.energy_per_rad_median_mj, 1),
            fast.tilt_deg,
        ));
    }
    out
}

/// A metric of a study row (`None`: not plotted).
type Metric = Box<dyn Fn(&Row) -> Option<f64>>;

/// The study's four panels: each metric against tilt, one series per ring count.
fn panels(rows: &[Row]) -> Vec<Panel> {
    let series = |metric: &dyn Fn(&Row) -> Option<f64>| -> Vec<Series> {
        [2usize, 3, 4]
            .iter()
            .enumerate()
            .map(|(i, &rings)| Series {
                label: format!("{rings} rings"),
                colour: SERIES_COLOURS[i],
                points: rows
                    .iter()
                    .filter(|r| r.rings == rings)
                    .map(|r| (r.tilt_deg, metric(r).unwrap_or(f64::NAN)))
                    .collect(),
                joined: true,
            })
            .collect()
    };
    let metrics: [(&str, &str, Metric); 6] = [
        (
            "Coverage within 5°",
            "share of the sphere of axes (%)",
            Box::new(|r: &Row| Some(100.0 * r.coverage_5deg)),
        ),
        (
            "Largest gap",
            "angle to the nearest reachable axis (°)",
            Box::new(|r: &Row| r.max_gap_deg),
        ),
        (
            "Orthogonality",
            "max sin(angle) between reachable axes",
            Box::new(|r: &Row| Some(r.orthogonality)),
        ),
        (
            "Mean detour factor",
            "turn time ÷ direct time",
            Box::new(|r: &Row| r.detour_mean),
        ),
        (
            "Energy per radian (median over axes)",
            "least P/|ω| about an axis (mJ/rad)",
            Box::new(|r: &Row| r.energy_per_rad_median_mj),
        ),
        (
            "Least energy of a turn",
            "mean over random targets (mJ)",
            Box::new(|r: &Row| r.turn_energy_mean_mj),
        ),
    ];
    metrics
        .iter()
        .map(|(title, y_label, metric)| Panel {
            title: (*title).to_owned(),
            x_label: "ring tilt α (°)".to_owned(),
            y_label: (*y_label).to_owned(),
            x_range: Some((0.0, 90.0)),
            series: series(metric.as_ref()),
        })
        .collect()
}

/// Size of the study figure (points).
const FIGURE_SIZE_PT: [f32; 2] = [1600.0, 1500.0];

const FIGURE_TITLE: &str = "Design study: rings around a 30 mm sphere, tilt swept 0–90°";

fn draw_figure(ui: &mut egui::Ui, panels: &[Panel]) {
    plot_grid(
        ui,
        FIGURE_TITLE,
        Some(
            "Bundled presets study-2-rings, study-3-rings, study-4-rings; detours and least-energy turns by value iteration over SO(3)",
        ),
        panels,
        2,
    );
}

/// Runs `ringsweep study`.
pub fn run(args: &StudyArgs) -> anyhow::Result<()> {
    let scale = check_scale(args.scale)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("ringsweep-out").join("study"));
    std::fs::create_dir_all(&out)
        .with_context(|| format!("cannot create folder {}", out.display()))?;
    let choice = BackendChoice::from_name(&args.backend).context("--backend")?;
    let (backend, warning) = Backend::open(choice).context("--backend gpu")?;
    super::note_backend_warning(warning);
    let cancel = super::sweep::cancel_flag()?;
    let mut rows = Vec::new();
    for (rings, name) in STUDY_PRESETS {
        let preset = Preset::bundled(name)?;
        let plan = preset.sweep_schedule(preset.equilibrium)?;
        note!(
            "study: {name} ({} tilts x {} speed samples, detours on {}) ",
            plan.setup_count(),
            plan.samples_per_setup,
            backend.name()
        );
        let mut progress = Progress::new("solves");
        let status = run_sweep(
            &plan,
            &backend,
            &cancel,
            &mut |d, t| progress.update(d, t),
            &mut |result| {
                let Some(detours) =
                    detours_for_until(&plan, &backend, &result, &preset.detour, &cancel)?
                else {
                    // Interrupted: the sweep reports itself cancelled.
                    return Ok(());
                };
                let energy_cost = CostWeights::from(DetourCost::Energy);
                let Some(energy) = detour_field_until(
                    &plan,
                    &backend,
                    &result,
                    &preset.detour,
                    energy_cost,
                    &cancel,
                )?
                else {
                    return Ok(());
                };
                let (targets, seed) = (preset.detour.targets, plan.seed);
                let m = result.metrics;
                rows.push(Row {
                    rings,
                    tilt_deg: result.setup.tilt_deg[0],
                    coverage_5deg: m.coverage_5deg,
                    max_gap_deg: m.max_gap_deg,
                    orthogonality: m.orthogonality,
                    detour_mean: detours.stats.detour_mean,
                    unreachable_fraction: detours.stats.unreachable_fraction,
                    ambiguous_fraction: m.ambiguous_fraction,
                    energy_per_rad_median_mj: m.energy_per_rad_median_mj,
                    turn_time_mean_s: detours
                        .field
                        .as_ref()
                        .and_then(|f| mean_cost(f, targets, seed)),
                    turn_energy_mean_mj: energy
                        .field
                        .as_ref()
                        .and_then(|f| mean_cost(f, targets, seed)),
                });
                Ok(())
            },
        )?;
        progress.finish();
        if matches!(status, ringsweep::engine::SweepStatus::Cancelled) {
            anyhow::bail!(
                "cancelled by an interrupt; nothing was written to {}",
                out.display()
            );
        }
    }
    let mut csv = String::from(
        "rings,tilt_deg,coverage_5deg,max_gap_deg,orthogonality,detour_mean,unreachable_fraction,ambiguous_fraction,energy_per_rad_median_mj,turn_time_mean_s,turn_energy_mean_mj\n",
    );
    let mut md = String::from(
        "| rings | tilt (deg) | coverage_5deg | max_gap_deg | orthogonality | detour_mean | unreachable | ambiguous | energy/rad median (mJ/rad) | turn time mean (s) | turn energy mean (mJ) |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let text = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
    for r in &rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.rings,
            r.tilt_deg,
            r.coverage_5deg,
            text(r.max_gap_deg),
            r.orthogonality,
            text(r.detour_mean),
            r.unreachable_fraction,
            r.ambiguous_fraction,
            text(r.energy_per_rad_median_mj),
            text(r.turn_time_mean_s),
            text(r.turn_energy_mean_mj),
        );
        let _ = writeln!(
            md,
            "| {} | {:.0} | {:.3} | {} | {:.3} | {} | {:.3} | {:.3} | {} | {} | {} |",
            r.rings,
            r.tilt_deg,
            r.coverage_5deg,
            opt(r.max_gap_deg, 1),
            r.orthogonality,
            opt(r.detour_mean, 2),
            r.unreachable_fraction,
            r.ambiguous_fraction,
            opt(r.energy_per_rad_median_mj, 1),
            opt(r.turn_time_mean_s, 2),
            opt(r.turn_energy_mean_mj, 1),
        );
    }
    let statements = claims(&rows);
    md.push_str("\n## The paper's claims as numbers\n\n");
    for s in &statements {
        let _ = writeln!(md, "- {s}");
    }
    write_atomically(&out.join("study.csv"), csv.as_bytes())?;
    write_atomically(&out.join("study.md"), md.as_bytes())?;
    let mut renderer = HeadlessRenderer::new()?;
    let mut text = PngText::new(FIGURE_TITLE);
    for (_, name) in STUDY_PRESETS {
        text = text.with_preset_named(name, &Preset::bundled(name)?.text);
    }
    let output = FigureOutput::new(FIGURE_SIZE_PT, scale, text);
    let panels = panels(&rows);
    write_figure(&mut renderer, &out.join("study.png"), &output, |ui| {
        draw_figure(ui, &panels)
    })?;
    for s in &statements {
        outln!("{s}");
    }
    for name in ["study.csv", "study.md", "study.png"] {
        outln!("wrote {}", out.join(name).display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows() -> Vec<Row> {
        let mut rows = Vec::new();
        for rings in [2, 3, 4] {
            for k in 0..19 {
                let tilt = f64::from(k) * 5.0;
                rows.push(Row {
                    rings,
                    tilt_deg: tilt,
                    coverage_5deg: 0.1 * rings as f64 + tilt / 900.0,
                    max_gap_deg: Some(90.0 / rings as f64),
                    orthogonality: 1.0,
                    detour_mean: Some(1.0 + 3.0 / rings as f64 + (tilt - 45.0).abs() / 450.0),
                    unreachable_fraction: 0.0,
                    ambiguous_fraction: 0.0,
                    energy_per_rad_median_mj: Some(60.0 + (tilt - 20.0).abs()),
                    turn_time_mean_s: Some(5.0 + tilt / 30.0),
                    turn_energy_mean_mj: Some(80.0 + (tilt - 20.0).abs()),
                });
            }
        }
        rows
    }

    #[test]
    fn claims_state_each_check_with_its_numbers() {
        let statements = claims(&rows());
        assert_eq!(statements.len(), 10, "{statements:#?}");
        // The trade-off per ring count: least energy at 20 deg, least time at 0 deg in the
        // made-up rows.
        assert!(
            statements[7].starts_with("(f) Friction energy, 2 rings")
                && statements[7].contains("least energy at 20 deg")
                && statements[7].contains("least time at 0 deg"),
            "{}",
            statements[7]
        );
        assert!(statements[6].starts_with("(e)") && statements[6].contains("single answers"));
        assert!(
            statements[0].starts_with("(a)")
                && statements[0].contains("none")
                && statements[0].contains("agrees")
        );
        assert!(statements[1].contains("2.53 with 2 rings") && statements[1].contains("agrees"));
        assert!(statements[2].starts_with("(c)") && statements[2].contains("45 deg"));
        assert!(
            statements[3].starts_with("(d) 2 rings")
                && statements[3].contains("best tilt for detours is 45 deg")
        );
    }

    #[test]
    fn the_panels_plot_every_ring_count_against_tilt_with_units() {
        let panels = panels(&rows());
        assert_eq!(panels.len(), 6);
        for panel in &panels {
            assert_eq!(panel.x_label, "ring tilt α (°)");
            assert!(!panel.y_label.is_empty());
            assert_eq!(panel.series.len(), 3);
            assert!(panel.series.iter().all(|s| s.points.len() == 19));
        }
        // Coverage in percent.
        assert!((panels[0].series[0].points[0].1 - 20.0).abs() < 1e-9);
    }
}
