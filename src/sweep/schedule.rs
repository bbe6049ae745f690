//! A sweep schedule: the setups of a sweep, the speed sampling and coverage grids, cut into
//! batches that both backends compute, and the per-setup results they yield.

use super::config::{CoverageConfig, SweepSpec};
use crate::model::EquilibriumModel;

use super::coverage::{
    BatchInput, BatchOutput, RefineRule, Refinement, SetupMetrics, TranslationMetrics,
    batch_setups, energy_statistics,
};
use super::cpu::solve::{evaluate, speed_vector};
use super::detour::{AxisChoice, ReachableAxis};
use super::kernel_types::{
    AMBIGUOUS_SOLVE_DEG, GpuParams, MAX_RINGS, MAX_SAMPLES_PER_SETUP, MODEL_DISSIPATION,
    MODEL_PAPER, WARM_START_MAX_SAMPLES, energy_from_key, gpu_setup_data,
};
use super::setup::{Setup, SetupError, SetupSpace};
use crate::healpix::pixel_count;

/// A preset that cannot be swept.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// Bad setup space.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The paper model has no twist mode.
    #[error(
        "preset {preset} sets [model] motion = \"twist\", which the paper's averaging model does not have; sweep it with the dissipation model"
    )]
    Twist {
        /// Preset name.
        preset: String,
    },
    /// Too many rings or samples for the kernels.
    #[error("{what} is {value}; the sweep kernels support at most {max}")]
    Limit {
        /// What is too large.
        what: &'static str,
        /// The value.
        value: usize,
        /// The limit.
        max: usize,
    },
}

/// Everything needed to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepSchedule {
    /// The setups swept: every combination of ring tilts and contact points.
    pub space: SetupSpace,
    /// Equilibrium model solved.
    pub model: EquilibriumModel,
    /// Seed of the random speed samples (and of the detour statistics' random rotations).
    pub seed: u64,
    /// Speed samples per setup at level 0.
    pub samples_per_setup: u32,
    /// The speed grid of the samples (`None`: random samples, no refinement).
    pub grid: Option<super::speed_grid::SpeedGrid>,
    /// Coverage settings.
    pub coverage: CoverageConfig,
    /// The target grid and the metric stage's tables.
    pub cover: std::sync::Arc<super::cover::CoverTables>,
    /// Setups per batch.
    pub batch_setups: u32,
    /// Twist mode: orthonormal free translation directions (empty: rotation only).
    pub free_directions: Vec<glam::DVec3>,
    /// The setups this run computes (all of them, or one shard's share).
    pub setups: std::ops::Range<u64>,
}

/// One share of a sweep for a cluster job: shard `index` (1-based) of `count`, a
/// contiguous range of setups in setup order. Its setups get exactly the results a full
/// run gives them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// Which share, 1..=count.
    pub index: u64,
    /// How many shares.
    pub count: u64,
}

impl Shard {
    /// The setups of this shard among `setups` in all: [⌊(k−1)S/N⌋, ⌊kS/N⌋).
    pub fn range(&self, setups: u64) -> std::ops::Range<u64> {
        let at = |k: u64| (u128::from(k) * u128::from(setups) / u128::from(self.count)) as u64;
        at(self.index - 1)..at(self.index)
    }
}

/// One setup's results.
#[derive(Clone, Debug, PartialEq)]
pub struct SetupResult {
    /// The setup (tilts, directions, layout).
    pub setup: Setup,
    /// Its metrics.
    pub metrics: SetupMetrics,
    /// Largest |ω| per pixel (rad/s), 0 where not reached.
    pub map_speed_rad_s: Vec<f32>,
    /// Winner per pixel: 1 + 2·sample + (1 for −ω), 0 where not reached.
    pub map_winner: Vec<u32>,
    /// Twist mode: largest |v| (mm/s) per pixel of translation direction, 0 where none.
    pub translation_speed_mm_s: Option<Vec<f32>>,
    /// Largest |ω| per pixel reached by an unambiguous solve (rad/s), 0 where only
    /// ambiguous solves (or none) reach it.
    pub unambiguous_speed_rad_s: Vec<f32>,
    /// Least frictional energy per radian per pixel (mJ/rad) over the solves whose axis
    /// lies in it, NaN where not reached (MODEL.md §8).
    pub energy_per_rad_mj: Vec<f32>,
    /// Winner of the energy map per pixel, coded as `map_winner`.
    pub energy_winner: Vec<u32>,
}

