//! `ringsweep sweep`: a preset's sweep on the GPU (or its CPU twin), written atomically.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, bail};
use clap::Args;

use ringsweep::engine::{
    Backend, BackendChoice, SweepStatus, detours_for_until, orientation_reach, run_sweep,
};
use ringsweep::healpix::pixel_spacing_deg;
use ringsweep::model::EquilibriumModel;
use ringsweep::output::{DetourRow, Manifest, SweepRun, SweepWriter};
use ringsweep::preset::Preset;
use ringsweep::sweep::orientations;
use ringsweep::sweep::schedule::Shard;

use super::progress::{Progress, compact};

/// Arguments of `ringsweep sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// Preset file, or the name of a bundled preset.
    preset: String,
    /// Output folder (default: ringsweep-out/<preset name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Backend: gpu, cpu, or auto (GPU if an adapter opens, else the CPU twin).
    #[arg(long, default_value = "auto", value_parser = ["auto", "gpu", "cpu"])]
    backend: String,
    /// Equilibrium model; defaults to the preset's `[model] equilibrium`.
    #[arg(long, value_parser = ["dissipation", "paper"])]
    model: Option<String>,
    /// Only shard K of N (K in 1..=N): a contiguous share of the setups, for a cluster
    /// job array; `ringsweep merge` joins the shards' folders into one sweep.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Pixels per point of the detour and translation figures (2 or 3 for print).
    #[arg(long, default_value_t = 1.0)]
    scale: f32,
}

/// Parses `--shard K/N`.
pub fn parse_shard(text: &str, setups: u64) -> anyhow::Result<Shard> {
    let parse = |part: &str| part.trim().parse::<u64>().ok();
    let Some((k, n)) = text
        .split_once('/')
        .and_then(|(k, n)| Some((parse(k)?, parse(n)?)))
    else {
        bail!("--shard takes K/N, two whole numbers such as 3/16; got `{text}`");
    };
    if n == 0 || k == 0 || k > n {
        bail!("--shard {text}: K must be in 1..=N (shards are counted from 1)");
    }
    if n > setups {
        bail!("--shard {text}: {n} shards for a sweep of {setups} setup(s) would leave some empty");
    }
    Ok(Shard { index: k, count: n })
}

/// What identifies a sweep's results: a shard's manifest must match its siblings' here.
pub fn sweep_identity(manifest: &serde_json::Value) -> serde_json::Value {
    serde_json::json!({
        "preset_hash_fnv1a64": manifest["preset_hash_fnv1a64"],
        "ringsweep_version": manifest["ringsweep_version"],
        "model": manifest["model"],
        "seed": manifest["seed"],
        "setups_total": manifest["setups_total"],
    })
}

/// A Ctrl-C (and SIGTERM / SIGHUP) flag shared with the handler (installed once per
/// process).
pub fn cancel_flag() -> anyhow::Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    let handler_flag = flag.clone();
    ctrlc::set_handler(move || {
        if handler_flag.swap(true, Ordering::SeqCst) {
            // A second Ctrl-C: stop now, leaving nothing behind.
            ringsweep::output::remove_open_staging();
            std::process::exit(130);
        }
        note!("\ninterrupt: stopping within a second (interrupt again to quit now)");
    })
    .context("cannot install the Ctrl-C handler")?;
    Ok(flag)
}

