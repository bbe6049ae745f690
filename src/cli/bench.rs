//! `ringsweep bench`: equilibrium solves per second, GPU kernel vs CPU twin, on the same
//! standard work.

use std::time::Instant;

use anyhow::Context;
use clap::Args;
use rayon::prelude::*;
use serde::Serialize;

use ringsweep::engine::{Backend, BackendChoice, run_sweep};
use ringsweep::gpu::GpuContext;
use ringsweep::gpu::sweep::SolveTimer;
use ringsweep::healpix::pixel_centres;
use ringsweep::healpix::pixel_count;
use ringsweep::model::{ContactModel, Layout};
use ringsweep::preset::Preset;
use ringsweep::sweep::coverage::BatchInput;
use ringsweep::sweep::cpu::solve::evaluate;
use ringsweep::sweep::detour::{DetourCost, DetourProblem, DetourSetup, ReachableAxis, So3Grid};
use ringsweep::sweep::kernel_types::{
    DISSIPATION_MAX_ITERATIONS, GpuParams, LINE_SEARCH_HALVINGS, MODEL_DISSIPATION, STEP_TOLERANCE,
    gpu_setup_data,
};

use super::progress::compact;

/// Arguments of `ringsweep bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Solves per GPU measurement.
    #[arg(long, default_value_t = 1 << 22)]
    gpu_solves: u32,
    /// Solves per CPU measurement with all threads (one thread does a quarter).
    #[arg(long, default_value_t = 1 << 17)]
    cpu_solves: u32,
    /// Speed samples per setup of the whole-sweep measurement (19 setups).
    #[arg(long, default_value_t = 1 << 16)]
    sweep_samples: u32,
    /// Backend for the GPU rows: auto skips them with a warning when no adapter opens.
    #[arg(long, default_value = "auto", value_parser = ["auto", "gpu"])]
    backend: String,
}

/// One value-iteration measurement.
#[derive(Debug, Serialize)]
struct DetourBench {
    backend: &'static str,
    cells: usize,
    axes: usize,
    sweeps: u32,
    seconds: f64,
    relaxations_per_s: f64,
    adapter: String,
}

/// Value iteration on the standard problem: every HEALPix nside-4 axis at 0.5 rad/s on a
/// 15° grid, run to convergence.
fn bench_detours(backend: &Backend, threads: usize) -> anyhow::Result<DetourBench> {
    let axes: Vec<ReachableAxis> = pixel_centres(4)
        .into_iter()
        .map(|axis| ReachableAxis {
            axis,
            speed_rad_s: 0.5,
            speeds_mm_s: Vec::new(),
            ambiguous: false,
            power_mw: 0.0,
            energy_per_rad_mj: 0.0,
        })
        .collect();
    let DetourSetup::Relax(problem) =
        DetourProblem::setup(So3Grid::new(15.0), &axes, DetourCost::Time)
    else {
        anyhow::bail!("the standard detour problem does not need value iteration");
    };
    let started = Instant::now();
    let field = backend.solve_detours(&problem, 400)?;
    let seconds = started.elapsed().as_secs_f64();
    let cells = problem.grid.cell_count();
    Ok(DetourBench {
        backend: backend.name(),
        cells,
        axes: axes.len(),
        sweeps: field.sweeps,
        seconds,
        relaxations_per_s: (cells * axes.len()) as f64 * f64::from(field.sweeps) / seconds,
        adapter: match backend {
            Backend::Gpu { .. } => backend.adapter(),
            Backend::Cpu { .. } => format!("CPU twin, {threads} thread(s)"),
        },
    })
}

/// One whole sweep: what a user waits for (solves, metric stage, readback), beside the
/// solve kernel's rate on the same contact model in the same run.
#[derive(Debug, Serialize)]
struct SweepBench {
    backend: &'static str,
    preset: &'static str,
    contact: &'static str,
    setups: u64,
    speed_samples: u32,
    solves: u64,
    /// The sweep's wall time, less that of the kernel slices run within it.
    seconds: f64,
    solves_per_s: f64,
    /// The point-solve kernel's rate of this backend in this run, beside the sweep
    /// ([`KernelTiming`]).
    kernel_solves_per_s: f64,
    /// How the kernel was timed: "interleaved" or "before and after".
    kernel_timing: &'static str,
    /// Timings of the kernel in the round reported, and the solves of each.
    kernel_timings: usize,
    kernel_solves_each: u64,
    /// solves_per_s / kernel_solves_per_s: the median of [`SWEEP_ROUNDS`] rounds (the
    /// median round's figures are the ones reported).
    ratio: f64,
    /// Every round's ratio.
    round_ratios: Vec<f64>,
    /// Whether the refinement levels' solves started from their parents' ω (the kernel's
    /// start cold).
    warm_start: bool,
    adapter: String,
}