impl SweepSchedule {
    /// The reachable axes of a setup's coverage map, coarsened to HEALPix `axis_nside`:
    /// per coarse pixel the fastest winner of its fine pixels, or the winner of the energy
    /// map with the least energy per radian, or both (`choice`), each with the exact axis, belt
    /// speeds and power of that sample (regenerated and re-solved, as the kernel did).
    pub fn reachable_axes(
        &self,
        result: &SetupResult,
        axis_nside: u32,
        choice: AxisChoice,
    ) -> Vec<ReachableAxis> {
        let fine = self.coverage.nside;
        let shift = 2 * (fine.trailing_zeros() - axis_nside.min(fine).trailing_zeros());
        // Per coarse pixel: (fastest speed, its winner), (least energy, its winner).
        type Best = (f32, u32);
        let mut best: std::collections::BTreeMap<u32, (Best, Best)> = Default::default();
        for pixel in 0..result.map_winner.len() {
            let (speed, winner) = (result.map_speed_rad_s[pixel], result.map_winner[pixel]);
            if !(speed > 0.0 && winner > 0) {
                continue;
            }
            let coarse = (pixel as u32) >> shift;
            let entry = best.entry(coarse).or_insert(((0.0, 0), (f32::INFINITY, 0)));
            if speed > entry.0.0 {
                entry.0 = (speed, winner);
            }
            let (energy, energy_winner) =
                (result.energy_per_rad_mj[pixel], result.energy_winner[pixel]);
            if energy_winner > 0 && energy < entry.1.0 {
                entry.1 = (energy, energy_winner);
            }
        }
        let winners: Vec<u32> = best
            .values()
            .flat_map(|&((_, fastest), (_, least_energy))| {
                let (first, second) = match choice {
                    AxisChoice::Fastest => (fastest, None),
                    AxisChoice::LeastEnergy if least_energy > 0 => (least_energy, None),
                    AxisChoice::LeastEnergy => (fastest, None),
                    AxisChoice::FastestAndLeastEnergy => (
                        fastest,
                        (least_energy > 0 && least_energy != fastest).then_some(least_energy),
                    ),
                };
                std::iter::once(first).chain(second)
            })
            .collect();
        let (setup, samples, max_speeds) = gpu_setup_data(
            &result.setup.layout,
            result.setup.index as u32,
            self.coverage.stall_rel,
        );
        let params = self.params(1);
        winners
            .into_iter()
            .map(|winner| {
                let sample = (winner - 1) / 2;
                let sign = if (winner - 1) % 2 == 1 { -1.0 } else { 1.0 };
                let (eval, outcome) = evaluate(&params, &setup, &samples, &max_speeds, sample);
                let speeds = speed_vector(&params, &setup, &max_speeds, sample);
                let speed_rad_s = f64::from(eval.speed_rad_s);
                let energy_per_rad_mj = f64::from(eval.energy_mj_per_rad);
                ReachableAxis {
                    axis: glam::Vec3::from_array(eval.axis).as_dvec3() * sign,
                    speed_rad_s,
                    speeds_mm_s: speeds[..setup.ring_count as usize]
                        .iter()
                        .map(|s| f64::from(*s) * sign)
                        .collect(),
                    ambiguous: outcome.ambiguity_deg > AMBIGUOUS_SOLVE_DEG,
                    power_mw: energy_per_rad_mj * speed_rad_s,
                    energy_per_rad_mj,
                }
            })
            .collect()
    }

