//! The CPU backend: a whole batch through the twins, in the order the GPU dispatches its
//! kernels (solve, select, cover, pairs, refinement, gap, metrics), setups in parallel.

use glam::Vec3;
use rayon::prelude::*;

use super::metrics::metrics;
use super::pairs::pairs;
use super::select::{WinnerMap, select};
use super::solve::{SolveOutcome, evaluate_from, record_translation};
use crate::sweep::coverage::*;
use crate::sweep::kernel_types::*;

/// Evaluations between two polls of the cancel flag in the CPU twin (tens of
/// milliseconds of work).
pub const CPU_POLL_EVALS: u32 = 1 << 14;

/// The CPU twin of a whole batch: solve, select, cover, pairs, refinement and metrics per
/// setup, as the GPU does them (rayon over setups and samples).
pub fn run_batch_cpu(input: &BatchInput) -> BatchOutput {
    let never = std::sync::atomic::AtomicBool::new(false);
    let solved = std::sync::atomic::AtomicU64::new(0);
    run_batch_cpu_until(input, &never, &solved).unwrap_or_default()
}

/// One setup's accumulating results in the CPU twin.
struct SetupState {
    bits: Vec<u32>,
    winner: Vec<u32>,
    keys: Vec<u32>,
    stats: SetupCounters,
    unambiguous: Vec<u32>,
    translation: Vec<u32>,
    energy_keys: Vec<u32>,
    energy_winner: Vec<u32>,
}

impl SetupState {
    fn new(input: &BatchInput) -> Self {
        let pixels = input.params.pixel_count as usize;
        Self {
            bits: vec![0; pixels],
            winner: vec![0; pixels],
            keys: vec![0; input.cover.target_count()],
            stats: SetupCounters::default(),
            unambiguous: vec![0; pixels],
            energy_keys: vec![0; pixels],
            energy_winner: vec![0; pixels],
            translation: if input.params.free_count > 0 {
                vec![0; pixels]
            } else {
                Vec::new()
            },
        }
    }

    /// Folds solved samples (`samples[i]` solved as `results[i]`) into the maps, keys and
    /// counters: the binning of solve.wgsl, select.wgsl and cover_*.wgsl.
    fn fold(
        &mut self,
        input: &BatchInput,
        setup: &GpuSetup,
        samples: &[u32],
        results: &[(GpuEval, SolveOutcome)],
    ) -> Vec<GpuEval> {
        let nside = input.params.nside;
        for (eval, outcome) in results {
            self.stats.stalled += u32::from(eval.speed_rad_s == 0.0);
            self.stats.unconverged += u32::from(!outcome.converged);
            self.stats.max_iterations = self.stats.max_iterations.max(outcome.iterations);
            let ambiguous = outcome.ambiguity_deg > AMBIGUOUS_SOLVE_DEG;
            self.stats.ambiguous += u32::from(ambiguous);
            if !ambiguous && eval.speed_rad_s > 0.0 {
                let bits = eval.speed_rad_s.to_bits();
                for pixel in eval.map_pixels(nside) {
                    let pixel = pixel as usize;
                    self.unambiguous[pixel] = self.unambiguous[pixel].max(bits);
                }
            }
            if input.params.free_count > 0 {
                record_translation(
                    setup,
                    outcome.omega_rad_s,
                    outcome.velocity_mm_s,
                    nside,
                    &mut self.translation,
                    &mut self.stats,
                );
            }
        }
        let evals: Vec<GpuEval> = results.iter().map(|(e, _)| *e).collect();
        select(
            nside,
            &evals,
            samples,
            &mut WinnerMap {
                words: &mut self.bits,
                winner: &mut self.winner,
            },
            &mut WinnerMap {
                words: &mut self.energy_keys,
                winner: &mut self.energy_winner,
            },
        );
        input.cover.fold(&evals, &mut self.keys);
        evals
    }

    /// The metric reduction now (the gap flooded afresh, where a target has no key: with
    /// a key everywhere, every distance is a key's).
    fn metrics(&self, input: &BatchInput) -> GpuMetrics {
        let flooded = if self.keys.contains(&0) {
            input.cover.flood(&self.keys)
        } else {
            vec![0; self.keys.len()]
        };
        let nearest = input.cover.nearest_cos(&self.keys, &flooded);
        metrics(&self.keys, &nearest, &self.bits)
    }
}

/// Solves `samples` of `setup` (rayon), sample `samples[i]` from `starts[i]`
/// ([`evaluate_from`]), polling `cancel` and adding to `solved` every CPU_POLL_EVALS.
fn solve_samples(
    input: &BatchInput,
    setup: &GpuSetup,
    samples: &[u32],
    starts: &[Vec3],
    cancel: &std::sync::atomic::AtomicBool,
    solved: &std::sync::atomic::AtomicU64,
) -> Option<Vec<(GpuEval, SolveOutcome)>> {
    let contact = &input.samples
        [setup.sample_start as usize..(setup.sample_start + setup.sample_count) as usize];
    let max_speeds = &input.max_speeds_mm_s
        [setup.ring_start as usize..(setup.ring_start + setup.ring_count) as usize];
    let mut results = Vec::with_capacity(samples.len());
    let poll = CPU_POLL_EVALS as usize;
    for (piece, piece_starts) in samples.chunks(poll).zip(starts.chunks(poll)) {
        if cancel.load(std::sync::atomic::Ordering::Relaxed) {
            return None;
        }
        results.par_extend(piece.par_iter().zip(piece_starts).map(|(&sample, &start)| {
            evaluate_from(&input.params, setup, contact, max_speeds, sample, start)
        }));
        solved.fetch_add(piece.len() as u64, std::sync::atomic::Ordering::Relaxed);
    }
    Some(results)
}