/// The standard sweep: the bundled tilt sweep (19 tilts of three rings) with point
/// contacts and `speed_samples` samples per setup, no detours.
const SWEEP_PRESET: &str = "three-rings-tilt-sweep";

/// Solves of a slice of the GPU kernel within a sweep (about 15 ms on lavapipe).
const SLICE_SOLVES: u32 = 1 << 14;

/// Rounds of the whole-sweep measurement, of which the median is reported.
const SWEEP_ROUNDS: usize = 5;

/// Sweep seconds between two slices of the kernel ([`KernelTiming::Interleaved`]).
const SLICE_EVERY_S: f64 = 0.1;

/// How the kernel's rate is taken beside a sweep, so that both see the same load. The
/// load of a shared machine moves within seconds: on lavapipe with 2 vCPUs the kernel
/// alone runs at 0.75–0.85 · 10^6 solves/s for a second or two, then at 1.2–1.4 · 10^6,
/// and back.
enum KernelTiming<'a> {
    /// Timed before and after each round (its timing after one round is the one before
    /// the next), over both: the CPU twin, whose thread pool the sweep's solves share. The
    /// rate of one timing, and its solves.
    Around(&'a dyn Fn() -> anyhow::Result<f64>, u64),
    /// Slices of the kernel within the sweep (the GPU): at a progress report (after each
    /// part of a level-0 chunk, after each refinement pass) once the sweep has run for
    /// SLICE_EVERY_S since the last slice, the device finishes what the sweep queued,
    /// then runs the slice; the slices' seconds are taken out of the sweep's. A sweep too
    /// short for one has one after it, not taken out.
    Interleaved(&'a SolveTimer, &'a GpuContext),
}

fn bench_sweep(
    backend: &Backend,
    speed_samples: u32,
    kernel: KernelTiming,
) -> anyhow::Result<SweepBench> {
    let mut preset = Preset::bundled(SWEEP_PRESET)?;
    preset.layout.contact = ContactModel::Point;
    preset.sweep.speed_samples = speed_samples;
    let plan = preset.sweep_schedule(preset.equilibrium)?;
    let never = std::sync::atomic::AtomicBool::new(false);
    let mut rounds = Vec::new();
    let mut kernel_before = match &kernel {
        KernelTiming::Around(rate, _) => rate()?,
        KernelTiming::Interleaved(..) => 0.0,
    };
    for _ in 0..SWEEP_ROUNDS {
        let mut setups = 0u64;
        let mut solves = 0u64;
        // The interleaved slices: their seconds, and the first error of one.
        let mut slices: Vec<f64> = Vec::new();
        let mut slice_error = None;
        let started = Instant::now();
        let mut last_slice = started;
        let mut progress = |_, _| {
            let KernelTiming::Interleaved(timer, ctx) = &kernel else {
                return;
            };
            if slice_error.is_some() || last_slice.elapsed().as_secs_f64() < SLICE_EVERY_S {
                return;
            }
            match timer.run(ctx) {
                Ok(seconds) => slices.push(seconds),
                Err(error) => slice_error = Some(error),
            }
            last_slice = Instant::now();
        };
        let status = run_sweep(&plan, backend, &never, &mut progress, &mut |result| {
            setups += 1;
            solves += u64::from(result.metrics.refinement.speed_samples_used);
            std::hint::black_box(result.metrics.coverage_5deg);
            Ok(())
        })?;
        let wall = started.elapsed().as_secs_f64();
        anyhow::ensure!(
            matches!(status, ringsweep::engine::SweepStatus::Completed { .. }),
            "the benchmark sweep did not complete"
        );
        if let Some(error) = slice_error {
            return Err(error).context("a slice of the kernel within the sweep");
        }
        let (seconds, kernel_solves_per_s, kernel_timings, kernel_solves_each) = match &kernel {
            KernelTiming::Around(rate, solves_each) => {
                // The same solves each time: the rate over both timings.
                let kernel_after = rate()?;
                let both = 2.0 / (1.0 / kernel_before + 1.0 / kernel_after);
                kernel_before = kernel_after;
                (wall, both, 2, *solves_each)
            }
            KernelTiming::Interleaved(timer, ctx) => {
                // The slices within the sweep, whose time it did not spend on itself.
                let within: f64 = slices.iter().sum();
                // A sweep too short for one has one after it.
                if slices.is_empty() {
                    slices.push(timer.run(ctx)?);
                }
                let slice_seconds: f64 = slices.iter().sum();
                (
                    wall - within,
                    (timer.solves() * slices.len() as u64) as f64 / slice_seconds,
                    slices.len(),
                    timer.solves(),
                )
            }
        };
        let solves_per_s = solves as f64 / seconds;
        rounds.push(SweepBench {
            backend: backend.name(),
            preset: SWEEP_PRESET,
            contact: "point",
            setups,
            speed_samples: plan.samples_per_setup,
            solves,
            seconds,
            solves_per_s,
            kernel_solves_per_s,
            kernel_timing: match kernel {
                KernelTiming::Around(..) => "before and after",
                KernelTiming::Interleaved(..) => "interleaved",
            },
            kernel_timings,
            kernel_solves_each,
            ratio: solves_per_s / kernel_solves_per_s,
            round_ratios: Vec::new(),
            warm_start: plan.params(1).warm_start != 0,
            adapter: backend.adapter(),
        });
    }
    let round_ratios: Vec<f64> = rounds.iter().map(|r| r.ratio).collect();
    rounds.sort_by(|a, b| a.ratio.total_cmp(&b.ratio));
    let mut median = rounds.swap_remove(SWEEP_ROUNDS / 2);
    median.round_ratios = round_ratios;
    Ok(median)
}