    /// Plans the sweep of `spec` with `model`.
    pub fn new(spec: &SweepSpec, model: EquilibriumModel) -> Result<Self, PlanError> {
        let free_directions = match spec.motion {
            crate::model::Motion::Rotation => Vec::new(),
            crate::model::Motion::Twist(_) if model == EquilibriumModel::Paper => {
                return Err(PlanError::Twist {
                    preset: spec.name.to_owned(),
                });
            }
            crate::model::Motion::Twist(basis) => basis.clone(),
        };
        let space = SetupSpace::new(spec)?;
        let rings = space.ring_count();
        if rings > MAX_RINGS {
            return Err(PlanError::Limit {
                what: "the number of rings",
                value: rings,
                max: MAX_RINGS,
            });
        }
        let samples = rings * spec.layout.contact.samples_per_ring() as usize;
        if samples > MAX_SAMPLES_PER_SETUP {
            return Err(PlanError::Limit {
                what: "rings × patch samples",
                value: samples,
                max: MAX_SAMPLES_PER_SETUP,
            });
        }
        let coverage = *spec.coverage;
        let cover = std::sync::Arc::new(super::cover::CoverTables::new(coverage.target_nside));
        let grid = Some(super::speed_grid::SpeedGrid::new(
            rings as u32,
            spec.sweep.speed_samples,
        ))
        .filter(|g| g.is_grid())
        .map(|g| super::speed_grid::SpeedGrid {
            max_level: g.max_level.min(coverage.refine_levels),
            ..g
        });
        let samples_per_setup = grid.map_or(spec.sweep.speed_samples, |g| g.level0_count());
        let batch = batch_setups(
            samples_per_setup,
            pixel_count(coverage.nside),
            cover.target_count() as u32,
        );
        Ok(Self {
            model,
            seed: spec.sweep.seed,
            samples_per_setup,
            grid,
            coverage,
            cover,
            batch_setups: batch,
            free_directions,
            setups: 0..space.count(),
            space,
        })
    }

    /// Restricts the plan to one shard's setups.
    pub fn restrict_to(&mut self, shard: Shard) {
        self.setups = shard.range(self.space.count());
    }

    /// Number of setups this run computes (a shard's share, or all).
    pub fn setup_count(&self) -> u64 {
        self.setups.end - self.setups.start
    }

    /// Total equilibrium solves.
    pub fn total_solves(&self) -> u64 {
        self.setup_count() * u64::from(self.samples_per_setup)
    }

    /// Coverage-map pixels per setup.
    pub fn pixel_count(&self) -> u32 {
        pixel_count(self.coverage.nside)
    }

    /// Parameters common to every chunk.
    pub fn params(&self, batch_setups: u32) -> GpuParams {
        let mut free_dirs = [[0.0f32; 4]; 3];
        for (slot, d) in free_dirs.iter_mut().zip(&self.free_directions) {
            let v = d.as_vec3();
            *slot = [v.x, v.y, v.z, 0.0];
        }
        GpuParams {
            free_count: self.free_directions.len().min(3) as u32,
            free_dirs,
            seed_lo: self.seed as u32,
            seed_hi: (self.seed >> 32) as u32,
            samples_per_setup: self.samples_per_setup,
            model: match self.model {
                EquilibriumModel::Dissipation => MODEL_DISSIPATION,
                EquilibriumModel::Paper => MODEL_PAPER,
            },
            batch_setups,
            nside: self.coverage.nside,
            pixel_count: self.pixel_count(),
            target_count: self.cover.target_count() as u32,
            grid_m: self.grid.map_or(0, |g| g.m),
            grid_max_level: self.grid.map_or(0, |g| g.max_level),
            refine_cos: self.coverage.refine_deg.to_radians().cos() as f32,
            fan_cos: (crate::sweep::coverage::FAN_FACTOR * self.coverage.refine_deg)
                .min(180.0)
                .to_radians()
                .cos() as f32,
            warm_start: u32::from(self.warm_start()),
            ..Default::default()
        }
    }

    /// Whether a refinement level's solves start from their parents' ω
    /// ([`GpuParams::warm_start`]): dissipation solves in rotation mode that refine, with
    /// at most WARM_START_MAX_SAMPLES level-0 samples per setup. A function of the sweep
    /// alone, not of its batching, so that shards merge identically.
    fn warm_start(&self) -> bool {
        self.model == EquilibriumModel::Dissipation
            && self.free_directions.is_empty()
            && self.refine_rule().budget > self.samples_per_setup
            && self.samples_per_setup <= WARM_START_MAX_SAMPLES
    }

