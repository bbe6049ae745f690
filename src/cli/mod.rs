//! Subcommands. Each returns `anyhow::Result`; `main` prints the error chain on one line.

#[macro_use]
pub mod streams;

mod bench;
mod command;
mod compare;
pub mod gui;
mod merge;
mod models;
mod plan;
mod progress;
mod reach;
mod render;
mod solve;
mod study;
mod sweep;
mod tour;

use clap::{Parser, Subcommand};

/// Parses comma-separated finite numbers given to `flag`.
fn parse_finite_list(flag: &str, text: &str) -> anyhow::Result<Vec<f64>> {
    text.split(',')
        .map(|item| match item.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => anyhow::bail!("{flag}: `{}` is not a finite number", item.trim()),
        })
        .collect()
}

/// Prints the backend's fallback warning (no GPU adapter: the CPU twin), once; the figures'
/// renderer then falls back to the CPU quietly.
fn note_backend_warning(warning: Option<String>) {
    if let Some(warning) = warning {
        note!("{warning}");
        ringsweep::gpu::context::mark_no_adapter_reported();
    }
}

/// Motion model, sweeps and figures for Roller Rings active-surface hands.
///
/// With no command: the explorer window on a bundled preset when a display exists,
/// otherwise that preset's sweep and figures written to ./ringsweep-out/.
#[derive(Debug, Parser)]
#[command(name = "ringsweep", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Solve one equilibrium: the object's angular velocity for given belt speeds.
    Solve(solve::SolveArgs),
    /// List the bundled presets with their descriptions.
    Presets,
    /// Sweep a preset: coverage maps and metrics per setup, written to a folder.
    Sweep(sweep::SweepArgs),
    /// Join the folders of a sharded sweep (`sweep --shard K/N`) into one sweep's folder.
    Merge(merge::MergeArgs),
    /// Equilibrium solves per second: GPU kernel and CPU twin on the same work.
    Bench(bench::BenchArgs),
    /// The best plan found to turn the object about a hand-frame axis, with belt commands.
    Plan(plan::PlanArgs),
    /// Which axes the rings reach at every orientation of the object (contacts re-found
    /// as it turns), with usable, full-rank and detour statistics and the time it took.
    Reach(reach::ReachArgs),
    /// The fastest belt speeds that turn the object about a hand-frame axis.
    #[command(name = "command")]
    Inverse(command::CommandArgs),
    /// The design study: metrics and detours against tilt for 2, 3 and 4 rings.
    Study(study::StudyArgs),
    /// Presets side by side: a metrics table and a figure of their coverage maps.
    Compare(compare::CompareArgs),
    /// The angle between the dissipation and paper answers over all speed directions.
    Models(models::ModelsArgs),
    /// The interactive explorer in a desktop window.
    Gui(gui::GuiArgs),
    /// An explorer view drawn offscreen to PNG (no window or display needed).
    Render(render::RenderArgs),
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    let Some(command) = cli.command else {
        return gui::run_default();
    };
    match command {
        Command::Gui(args) => gui::run(&args),
        Command::Render(args) => render::run(&args),
        Command::Solve(args) => solve::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Merge(args) => merge::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Plan(args) => plan::run(&args),
        Command::Reach(args) => reach::run(&args),
        Command::Inverse(args) => command::run(&args),
        Command::Study(args) => study::run(&args),
        Command::Compare(args) => compare::run(&args),
        Command::Models(args) => models::run(&args),
        Command::Presets => list_presets(),
    }
}

fn list_presets() -> anyhow::Result<()> {
    let width = ringsweep::preset::BUNDLED
        .iter()
        .map(|(name, _)| name.len())
        .max()
        .unwrap_or(0);
    for (name, _) in ringsweep::preset::BUNDLED {
        // Bundled presets are validated by the test suite; show an error rather than hide one.
        let description = match ringsweep::preset::Preset::bundled(name) {
            Ok(preset) => preset.description,
            Err(error) => format!("(invalid: {error})"),
        };
        outln!("{name:<width$}  {description}");
    }
    Ok(())
}