/// One measurement.
#[derive(Debug, Serialize)]
struct BenchResult {
    backend: &'static str,
    contact: &'static str,
    threads: Option<usize>,
    solves: u64,
    seconds: f64,
    solves_per_s: f64,
    adapter: String,
}

const STANDARD_PRESET: &str = "three-rings-sphere";
const NSIDE: u32 = 32;

fn input_for(layout: &Layout, solves: u32) -> BatchInput {
    let (setup, samples, speeds) = gpu_setup_data(layout, 0, 1e-3);
    BatchInput {
        params: GpuParams {
            seed_lo: 1,
            seed_hi: 0,
            samples_per_setup: solves,
            model: MODEL_DISSIPATION,
            batch_setups: 1,
            nside: NSIDE,
            pixel_count: pixel_count(NSIDE),
            target_count: 12,
            ..Default::default()
        },
        setups: vec![setup],
        samples,
        max_speeds_mm_s: speeds,
        cover: std::sync::Arc::new(ringsweep::sweep::cover::CoverTables::new(1)),
        refine: ringsweep::sweep::coverage::RefineRule::NONE,
    }
}

fn time_cpu(input: &BatchInput, threads: usize) -> anyhow::Result<f64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the CPU thread pool")?;
    let setup = &input.setups[0];
    let started = Instant::now();
    let stalls: u32 = pool.install(|| {
        (0..input.params.samples_per_setup)
            .into_par_iter()
            .map(|sample| {
                let (eval, _) = evaluate(
                    &input.params,
                    setup,
                    &input.samples,
                    &input.max_speeds_mm_s,
                    sample,
                );
                u32::from(eval.speed_rad_s == 0.0)
            })
            .sum()
    });
    let seconds = started.elapsed().as_secs_f64();
    // Use the result, so the work cannot be optimised away.
    std::hint::black_box(stalls);
    Ok(seconds)
}

