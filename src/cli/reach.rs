//! `ringsweep reach PRESET`: the per-orientation reachability of the preset's own layout
//! (MODEL.md §5, `sweep::orientations`) — at every orientation of the SO(3) grid the
//! contacts re-found on the turned object, the grasp checked and the speed samples solved
//! on the backend — with its statistics (usable, spanning and full-rank shares of the
//! orientations, detours over random targets through usable orientations only) and how
//! long it took.

use std::sync::atomic::AtomicBool;

use anyhow::{Context, bail};
use clap::Args;
use glam::DQuat;
use serde::Serialize;

use ringsweep::engine::{Backend, BackendChoice, orientation_reach};
use ringsweep::preset::Preset;
use ringsweep::sweep::detour::{CostWeights, DetourStats};
use ringsweep::sweep::orientations::{self, GraspRule, OrientationProblem, OrientationStats};

/// Arguments of `ringsweep reach`.
#[derive(Debug, Args)]
pub struct ReachArgs {
    /// Bundled preset name or path to a preset TOML file.
    preset: String,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Backend for the solves.
    #[arg(long, default_value = "auto", value_parser = ["auto", "gpu", "cpu"])]
    backend: String,
}

#[derive(Debug, Serialize)]
struct ReachReport {
    preset: String,
    /// Whether the contacts move as the object turns (for a sphere every orientation is
    /// the preset pose; the statistics are then those of its one map).
    contacts_move: bool,
    grid_deg: f64,
    axis_nside: u32,
    speed_samples_per_orientation: u32,
    edge_margin_mm: f64,
    max_normal_angle_deg: f64,
    #[serde(flatten)]
    stats: OrientationStats,
    /// SO(3) cells computed (those an interpolation can read).
    cells: usize,
    /// Detour statistics (time cost) over `[detour] targets` random rotations, through
    /// usable orientations only; `None` when nothing is reachable from the preset pose.
    detour: Option<DetourStats>,
    solves: u64,
    solve_s: f64,
    solves_per_s: f64,
    contacts_s: f64,
    value_iteration_s: f64,
    backend: String,
    adapter: String,
}

/// Runs `ringsweep reach`.
pub fn run(args: &ReachArgs) -> anyhow::Result<()> {
    let preset = Preset::resolve(&args.preset)?;
    let choice = BackendChoice::from_name(&args.backend).context("--backend")?;
    let (backend, warning) = Backend::open(choice).context("--backend gpu")?;
    super::note_backend_warning(warning);
    let never = AtomicBool::new(false);
    let mut bar = super::progress::Progress::new("solves");
    let reach = orientation_reach(&preset, &backend, &never, &mut |done, total| {
        bar.update(done, total)
    })
    .with_context(|| format!("preset {}", preset.origin))?;
    bar.finish();
    let Some(reach) = reach else {
        bail!("cancelled");
    };
    let started = std::time::Instant::now();
    let rule = GraspRule::new(&preset.layout, preset.grasp);
    let holds = |q: DQuat| rule.holds(&preset.layout, q);
    let detour = OrientationProblem::new(
        &reach,
        CostWeights::from(ringsweep::sweep::detour::DetourCost::Time),
    )
    .map(|problem| {
        let field = problem.solve(preset.detour.max_sweeps);
        orientations::detour_stats(&field, preset.detour.targets, preset.sweep.seed, &holds)
    });
    let value_iteration_s = started.elapsed().as_secs_f64();
    let report = ReachReport {
        preset: preset.name.clone(),
        contacts_move: preset.layout.contacts_move(),
        grid_deg: preset.detour.grid_deg,
        axis_nside: reach.axis_nside,
        speed_samples_per_orientation: preset.detour.orientation_samples,
        edge_margin_mm: preset.grasp.edge_margin_mm,
        max_normal_angle_deg: preset.grasp.max_normal_angle_deg,
        stats: reach.stats(),
        cells: reach.active.iter().filter(|a| **a).count(),
        detour,
        solves: reach.solves,
        solve_s: reach.solve_s,
        solves_per_s: reach.solves as f64 / reach.solve_s.max(1e-9),
        contacts_s: reach.contacts_s,
        value_iteration_s,
        backend: backend.name().to_owned(),
        adapter: backend.adapter(),
    };
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    let r = &report;
    let percent = |x: f64| format!("{:.1} %", 100.0 * x);
    outln!(
        "preset        {} (contacts {}; grasp: edge margin {} mm, normal within {} deg of the ray)",
        r.preset,
        if r.contacts_move {
            "move as it turns"
        } else {
            "stay put: a sphere"
        },
        r.edge_margin_mm,
        r.max_normal_angle_deg
    );
    outln!(
        "grid          {} deg SO(3) grid: {} orientations (|r| <= 180 deg), {} cells computed; actions: HEALPix nside {} axis pixels; {} speed samples per orientation",
        r.grid_deg,
        r.stats.orientations,
        r.cells,
        r.axis_nside,
        r.speed_samples_per_orientation
    );
    outln!(
        "usable        {} of orientations (every ring holds the object{})",
        percent(r.stats.usable_fraction),
        if r.edge_margin_mm > 0.0 {
            ", on the piece of surface it touches at the preset pose"
        } else {
            ""
        }
    );
    outln!(
        "spanning      {} (two independent reachable axes: every rotation reachable by detours)",
        percent(r.stats.spanning_fraction)
    );
    outln!(
        "full rank     {} (three independent reachable axes)",
        percent(r.stats.full_rank_fraction)
    );
    outln!(
        "actions       {:.1} axis pixels reached per usable orientation",
        r.stats.mean_actions
    );
    match &r.detour {
        Some(d) => outln!(
            "detours       mean {}, median {}, p95 {} over {} random targets; {} reachable through usable orientations ({} sweeps)",
            fmt_opt(d.detour_mean),
            fmt_opt(d.detour_median),
            fmt_opt(d.detour_p95),
            preset.detour.targets,
            percent(1.0 - d.unreachable_fraction),
            d.detour_sweeps
        ),
        None => outln!("detours       none: nothing is reachable from the preset pose"),
    }
    outln!(
        "time          {} solves in {:.2} s on {} ({:.3e} solves/s); contacts and grasps {:.2} s; value iteration and statistics {:.2} s",
        r.solves,
        r.solve_s,
        r.adapter,
        r.solves_per_s,
        r.contacts_s,
        r.value_iteration_s
    );
    Ok(())
}

fn fmt_opt(x: Option<f64>) -> String {
    x.map_or("-".to_owned(), |x| format!("{x:.3}"))
}