/// Runs `ringsweep sweep`.
pub fn run(args: &SweepArgs) -> anyhow::Result<()> {
    let preset = Preset::resolve(&args.preset)?;
    let scale = ringsweep::ui::figures::check_scale(args.scale)?;
    let model = match &args.model {
        Some(name) => EquilibriumModel::from_name(name).context("--model")?,
        None => preset.equilibrium,
    };
    let mut plan = preset
        .sweep_schedule(model)
        .with_context(|| format!("preset {}", preset.origin))?;
    let all_setups = plan.setup_count();
    let shard = match &args.shard {
        Some(text) => Some(parse_shard(text, all_setups)?),
        None => None,
    };
    if let Some(shard) = shard {
        plan.restrict_to(shard);
    }
    let choice = BackendChoice::from_name(&args.backend).context("--backend")?;
    let (backend, warning) = Backend::open(choice).context("--backend gpu")?;
    super::note_backend_warning(warning);
    let out = args.out.clone().unwrap_or_else(|| {
        let name = match shard {
            Some(s) => format!("{}-shard-{}-of-{}", preset.output_name(), s.index, s.count),
            None => preset.output_name(),
        };
        PathBuf::from("ringsweep-out").join(name)
    });
    let identity = serde_json::json!({
        "preset_hash_fnv1a64": ringsweep::hash::fnv1a64_hex(preset.text.as_bytes()),
        "ringsweep_version": env!("CARGO_PKG_VERSION"),
        "model": model.name(),
        "seed": plan.seed,
        "setups_total": all_setups,
    });
    // A shard whose folder already holds it, complete, is done (a re-queued job).
    if let Some(shard) = shard
        && let Ok(text) = std::fs::read_to_string(out.join("manifest.json"))
        && let Ok(existing) = serde_json::from_str::<serde_json::Value>(&text)
        && sweep_identity(&existing) == identity
        && existing["shard"]["index"] == shard.index
        && existing["shard"]["count"] == shard.count
    {
        note!(
            "shard {}/{} of {} is already complete in {}; nothing to do",
            shard.index,
            shard.count,
            preset.name,
            out.display()
        );
        return Ok(());
    }
    note!(
        "sweep {}: {} setup(s) x {} speed samples = {} solves ({} model, {} contact), seed {}",
        preset.name,
        plan.setup_count(),
        plan.samples_per_setup,
        compact(plan.total_solves() as f64),
        model.name(),
        match preset.layout.contact {
            ringsweep::model::ContactModel::Point => "point".to_owned(),
            ringsweep::model::ContactModel::Patch { samples } => format!("{samples}-sample patch"),
        },
        plan.seed
    );
    note!(
        "coverage: HEALPix nside {} ({} pixels, {:.2} deg), metrics on nside {} ({} targets, {:.2} deg); backend {} on {}",
        plan.coverage.nside,
        plan.pixel_count(),
        pixel_spacing_deg(plan.coverage.nside),
        plan.coverage.target_nside,
        plan.cover.target_count(),
        pixel_spacing_deg(plan.coverage.target_nside),
        backend.name(),
        backend.adapter()
    );
    let cancel = cancel_flag()?;
    let detour = preset.detour;
    if detour.enabled {
        note!(
            "detours: SO(3) grid {} deg, axes coarsened to HEALPix nside {}, {} random targets, {} cost ([detour] enabled = false skips them)",
            detour.grid_deg,
            detour.axis_nside,
            detour.targets,
            detour.cost.name()
        );
        if preset.layout.contacts_move() && !detour.per_orientation {
            note!(
                "note: the contacts of preset {} move as it turns, but the detour columns hold them where they are at the preset pose; [detour] per_orientation = true adds detours with the contacts re-found at every orientation (ringsweep reach shows them for the preset's own setup)",
                preset.name
            );
        }
    }
    let map_pixels = detour
        .enabled
        .then(|| ringsweep::healpix::pixel_count(detour.map_nside) as usize);
    let twist = !plan.free_directions.is_empty();
    // Per-orientation statistics: asked for, and the contacts move (all setups share the
    // shape).
    let per_orientation = detour.enabled && detour.per_orientation && preset.layout.contacts_move();
    if per_orientation {
        note!(
            "per-orientation statistics: every setup's reachability at every orientation of the {} deg grid, {} speed samples each ([detour] per_orientation = false skips them)",
            detour.grid_deg,
            detour.orientation_samples
        );
    }
    let mut writer = SweepWriter::create(
        &out,
        plan.setup_count(),
        &preset.labels,
        plan.pixel_count() as usize,
        map_pixels,
        twist,
        per_orientation,
    )?
    .with_figures(ringsweep::ui::figures::setup_figure_writer(
        scale,
        &preset.text,
    ));
    let mut progress = Progress::new("solves");
    let mut shown = Vec::new();
    // Every solve, refinement levels included.
    let mut solves = 0u64;
    let status = run_sweep(
        &plan,
        &backend,
        &cancel,
        &mut |done, total| progress.update(done, total),
        &mut |result| {
            solves += u64::from(result.metrics.refinement.speed_samples_used);
            let outcome = if detour.enabled {
                match detours_for_until(&plan, &backend, &result, &detour, &cancel)? {
                    Some(outcome) => Some(outcome),
                    // Interrupted: the sweep reports itself cancelled and writes nothing.
                    None => return Ok(()),
                }
            } else {
                None
            };
            if shown.len() < 12 {
                shown.push((
                    result.setup.tilt_deg.clone(),
                    result.metrics,
                    outcome.as_ref().map(|o| o.stats),
                ));
            }
            let orientation = if per_orientation {
                let mut turning = preset.clone();
                turning.layout = result.setup.layout.clone();
                match orientation_reach(&turning, &backend, &cancel, &mut |_, _| {})? {
                    Some(reach) => Some(orientations::summary(
                        &reach,
                        &turning.layout,
                        preset.grasp,
                        detour.max_sweeps,
                        detour.targets,
                        plan.seed,
                    )),
                    None => return Ok(()),
                }
            } else {
                None
            };
            let row = outcome.as_ref().map(|o| DetourRow {
                stats: &o.stats,
                map_90: &o.map_90,
                map_180: &o.map_180,
                map_nside: detour.map_nside,
                orientation,
            });
            Ok(writer.push(&result, row)?)
        },
    );
    progress.finish();
    let status = match status {
        Ok(status) => status,
        Err(error) => {
            writer.abandon();
            return Err(error).context(format!(
                "sweep {} failed; nothing was written to {}",
                preset.name,
                out.display()
            ));
        }
    };
    let seconds = match status {
        SweepStatus::Cancelled => {
            writer.abandon();
            bail!(
                "cancelled by an interrupt (Ctrl-C, SIGTERM or SIGHUP); nothing was written to {}",
                out.display()
            );
        }
        SweepStatus::Completed { seconds } => seconds,
    };
    let manifest = Manifest::new(
        &preset,
        ringsweep::hash::fnv1a64_hex(preset.text.as_bytes()),
        &plan,
        SweepRun {
            backend: backend.name().to_owned(),
            adapter: backend.adapter(),
            setups_total: all_setups,
            shard,
            wall_time_s: seconds,
            solves_run: solves,
        },
    );
    let files = writer.finish(&manifest.to_json())?;
    note!(
        "done in {seconds:.2} s ({} solves, {} solves/s{})",
        compact(solves as f64),
        compact(solves as f64 / seconds.max(1e-9)),
        if detour.enabled {
            ", detour value iteration included"
        } else {
            ""
        }
    );
    let mut header = format!(
        "{:<20} {:>8} {:>8} {:>9} {:>8} {:>7} {:>9} {:>10} {:>6} {:>10}",
        "tilt_deg",
        "cov_2deg",
        "cov_5deg",
        "cov_10deg",
        "max_gap",
        "orthog",
        "speed_max",
        "speed_mean",
        "stall",
        "mJ/rad_med"
    );
    if detour.enabled {
        header += &format!(
            " {:>8} {:>8} {:>8} {:>7} {:>11}",
            "detour", "median", "p95", "direct", "unreachable"
        );
    }
    outln!("{header}");
    let opt = |x: Option<f64>| {
        x.map(|v| format!("{v:.3}"))
            .unwrap_or_else(|| "-".to_owned())
    };
    for (tilts, m, stats) in &shown {
        let tilts: Vec<String> = tilts.iter().map(|t| format!("{t:.1}")).collect();
        let mut line = format!(
            "{:<20} {:>8.4} {:>8.4} {:>9.4} {:>8} {:>7.4} {:>9.4} {:>10.4} {:>6.4} {:>10}",
            tilts.join("/"),
            m.coverage_2deg,
            m.coverage_5deg,
            m.coverage_10deg,
            m.max_gap_deg
                .map(|g| format!("{g:.2}"))
                .unwrap_or_else(|| "none".to_owned()),
            m.orthogonality,
            m.axis_speed_max_rad_s,
            m.axis_speed_mean_rad_s,
            m.stall_fraction,
            m.energy_per_rad_median_mj
                .map(|e| format!("{e:.2}"))
                .unwrap_or_else(|| "-".to_owned())
        );
        if let Some(s) = stats {
            line += &format!(
                " {:>8} {:>8} {:>8} {:>7.3} {:>11.3}",
                opt(s.detour_mean),
                opt(s.detour_median),
                opt(s.detour_p95),
                s.direct_fraction,
                s.unreachable_fraction
            );
        }
        outln!("{line}");
    }
    if plan.setup_count() > shown.len() as u64 {
        outln!(
            "... {} more setup(s) in summary.csv",
            plan.setup_count() - shown.len() as u64
        );
    }
    for file in files {
        outln!("wrote {}", file.display());
    }
    Ok(())
}