/// Runs `ringsweep bench`.
pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let preset = Preset::bundled(STANDARD_PRESET)?;
    let choice = BackendChoice::from_name(&args.backend).context("--backend")?;
    let (backend, warning) = Backend::open(choice)?;
    super::note_backend_warning(warning);
    let threads = rayon::current_num_threads();
    note!(
        "work: preset {STANDARD_PRESET} ({} rings), dissipation model, f32 Newton: at most {DISSIPATION_MAX_ITERATIONS} iterations, {LINE_SEARCH_HALVINGS} halvings, step tolerance {STEP_TOLERANCE:e}; speed samples on the box surface; binned into HEALPix nside {NSIDE}",
        preset.layout.rings.len()
    );
    let mut results = Vec::new();
    for (contact_name, contact) in [
        ("point", ContactModel::Point),
        ("patch", ContactModel::Patch { samples: 5 }),
    ] {
        let layout = Layout {
            contact,
            ..preset.layout.clone()
        };
        if let Backend::Gpu { ctx, kernels, .. } = &backend {
            let input = input_for(&layout, args.gpu_solves);
            let seconds = kernels.time_solve(ctx, &input)?;
            results.push(BenchResult {
                backend: "gpu",
                contact: contact_name,
                threads: None,
                solves: u64::from(args.gpu_solves),
                seconds,
                solves_per_s: f64::from(args.gpu_solves) / seconds,
                adapter: ctx.describe(),
            });
        }
        for n in [1, threads] {
            let solves = if n == 1 {
                (args.cpu_solves / 4).max(1)
            } else {
                args.cpu_solves
            };
            let input = input_for(&layout, solves);
            let seconds = time_cpu(&input, n)?;
            results.push(BenchResult {
                backend: "cpu",
                contact: contact_name,
                threads: Some(n),
                solves: u64::from(solves),
                seconds,
                solves_per_s: f64::from(solves) / seconds,
                adapter: format!("CPU twin, {n} thread(s)"),
            });
            if threads == 1 {
                break;
            }
        }
    }
    // The point-solve kernel beside each round of the whole sweep: on the GPU in slices
    // within it, on the CPU before and after it.
    let point = Layout {
        contact: ContactModel::Point,
        ..preset.layout.clone()
    };
    let mut sweeps = Vec::new();
    if let Backend::Gpu { ctx, kernels, .. } = &backend {
        let timer = kernels.solve_timer(ctx, &input_for(&point, SLICE_SOLVES))?;
        // The first run compiles the pipeline on some drivers.
        timer.run(ctx)?;
        sweeps.push(bench_sweep(
            &backend,
            args.sweep_samples,
            KernelTiming::Interleaved(&timer, ctx),
        )?);
    }
    let input = input_for(&point, args.cpu_solves);
    let rate = || -> anyhow::Result<f64> {
        Ok(f64::from(input.params.samples_per_setup) / time_cpu(&input, threads)?)
    };
    sweeps.push(bench_sweep(
        &Backend::Cpu { threads },
        (args.sweep_samples / 16).max(64),
        KernelTiming::Around(&rate, u64::from(args.cpu_solves)),
    )?);
    let mut detours = Vec::new();
    if matches!(backend, Backend::Gpu { .. }) {
        detours.push(bench_detours(&backend, threads)?);
    }
    detours.push(bench_detours(&Backend::Cpu { threads }, threads)?);
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({ "results": results, "sweep": sweeps, "value_iteration": detours })
            )?
        );
    } else {
        outln!(
            "{:<8} {:<8} {:>8} {:>10} {:>9} {:>12}  adapter",
            "backend",
            "contact",
            "threads",
            "solves",
            "seconds",
            "solves/s"
        );
        for r in &results {
            outln!(
                "{:<8} {:<8} {:>8} {:>10} {:>9.3} {:>12}  {}",
                r.backend,
                r.contact,
                r.threads
                    .map(|t| t.to_string())
                    .unwrap_or_else(|| "-".to_owned()),
                r.solves,
                r.seconds,
                compact(r.solves_per_s),
                r.adapter
            );
        }
        outln!();
        outln!(
            "whole sweep ({SWEEP_PRESET}, point contacts, no detours: solves of every refinement level, metric stage, readback) beside the point-solve kernel (cold starts); refinement levels start warm from their parents' omega: {}",
            sweeps.iter().any(|w| w.warm_start)
        );
        outln!(
            "{:<8} {:>7} {:>8} {:>10} {:>9} {:>12} {:>12} {:>7}  adapter",
            "backend",
            "setups",
            "samples",
            "solves",
            "seconds",
            "solves/s",
            "kernel/s",
            "ratio"
        );
        for w in &sweeps {
            outln!(
                "{:<8} {:>7} {:>8} {:>10} {:>9.3} {:>12} {:>12} {:>7.2}  {}",
                w.backend,
                w.setups,
                w.speed_samples,
                w.solves,
                w.seconds,
                compact(w.solves_per_s),
                compact(w.kernel_solves_per_s),
                w.ratio,
                w.adapter
            );
            outln!(
                "         ratio, median of {SWEEP_ROUNDS} rounds (the kernel timed {}{}): {}",
                w.kernel_timing,
                if w.kernel_timing == "interleaved" {
                    format!(
                        ": {} slices of {} solves within the sweep in the round reported, their time taken out of the sweep's",
                        w.kernel_timings, w.kernel_solves_each
                    )
                } else {
                    format!(" each sweep, {} solves each time", w.kernel_solves_each)
                },
                w.round_ratios
                    .iter()
                    .map(|r| format!("{r:.2}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        outln!();
        outln!(
            "value iteration (cell-axis relaxations; grid 15 deg, HEALPix nside-4 axes, to convergence)"
        );
        outln!(
            "{:<8} {:>8} {:>6} {:>7} {:>9} {:>14}  adapter",
            "backend",
            "cells",
            "axes",
            "sweeps",
            "seconds",
            "relaxations/s"
        );
        for d in &detours {
            outln!(
                "{:<8} {:>8} {:>6} {:>7} {:>9.3} {:>14}  {}",
                d.backend,
                d.cells,
                d.axes,
                d.sweeps,
                d.seconds,
                compact(d.relaxations_per_s),
                d.adapter
            );
        }
    }
    Ok(())
}