/// The refinement list of one setup: the children of its last level's flagged samples,
/// in order, and per child its parent's position in that level (whose ω the child's solve
/// starts from: [`GpuParams::warm_start`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LevelList {
    /// The children, in order.
    pub samples: Vec<u32>,
    /// Per child: its parent's position in the last level.
    pub parents: Vec<u32>,
}

/// The children of the flagged `samples` (a setup's last level), in order.
pub fn refinement_list(
    grid: &crate::sweep::speed_grid::SpeedGrid,
    samples: &[u32],
    flags: &[bool],
) -> LevelList {
    let mut list = LevelList::default();
    for (position, (&sample, _)) in samples
        .iter()
        .zip(flags)
        .enumerate()
        .filter(|(_, (_, flagged))| **flagged)
    {
        for child in grid.children(sample).into_iter().flatten() {
            list.samples.push(child);
            list.parents.push(position as u32);
        }
    }
    list
}

/// The ω each solve of a level ended at, where its children's warm starts begin (zero:
/// a cold start, as the GPU's warm store without `warm_start`).
fn warm_omegas(params: &GpuParams, results: &[(GpuEval, SolveOutcome)]) -> Vec<Vec3> {
    let warm = params.warm_start != 0;
    results
        .iter()
        .map(|(_, outcome)| {
            if warm {
                outcome.omega_rad_s
            } else {
                Vec3::ZERO
            }
        })
        .collect()
}

/// [`run_batch_cpu`], polling `cancel` every [`CPU_POLL_EVALS`] evaluations of a setup
/// (`None` when it was set) and counting the evaluations solved so far in `solved` (for
/// progress while the batch runs).
pub fn run_batch_cpu_until(
    input: &BatchInput,
    cancel: &std::sync::atomic::AtomicBool,
    solved: &std::sync::atomic::AtomicU64,
) -> Option<BatchOutput> {
    let n = input.params.samples_per_setup;
    let grid = input.grid();
    let rule = input.refine;
    let targets = input.cover.target_count() as u32;
    let per_setup: Vec<(SetupState, GpuMetrics, Refinement)> = input
        .setups
        .par_iter()
        .map(|setup| {
            let mut state = SetupState::new(input);
            // Level 0, in chunks as the GPU cuts it (orthogonality pairs within a chunk).
            let mut level0 = Vec::with_capacity(n as usize);
            let mut omegas = Vec::with_capacity(n as usize);
            let mut orthogonality = 0.0f32;
            let mut offset = 0;
            while offset < n {
                let count = EVALS_PER_CHUNK.min(n - offset);
                let samples: Vec<u32> = (offset..offset + count).collect();
                let cold = vec![Vec3::ZERO; samples.len()];
                let results = solve_samples(input, setup, &samples, &cold, cancel, solved)?;
                omegas.extend(warm_omegas(&input.params, &results));
                let evals = state.fold(input, setup, &samples, &results);
                orthogonality = orthogonality.max(pairs(&evals, offset, n));
                level0.extend(evals);
                offset += count;
            }
            state.stats.orthogonality_bits = orthogonality.to_bits();
            let mut m = state.metrics(input);
            let mut refinement = Refinement {
                speed_samples_used: n,
                converged: true,
                ..Default::default()
            };
            if let Some(grid) = grid.filter(|_| rule.budget > n) {
                let (refine_cos, fan_cos) = (input.params.refine_cos, input.params.fan_cos);
                let mut samples: Vec<u32> = (0..n).collect();
                let mut flags = super::refine::level0_flags(&grid, &level0, refine_cos, fan_cos);
                let mut calm = 0;
                loop {
                    let list = refinement_list(&grid, &samples, &flags.refine);
                    if list.samples.is_empty() {
                        // Nothing left to refine, unless flagged cells are at the deepest
                        // level.
                        refinement.converged = !flags.refine.contains(&true);
                        break;
                    }
                    if refinement.speed_samples_used as usize + list.samples.len()
                        > rule.budget as usize
                    {
                        refinement.converged = false;
                        break;
                    }
                    let starts: Vec<Vec3> =
                        list.parents.iter().map(|&p| omegas[p as usize]).collect();
                    let results =
                        solve_samples(input, setup, &list.samples, &starts, cancel, solved)?;
                    omegas = warm_omegas(&input.params, &results);
                    let evals = state.fold(input, setup, &list.samples, &results);
                    refinement.speed_samples_used += list.samples.len() as u32;
                    refinement.levels += 1;
                    let before = convergence_metrics(&m, targets);
                    m = state.metrics(input);
                    let (done, coverage, gap) =
                        rule.converged(before, convergence_metrics(&m, targets));
                    refinement.coverage_change = coverage;
                    refinement.max_gap_change_deg = gap;
                    flags = super::refine::sibling_flags(&grid, &evals, refine_cos, fan_cos);
                    // A level that left a fan is not calm (FAN_FACTOR).
                    calm = if done && !flags.fan { calm + 1 } else { 0 };
                    refinement.converged = calm >= CALM_LEVELS;
                    if refinement.converged {
                        break;
                    }
                    samples = list.samples;
                }
            }
            Some((state, m, refinement))
        })
        .collect::<Option<Vec<_>>>()?;
    let mut out = BatchOutput::default();
    for (state, m, refinement) in per_setup {
        out.unambiguous_speed_bits.extend(state.unambiguous);
        out.map_speed_bits.extend(state.bits);
        out.map_winner.extend(state.winner);
        out.energy_keys.extend(state.energy_keys);
        out.energy_winner.extend(state.energy_winner);
        out.stats.push(state.stats);
        out.metrics.push(m);
        out.translation_bits.extend(state.translation);
        out.refinement.push(refinement);
    }
    Some(out)
}