    /// When a setup's refinement stops.
    pub fn refine_rule(&self) -> RefineRule {
        match self.grid {
            Some(grid) if grid.max_level > 0 => RefineRule {
                tolerance: self.coverage.tolerance,
                gap_tolerance_deg: self.coverage.gap_tolerance_deg,
                budget: self
                    .samples_per_setup
                    .saturating_mul(self.coverage.refine_budget),
                list_budget_bytes: crate::sweep::coverage::LIST_BUDGET_BYTES,
            },
            _ => RefineRule::NONE,
        }
    }

    /// The setups `first..first + count` and their kernel input.
    pub fn batch(&self, first: u64, count: u32) -> Result<(Vec<Setup>, BatchInput), PlanError> {
        let mut setups = Vec::new();
        let mut input = BatchInput {
            params: self.params(count),
            setups: Vec::new(),
            samples: Vec::new(),
            max_speeds_mm_s: Vec::new(),
            cover: self.cover.clone(),
            refine: self.refine_rule(),
        };
        for index in first..first + u64::from(count) {
            let setup = self.space.setup(index)?;
            let (mut record, samples, speeds) =
                gpu_setup_data(&setup.layout, index as u32, self.coverage.stall_rel);
            record.sample_start = input.samples.len() as u32;
            record.ring_start = input.max_speeds_mm_s.len() as u32;
            input.setups.push(record);
            input.samples.extend(samples);
            input.max_speeds_mm_s.extend(speeds);
            setups.push(setup);
        }
        Ok((setups, input))
    }

    /// Splits a backend's batch output into per-setup results.
    pub fn results(&self, setups: Vec<Setup>, output: &BatchOutput) -> Vec<SetupResult> {
        let pixels = self.pixel_count() as usize;
        setups
            .into_iter()
            .enumerate()
            .map(|(i, setup)| {
                let bits = &output.map_speed_bits[i * pixels..(i + 1) * pixels];
                let unambiguous: Vec<f32> = output.unambiguous_speed_bits
                    [i * pixels..(i + 1) * pixels]
                    .iter()
                    .map(|b| f32::from_bits(*b))
                    .collect();
                let stats = &output.stats[i];
                let refinement = output.refinement.get(i).copied().unwrap_or(Refinement {
                    speed_samples_used: self.samples_per_setup,
                    converged: true,
                    ..Default::default()
                });
                let mut metrics = SetupMetrics::from_reduction(
                    &output.metrics[i],
                    stats,
                    refinement.speed_samples_used,
                    self.cover.target_count() as u32,
                );
                metrics.refinement = refinement;
                let translation: Option<Vec<f32>> = (!self.free_directions.is_empty()).then(|| {
                    output.translation_bits[i * pixels..(i + 1) * pixels]
                        .iter()
                        .map(|b| f32::from_bits(*b))
                        .collect()
                });
                let energy: Vec<f32> = output.energy_keys[i * pixels..(i + 1) * pixels]
                    .iter()
                    .map(|&key| energy_from_key(key))
                    .collect();
                (
                    metrics.energy_per_rad_mean_mj,
                    metrics.energy_per_rad_median_mj,
                ) = energy_statistics(&energy);
                metrics.ambiguous_only_pixels = bits
                    .iter()
                    .zip(&unambiguous)
                    .filter(|(b, u)| **b > 0 && **u == 0.0)
                    .count() as u32;
                if let Some(map) = &translation {
                    metrics.translation = Some(TranslationMetrics {
                        pure_translation_fraction: f64::from(stats.pure_translations)
                            / f64::from(refinement.speed_samples_used.max(1)),
                        pure_translation_speed_max_mm_s: f64::from(f32::from_bits(
                            stats.pure_translation_speed_max_bits,
                        )),
                        translation_speed_max_mm_s: f64::from(
                            map.iter().cloned().fold(0.0, f32::max),
                        ),
                        translation_pixels: map.iter().filter(|v| **v > 0.0).count() as u32,
                    });
                }
                SetupResult {
                    metrics,
                    translation_speed_mm_s: translation,
                    map_speed_rad_s: bits.iter().map(|b| f32::from_bits(*b)).collect(),
                    map_winner: output.map_winner[i * pixels..(i + 1) * pixels].to_vec(),
                    unambiguous_speed_rad_s: unambiguous,
                    energy_per_rad_mj: energy,
                    energy_winner: output.energy_winner[i * pixels..(i + 1) * pixels].to_vec(),
                    setup,
                }
            })
            .collect()
    }
}
