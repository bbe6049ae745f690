//! The GPU backend of a sweep batch: buffers, the kernels in chunked dispatches, and the
//! readback of the per-setup summaries (coverage maps, counters, metrics) — never of the
//! per-evaluation records, which stay on the device. Large read-only inputs are bound as
//! textures (`table`, `copy_rows`; `texel()` in common.wgsl): llvmpipe fetches a texel
//! about ten times faster than it loads storage-buffer words, and real GPUs cache them.

use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;
use wgpu::util::DeviceExt;

use super::context::{GpuContext, GpuError};
use super::shaders::{Specialisation, assemble};
use crate::sweep::config::MAX_COVERAGE_NSIDE;
use crate::sweep::cover::GatherSplit;
use crate::sweep::coverage::{
    BatchInput, BatchOutput, CALM_LEVELS, EVALS_PER_CHUNK, LIST_BUDGET_BYTES, LIST_ENTRY_BYTES,
    MAP_BUDGET_BYTES, MAP_BYTES_PER_PIXEL, Refinement, TARGET_BUDGET_BYTES, convergence_metrics,
};
use crate::sweep::cpu::batch::{LevelList, refinement_list};

use crate::sweep::cover::{BUCKET_ROW, JUMP_STEPS};
use crate::sweep::kernel_types::{
    GpuCoverParams, GpuEval, GpuMetrics, GpuParams, LOOP_CANARY_TRIPS, METRIC_WORDS,
    STATS_PER_SETUP, SetupCounters, TEXTURE_WIDTH, WORKGROUP_SIZE, group_stride,
};

// The textures of a batch stay within the 8192 rows every WebGPU device allows: a chunk's
// records and evaluation copy (two texels per evaluation), a level's list, the targets'
// and buckets' words (by their budgets) and the maps' copies (by the map budget, or one
// setup at the largest nside).
const _: () = {
    const fn rows(texels: u64) -> u64 {
        texels.div_ceil(TEXTURE_WIDTH as u64)
    }
    assert!(TEXTURE_WIDTH <= 8192);
    assert!(rows(2 * EVALS_PER_CHUNK as u64) <= 8192);
    assert!(rows(LIST_BUDGET_BYTES / LIST_ENTRY_BYTES) <= 8192);
    assert!(rows(TARGET_BUDGET_BYTES / 4) <= 8192);
    assert!(rows(MAP_BUDGET_BYTES / MAP_BYTES_PER_PIXEL) <= 8192);
    assert!(rows(12 * (MAX_COVERAGE_NSIDE * MAX_COVERAGE_NSIDE) as u64) <= 8192);
};

/// Texels of an evaluation in its copy (rgba32uint): axis and |ω|, then energy and
/// ambiguity (`load_eval` in common.wgsl).
const TEXELS_PER_EVAL: u64 = (std::mem::size_of::<GpuEval>() / 16) as u64;

/// The compiled kernels (solve once per samples-per-setup count, on demand).
pub struct SweepKernels {
    solve: std::sync::Mutex<std::collections::HashMap<Specialisation, wgpu::ComputePipeline>>,
    select: wgpu::ComputePipeline,
    cover_scan: wgpu::ComputePipeline,
    cover_fill: wgpu::ComputePipeline,
    cover_gather: wgpu::ComputePipeline,
    gap: wgpu::ComputePipeline,
    refine: wgpu::ComputePipeline,
    pairs: wgpu::ComputePipeline,
    metrics: wgpu::ComputePipeline,
    /// Evaluations per dispatch on this device.
    pub chunk_evals: u32,
    /// Workgroups a dispatch may have in one dimension on this device.
    max_groups: u32,
    /// [`regathers`](Self::regathers).
    regathers: std::sync::atomic::AtomicU64,
    /// Whether the device is llvmpipe, whose loops stop at a limit: there the gather's
    /// refinement walks have a step limit and every gather's overflow flag is read.
    llvmpipe: bool,
}

/// Wall time a chunk of a batch should take: the interrupt is polled between chunks.
const CHUNK_TARGET_S: f64 = 0.1;
/// Evaluations in the first chunk of a batch (whole setups), before it adapts.
const CHUNK_START_EVALS: u64 = 1 << 16;
/// Wall time one part of a chunk should take (progress moves and a cancel is seen between
/// parts, well within a second).
const PART_TARGET_S: f64 = 0.05;

/// The size of the parts a chunk is solved in, adapted to take about [`PART_TARGET_S`].
struct Parts {
    /// Evaluations per part, a multiple of WORKGROUP_SIZE.
    evals: u32,
}

impl Parts {
    fn new() -> Self {
        Self {
            evals: 16 * WORKGROUP_SIZE,
        }
    }

    fn adapt(&mut self, seconds: f64) {
        if seconds < 0.5 * PART_TARGET_S {
            self.evals = self.evals.saturating_mul(2).min(1 << 24);
        } else if seconds > PART_TARGET_S {
            self.evals = (self.evals / 2).max(WORKGROUP_SIZE);
        }
    }
}

/// The solve kernel on one batch, ready to run ([`SweepKernels::solve_timer`]).
pub struct SolveTimer {
    solve: wgpu::ComputePipeline,
    /// Per chunk: its bind group and workgroups.
    binds: Vec<(wgpu::BindGroup, u32)>,
    solves: u64,
    _buffers: SolveBuffers,
}

impl SolveTimer {
    /// The solves of one run.
    pub fn solves(&self) -> u64 {
        self.solves
    }

    /// Runs every chunk in one submission and waits for it, after waiting for what was
    /// submitted before. Returns the seconds from its submission.
    pub fn run(&self, ctx: &GpuContext) -> Result<f64, GpuError> {
        self.run_chunks(ctx, self.binds.len())
    }

    fn run_chunks(&self, ctx: &GpuContext, chunks: usize) -> Result<f64, GpuError> {
        wait_for_all(ctx)?;
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        for (group, groups) in &self.binds[..chunks] {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.solve);
            pass.set_bind_group(0, group, &[]);
            pass.dispatch_workgroups(*groups, 1, 1);
        }
        let started = std::time::Instant::now();
        submit_and_wait(ctx, encoder)?;
        Ok(started.elapsed().as_secs_f64())
    }
}

/// What a batch run ended with.
pub enum BatchRun {
    /// The batch completed.
    Done(Box<BatchOutput>),
    /// `cancel` was set; nothing of the batch is returned.
    Cancelled,
}

/// `params` as the kernels run them: `setup_stride` set (samples per setup rounded up to
/// whole workgroups), and the loop canary's trips.
pub fn with_stride(params: GpuParams) -> GpuParams {
    GpuParams {
        setup_stride: params.samples_per_setup.div_ceil(WORKGROUP_SIZE) * WORKGROUP_SIZE,
        loop_canary: LOOP_CANARY_TRIPS,
        ..params
    }
}

fn storage(ctx: &GpuContext, label: &str, bytes: &[u8]) -> wgpu::Buffer {
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        })
}

/// The one-entry stand-in for a warm store where solves start cold (binding 11 must hold
/// a buffer).
fn cold_store(ctx: &GpuContext) -> wgpu::Buffer {
    zeroed(ctx, "warm", 4)
}

fn zeroed(ctx: &GpuContext, label: &str, words: u64) -> wgpu::Buffer {
    // Zero-initialised by wgpu.
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: (words.max(1)) * 4,
        usage: wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The buffers the solve kernel reads and writes for one batch.
struct SolveBuffers {
    /// The setups (refine reads their ring counts).
    setups: wgpu::Buffer,
    // The solve's inputs as texels (`table`): setups (two each), contact samples (six
    // each) and the rings' largest belt speeds.
    setup_table: wgpu::Texture,
    sample_table: wgpu::Texture,
    max_speed_table: wgpu::Texture,
    evals: wgpu::Buffer,
    map_bits: wgpu::Buffer,
    stats: wgpu::Buffer,
    /// Twist mode's translation map (one word in rotation mode: always bound).
    translation: wgpu::Buffer,
    /// Per setup × pixel: bits of the largest |ω| reached by an unambiguous solve.
    unambiguous_bits: wgpu::Buffer,
    /// Per setup × pixel: the least energy per radian (`energy_key` words).
    energy_keys: wgpu::Buffer,
}

impl SolveBuffers {
    /// Uploads `input` and allocates zeroed outputs, the evaluation buffer for `eval_slots`.
    fn new(ctx: &GpuContext, input: &BatchInput, eval_slots: u64) -> Self {
        let setups = input.setups.len() as u64;
        let rgba = wgpu::TextureFormat::Rgba32Uint;
        Self {
            setups: storage(ctx, "setups", bytemuck::cast_slice(&input.setups)),
            setup_table: table(ctx, "setups", rgba, bytemuck::cast_slice(&input.setups)),
            sample_table: table(ctx, "samples", rgba, bytemuck::cast_slice(&input.samples)),
            max_speed_table: table(
                ctx,
                "max_speeds",
                wgpu::TextureFormat::R32Uint,
                bytemuck::cast_slice(&input.max_speeds_mm_s),
            ),
            // Whole rows of texels for `copy_rows`.
            evals: zeroed(ctx, "evals", whole_rows(eval_slots * TEXELS_PER_EVAL) * 4),
            // The maps in whole rows: select reads copies (copy_rows).
            map_bits: zeroed(
                ctx,
                "map_bits",
                whole_rows(setups * u64::from(input.params.pixel_count)),
            ),
            stats: zeroed(ctx, "stats", setups * u64::from(STATS_PER_SETUP)),
            unambiguous_bits: zeroed(
                ctx,
                "unambiguous_bits",
                setups * u64::from(input.params.pixel_count),
            ),
            energy_keys: zeroed(
                ctx,
                "energy_keys",
                whole_rows(setups * u64::from(input.params.pixel_count)),
            ),
            translation: zeroed(
                ctx,
                "translation",
                if input.params.free_count > 0 {
                    setups * u64::from(input.params.pixel_count)
                } else {
                    1
                },
            ),
        }
    }

    /// The solve kernel's bind group with parameters `params`, the level's list and the
    /// warm store.
    fn bind(
        &self,
        ctx: &GpuContext,
        solve: &wgpu::ComputePipeline,
        params: &wgpu::Buffer,
        list: &wgpu::Buffer,
        warm: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        bind_with_textures_then(
            ctx,
            solve,
            &[
                params,
                &self.evals,
                &self.map_bits,
                &self.stats,
                &self.translation,
                &self.unambiguous_bits,
                list,
                &self.energy_keys,
            ],
            &[
                &view(&self.setup_table),
                &view(&self.sample_table),
                &view(&self.max_speed_table),
            ],
            &[warm],
        )
    }
}

/// Texture rows (TEXTURE_WIDTH texels each) that hold `texels`.
fn rows(texels: u64) -> u32 {
    texels.div_ceil(u64::from(TEXTURE_WIDTH)).max(1) as u32
}

/// `texels` rounded up to whole texture rows: what a buffer copied into a texture
/// (`copy_rows`) must hold.
pub(super) fn whole_rows(texels: u64) -> u64 {
    u64::from(rows(texels)) * u64::from(TEXTURE_WIDTH)
}

/// A zero-initialised 2-D texture for `texels` entries of a table, TEXTURE_WIDTH per row
/// (`texel` in common.wgsl): the metric stage reads its tables and records as texels,
/// which llvmpipe fetches about ten times faster than storage-buffer words.
pub(super) fn texture(
    ctx: &GpuContext,
    label: &str,
    format: wgpu::TextureFormat,
    texels: u64,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: TEXTURE_WIDTH,
            height: rows(texels),
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// A read-only table as a texture of `format` (whose texels are 32-bit words), filled
/// from `words` and zero-padded to whole rows.
pub(super) fn table(
    ctx: &GpuContext,
    label: &str,
    format: wgpu::TextureFormat,
    words: &[u32],
) -> wgpu::Texture {
    let texel_words = (format.block_copy_size(None).unwrap_or(4) / 4) as usize;
    let texels = words.len().div_ceil(texel_words) as u64;
    let mut data = words.to_vec();
    data.resize(whole_rows(texels) as usize * texel_words, 0);
    let texture = texture(
        ctx,
        label,
        format,
        texels,
        wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
    );
    ctx.queue.write_texture(
        texture.as_image_copy(),
        bytemuck::cast_slice(&data),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(TEXTURE_WIDTH * texel_words as u32 * 4),
            rows_per_image: None,
        },
        texture.size(),
    );
    texture
}

pub(super) fn view(texture: &wgpu::Texture) -> wgpu::TextureView {
    texture.create_view(&Default::default())
}

/// Copies the first `texels` texels' worth of `buffer` (whole rows: see `whole_rows`) into
/// `texture`.
pub(super) fn copy_rows(
    encoder: &mut wgpu::CommandEncoder,
    buffer: &wgpu::Buffer,
    texture: &wgpu::Texture,
    texels: u64,
) {
    copy_row_span(encoder, buffer, texture, 0..texels);
}

/// Copies the whole rows of `buffer` that hold texels `span` into the same rows of
/// `texture`.
fn copy_row_span(
    encoder: &mut wgpu::CommandEncoder,
    buffer: &wgpu::Buffer,
    texture: &wgpu::Texture,
    span: std::ops::Range<u64>,
) {
    let texel_bytes = texture.format().block_copy_size(None).unwrap_or(4);
    let first_row = (span.start / u64::from(TEXTURE_WIDTH)) as u32;
    let end_row = rows(span.end).max(first_row + 1);
    encoder.copy_buffer_to_texture(
        wgpu::TexelCopyBufferInfo {
            buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: u64::from(first_row) * u64::from(TEXTURE_WIDTH * texel_bytes),
                bytes_per_row: Some(TEXTURE_WIDTH * texel_bytes),
                rows_per_image: None,
            },
        },
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d {
                x: 0,
                y: first_row,
                z: 0,
            },
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::Extent3d {
            width: TEXTURE_WIDTH,
            height: end_row - first_row,
            depth_or_array_layers: 1,
        },
    );
}

fn bind(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    buffers: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    bind_with_textures(ctx, pipeline, buffers, &[])
}

/// Binds `buffers` at bindings 0, 1, … and then `textures` at the bindings after them.
pub(super) fn bind_with_textures(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    buffers: &[&wgpu::Buffer],
    textures: &[&wgpu::TextureView],
) -> wgpu::BindGroup {
    bind_with_textures_then(ctx, pipeline, buffers, textures, &[])
}

/// [`bind_with_textures`], then `more` buffers at the bindings after the textures.
fn bind_with_textures_then(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    buffers: &[&wgpu::Buffer],
    textures: &[&wgpu::TextureView],
    more: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = buffers
        .iter()
        .map(|b| b.as_entire_binding())
        .chain(
            textures
                .iter()
                .map(|view| wgpu::BindingResource::TextureView(view)),
        )
        .chain(more.iter().map(|b| b.as_entire_binding()))
        .enumerate()
        .map(|(i, resource)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource,
        })
        .collect();
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &entries,
    })
}

/// Copies `buffers` into one mappable buffer, waits, and returns their words.
pub fn read_back(ctx: &GpuContext, buffers: &[&wgpu::Buffer]) -> Result<Vec<Vec<u32>>, GpuError> {
    let total: u64 = buffers.iter().map(|b| b.size()).sum();
    let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: total,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    let mut offset = 0;
    for b in buffers {
        encoder.copy_buffer_to_buffer(b, 0, &staging, offset, b.size());
        offset += b.size();
    }
    ctx.queue.submit([encoder.finish()]);
    let words = mapped_words(ctx, &staging)?;
    let mut out = Vec::new();
    let mut start = 0usize;
    for b in buffers {
        let n = (b.size() / 4) as usize;
        out.push(words[start..start + n].to_vec());
        start += n;
    }
    Ok(out)
}

/// The words of the mappable buffer `staging` once the device has run what was
/// submitted (it waits); the buffer is unmapped again.
fn mapped_words(ctx: &GpuContext, staging: &wgpu::Buffer) -> Result<Vec<u32>, GpuError> {
    let slice = staging.slice(..);
    let (sender, receiver) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |result| {
        let _ = sender.send(result);
    });
    wait_for_all(ctx)?;
    receiver
        .recv()
        .map_err(|e| GpuError::Readback {
            message: e.to_string(),
        })?
        .map_err(|e| GpuError::Readback {
            message: e.to_string(),
        })?;
    let data = slice.get_mapped_range().map_err(|e| GpuError::Readback {
        message: e.to_string(),
    })?;
    let words = bytemuck::cast_slice(&data).to_vec();
    drop(data);
    staging.unmap();
    Ok(words)
}

impl SweepKernels {
    /// The solve pipeline specialised on `spec`.
    fn solve_pipeline(
        &self,
        ctx: &GpuContext,
        spec: Specialisation,
    ) -> Result<wgpu::ComputePipeline, GpuError> {
        let mut cache = self.solve.lock().map_err(|_| GpuError::Pipeline {
            kernel: "solve".to_owned(),
            message: "pipeline cache poisoned".to_owned(),
        })?;
        if let Some(pipeline) = cache.get(&spec) {
            return Ok(pipeline.clone());
        }
        let source = assemble("solve", spec).ok_or_else(|| GpuError::Pipeline {
            kernel: "solve".to_owned(),
            message: "no such kernel".to_owned(),
        })?;
        let pipeline = ctx.compute_pipeline("solve", &source)?;
        cache.insert(spec, pipeline.clone());
        Ok(pipeline)
    }

    /// Every setup of a batch has the same number of samples (same rings and contact).
    fn batch_solve_pipeline(
        &self,
        ctx: &GpuContext,
        input: &BatchInput,
    ) -> Result<wgpu::ComputePipeline, GpuError> {
        let count = input.setups.first().map_or(1, |s| s.sample_count);
        if input.setups.iter().any(|s| s.sample_count != count) {
            return Err(GpuError::TooLarge {
                message: "setups of one batch must have the same number of contact samples"
                    .to_owned(),
            });
        }
        self.solve_pipeline(
            ctx,
            Specialisation {
                sample_count: count,
                twist: input.params.free_count > 0,
                point_contacts: input.setups.iter().all(|s| s.sample_count == s.ring_count),
            },
        )
    }

    /// Times the solve kernel (with its coverage binning) over every evaluation of the
    /// batch, chunk by chunk, without reading anything back, after a first run of its
    /// first chunk (the first dispatch compiles the pipeline on some drivers). Returns
    /// seconds.
    pub fn time_solve(&self, ctx: &GpuContext, input: &BatchInput) -> Result<f64, GpuError> {
        let timer = self.solve_timer(ctx, input)?;
        timer.run_chunks(ctx, 1)?;
        timer.run(ctx)
    }

    /// The solve kernel prepared on `input` (buffers and bind groups made once), to be
    /// timed again and again.
    pub fn solve_timer(
        &self,
        ctx: &GpuContext,
        input: &BatchInput,
    ) -> Result<SolveTimer, GpuError> {
        let p = with_stride(input.params);
        let total = input.setups.len() as u64 * u64::from(p.setup_stride);
        let chunk = u64::from(self.chunk_evals).min(total.max(1));
        let buffers = SolveBuffers::new(ctx, input, chunk);
        let solve = self.batch_solve_pipeline(ctx, input)?;
        let no_list = storage(ctx, "level_list", bytemuck::bytes_of(&0u32));
        let no_warm = cold_store(ctx);
        // One uniform per chunk, so that all chunks go in one submission. The solves alone,
        // cold (no warm store).
        let binds = (0..total.div_ceil(chunk))
            .map(|i| {
                let count = chunk.min(total - i * chunk) as u32;
                let params = GpuParams {
                    eval_start: (i * chunk) as u32,
                    eval_count: count,
                    part_start: 0,
                    part_count: count,
                    warm_start: 0,
                    ..p
                };
                let params_buf = ctx
                    .device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("params"),
                        contents: bytemuck::bytes_of(&params),
                        usage: wgpu::BufferUsages::UNIFORM,
                    });
                let group = buffers.bind(ctx, &solve, &params_buf, &no_list, &no_warm);
                (group, count.div_ceil(WORKGROUP_SIZE))
            })
            .collect();
        Ok(SolveTimer {
            solve,
            binds,
            solves: input.setups.len() as u64 * u64::from(p.samples_per_setup),
            _buffers: buffers,
        })
    }

    /// Runs only the solve kernel over the batch (at most one chunk) and reads back every
    /// evaluation record. For agreement tests on small batches, not for sweeps.
    pub fn solve_and_read(
        &self,
        ctx: &GpuContext,
        input: &BatchInput,
    ) -> Result<Vec<GpuEval>, GpuError> {
        let p = with_stride(input.params);
        let count = input.setups.len() as u64 * u64::from(p.setup_stride);
        if count > u64::from(self.chunk_evals) {
            return Err(GpuError::TooLarge {
                message: format!("solve_and_read takes at most one chunk, got {count} evaluations"),
            });
        }
        let (_, params_buf) = one_chunk(ctx, p, count as u32, &GatherShape::NONE);
        let buffers = SolveBuffers::new(ctx, input, count);
        let solve = self.batch_solve_pipeline(ctx, input)?;
        let no_list = storage(ctx, "level_list", bytemuck::bytes_of(&0u32));
        let no_warm = cold_store(ctx);
        let solve_bind = buffers.bind(ctx, &solve, &params_buf, &no_list, &no_warm);
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&solve);
            pass.set_bind_group(0, &solve_bind, &[]);
            pass.dispatch_workgroups(count.div_ceil(u64::from(WORKGROUP_SIZE)) as u32, 1, 1);
        }
        ctx.queue.submit([encoder.finish()]);
        let words = read_back(ctx, &[&buffers.evals])?;
        // The buffer is padded to whole texture rows (copy_evals).
        let evals: &[GpuEval] = bytemuck::cast_slice(&words[0]);
        Ok(evals[..count as usize].to_vec())
    }

    /// Compiles the kernels for `ctx`.
    pub fn new(ctx: &GpuContext) -> Result<Self, GpuError> {
        let build = |name: &str| {
            let source =
                assemble(name, Specialisation::NONE).ok_or_else(|| GpuError::Pipeline {
                    kernel: name.to_owned(),
                    message: "no such kernel".to_owned(),
                })?;
            ctx.compute_pipeline(name, &source)
        };
        let by_dispatch =
            ctx.limits.max_compute_workgroups_per_dimension.min(65_535) * WORKGROUP_SIZE;
        let by_binding = (ctx.limits.max_storage_buffer_binding_size
            / std::mem::size_of::<GpuEval>() as u64)
            .min(u64::from(u32::MAX)) as u32
            / WORKGROUP_SIZE
            * WORKGROUP_SIZE;
        Ok(Self {
            solve: Default::default(),
            select: build("select")?,
            cover_scan: build("cover_scan")?,
            cover_fill: build("cover_fill")?,
            cover_gather: build("cover_gather")?,
            gap: build("gap")?,
            refine: build("refine")?,
            pairs: build("pairs")?,
            metrics: build("metrics")?,
            chunk_evals: EVALS_PER_CHUNK.min(by_dispatch).min(by_binding),
            max_groups: ctx.limits.max_compute_workgroups_per_dimension.min(65_535),
            regathers: Default::default(),
            llvmpipe: ctx.is_llvmpipe(),
        })
    }

    /// Runs one batch — level 0, then the refinement levels of the speed grid until every
    /// setup converges (as the CPU twin decides it) — and calls `progress(evaluations
    /// done)` after each part of a level-0 chunk (parts take about `PART_TARGET_S`); once
    /// `cancel` is set it stops when the running part ends and the part (or the chunk's
    /// cover stage) queued behind it has run.
    pub fn run_batch(
        &self,
        ctx: &GpuContext,
        input: &BatchInput,
        cancel: &AtomicBool,
        progress: &mut dyn FnMut(u64),
    ) -> Result<BatchRun, GpuError> {
        let p = with_stride(input.params);
        let setups = input.setups.len() as u64;
        let total_evals = setups * u64::from(p.setup_stride);
        if total_evals > u64::from(u32::MAX) {
            return Err(GpuError::TooLarge {
                message: format!("{total_evals} evaluations in one batch"),
            });
        }
        let map_words = setups * u64::from(p.pixel_count);
        let target_words = setups * u64::from(p.target_count);
        let max_binding = ctx.limits.max_storage_buffer_binding_size;
        if map_words * 4 > max_binding || target_words * 4 > max_binding {
            return Err(GpuError::TooLarge {
                message: format!(
                    "a batch of {setups} setups needs {} MiB per buffer, the device binds {} MiB",
                    (map_words.max(target_words) * 4) >> 20,
                    max_binding >> 20
                ),
            });
        }
        check_gather_groups(
            input.cover.gather_targets.len() as u32,
            setups,
            self.max_groups,
        )?;
        let chunk = u64::from(self.chunk_evals).min(total_evals.max(1));
        let buffers = SolveBuffers::new(ctx, input, chunk);
        let stage = self.stage(ctx, input, &buffers, setups, chunk);
        let params_buf = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: std::mem::size_of::<GpuParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let solve = self.batch_solve_pipeline(ctx, input)?;
        let grid = input.grid();
        let rule = input.refine;
        let refining = grid.is_some() && rule.budget > p.samples_per_setup;
        let p = GpuParams {
            warm_start: u32::from(refining && p.warm_start != 0),
            ..p
        };
        // The warm store of level 0: every solve's ω, at its evaluation.
        let warm0 = if p.warm_start != 0 {
            self.warm_store(ctx, total_evals)?
        } else {
            cold_store(ctx)
        };

        // Level 0: setup-major, in chunks of whole setups.
        let no_list = storage(ctx, "level_list", bytemuck::bytes_of(&0u32));
        let no_list_copy = table(
            ctx,
            "level_list_copy",
            wgpu::TextureFormat::Rg32Uint,
            &[0, 0],
        );
        // Per setup a fan word, then one flag bit per evaluation (refine.wgsl).
        let flag_words = |entries: u64| setups + entries.div_ceil(32).max(1);
        let level0_flags = zeroed(ctx, "flags", flag_words(total_evals));
        let level0_first: Vec<u32> = (0..setups)
            .map(|i| (i * u64::from(p.setup_stride)) as u32)
            .collect();
        let level0_first = storage(ctx, "setup_first", bytemuck::cast_slice(&level0_first));
        let binds = self.level_binds(
            ctx,
            &solve,
            &buffers,
            &stage,
            &params_buf,
            LevelBuffers {
                list: &no_list,
                list_copy: &no_list_copy,
                flags: &level0_flags,
                setup_first: &level0_first,
                warm: &warm0,
            },
        );
        let n = u64::from(p.setup_stride);
        let most_setups = (chunk / n).max(1);
        let mut chunk_setups_now = (CHUNK_START_EVALS / n).clamp(1, most_setups);
        let mut parts = Parts::new();
        let mut start = 0u64;
        while start < total_evals {
            if cancel.load(Ordering::Relaxed) {
                return Ok(BatchRun::Cancelled);
            }
            let chunk_started = std::time::Instant::now();
            let count = if n >= chunk {
                chunk.min(total_evals - start)
            } else {
                (chunk_setups_now * n).min(total_evals - start)
            };
            let params = GpuParams {
                eval_start: start as u32,
                eval_count: count as u32,
                ..p
            };
            let span = ChunkSetups {
                setups: ((start / n) as u32..=((start + count - 1) / n) as u32).collect(),
                most_evals: n.min(count),
            };
            if !self.dispatch_chunk(
                ctx,
                &solve,
                (&binds, &stage),
                &params_buf,
                (&params, &span),
                refining,
                true,
                &mut parts,
                cancel,
                Some(&mut *progress),
            )? {
                return Ok(BatchRun::Cancelled);
            }
            start += count;
            let seconds = chunk_started.elapsed().as_secs_f64();
            if seconds < 0.5 * CHUNK_TARGET_S {
                chunk_setups_now = (chunk_setups_now * 2).min(most_setups);
            } else if seconds > CHUNK_TARGET_S {
                chunk_setups_now = (chunk_setups_now / 2).max(1);
            }
        }
        let every_setup: Vec<u32> = (0..setups as u32).collect();
        // With refinement to follow, level 0's largest gaps are measured only where a
        // level needs them (`LazyGaps`).
        let level0_flooded = if refining {
            Vec::new()
        } else {
            every_setup.clone()
        };
        let (mut metrics, flags) = self.reduce(
            ctx,
            &stage,
            &p,
            (&every_setup, &level0_flooded),
            Reduction::Keys,
            refining.then_some(&level0_flags),
        )?;
        let mut gaps = LazyGaps::new(&metrics, p.target_count, !refining);

        // Refinement levels: each setup's flagged cells' children, as a list.
        let mut refinement: Vec<Refinement> = (0..setups)
            .map(|_| Refinement {
                speed_samples_used: p.samples_per_setup,
                converged: true,
                ..Default::default()
            })
            .collect();
        if let (Some(grid), true) = (grid, refining) {
            let targets = p.target_count;
            let mut calm = vec![0u32; setups as usize];
            // Per setup: the samples of its last level and their flags.
            let mut last: Vec<Option<Vec<u32>>> = (0..setups)
                .map(|_| Some((0..p.samples_per_setup).collect()))
                .collect();
            // Per setup, warm: where its last level's ω are in a warm store.
            let warm = p.warm_start != 0;
            let mut homes: Vec<Option<WarmRange>> = (0..setups)
                .map(|i| {
                    warm.then(|| WarmRange {
                        store: warm0.clone(),
                        first: i * n,
                        count: u64::from(p.samples_per_setup),
                    })
                })
                .collect();
            let mut last_flags: Vec<Vec<bool>> = (0..setups as usize)
                .map(|i| {
                    (0..p.samples_per_setup as u64)
                        .map(|s| bit(&flags[setups as usize..], i as u64 * n + s))
                        .collect()
                })
                .collect();
            loop {
                // The next list, per setup, padded to whole workgroups; setups whose lists
                // would take it past the list budget wait for the next pass (each setup's
                // refinement is its own, so the order of the passes does not matter).
                // (setup, sample, parent) per entry, the parent counted from the pass's warm
                // store.
                let mut solve_entries: Vec<u32> = Vec::new();
                // The last levels' ω this pass reads, copied into its warm store.
                let mut parents_in: Vec<WarmRange> = Vec::new();
                let mut parent_count = 0u64;
                let mut spans: Vec<Option<(usize, Vec<u32>)>> = Vec::new();
                let mut deferred = vec![false; setups as usize];
                // The lists on the host's threads (the device waits for them).
                let lists: Vec<Option<LevelList>> = last
                    .par_iter()
                    .zip(&last_flags)
                    .map(|(samples, flags)| {
                        samples
                            .as_ref()
                            .map(|samples| refinement_list(&grid, samples, flags))
                    })
                    .collect();
                for (i, list) in lists.into_iter().enumerate() {
                    let Some(list) = list else {
                        spans.push(None);
                        continue;
                    };
                    let r = &mut refinement[i];
                    if list.samples.is_empty() {
                        // Nothing left to refine, unless flagged cells are at the deepest
                        // level.
                        r.converged = !last_flags[i].contains(&true);
                        spans.push(None);
                        continue;
                    }
                    if r.speed_samples_used as usize + list.samples.len() > rule.budget as usize {
                        r.converged = false;
                        spans.push(None);
                        continue;
                    }
                    let padded = list.samples.len().div_ceil(WORKGROUP_SIZE as usize)
                        * WORKGROUP_SIZE as usize;
                    // The pass with this setup: its entries and, warm, their ω and the
                    // parents' (the setups' whole last levels).
                    let pass_entries = (solve_entries.len() / 3 + padded) as u64;
                    let parents = parent_count + homes[i].as_ref().map_or(0, |h| h.count);
                    let pass_bytes = pass_entries * LIST_ENTRY_BYTES
                        + u64::from(warm) * (pass_entries + parents) * WARM_ENTRY_BYTES;
                    if !solve_entries.is_empty() && pass_bytes > rule.list_budget_bytes {
                        deferred[i] = true;
                        spans.push(None);
                        continue;
                    }
                    let at = solve_entries.len() / 3;
                    let parent_first = parent_count as u32;
                    if let Some(home) = homes[i].take() {
                        parent_count += home.count;
                        parents_in.push(home);
                    }
                    for (&s, &parent) in list.samples.iter().zip(&list.parents) {
                        solve_entries.extend([i as u32, s, parent_first + parent]);
                    }
                    for _ in list.samples.len()..padded {
                        solve_entries.extend([i as u32, u32::MAX, 0]);
                    }
                    spans.push(Some((at, list.samples)));
                }
                if spans.iter().all(Option::is_none) {
                    break;
                }
                if cancel.load(Ordering::Relaxed) {
                    return Ok(BatchRun::Cancelled);
                }
                let total = (solve_entries.len() / 3) as u64;
                // (setup, sample) per entry, for the kernels after the solve.
                let entries: Vec<u32> = solve_entries
                    .chunks_exact(3)
                    .flat_map(|entry| [entry[0], entry[1]])
                    .collect();
                let list_buf = storage(ctx, "level_list", bytemuck::cast_slice(&solve_entries));
                // This pass's warm store: its parents' ω, then its own.
                let pass_warm = if warm {
                    let store = self.warm_store(ctx, parent_count + total)?;
                    let mut encoder = ctx.device.create_command_encoder(&Default::default());
                    let mut at = 0u64;
                    for range in &parents_in {
                        encoder.copy_buffer_to_buffer(
                            &range.store,
                            range.first * WARM_ENTRY_BYTES,
                            &store,
                            at * WARM_ENTRY_BYTES,
                            range.count * WARM_ENTRY_BYTES,
                        );
                        at += range.count;
                    }
                    ctx.queue.submit([encoder.finish()]);
                    store
                } else {
                    cold_store(ctx)
                };
                let list_copy = table(
                    ctx,
                    "level_list_copy",
                    wgpu::TextureFormat::Rg32Uint,
                    &entries,
                );
                let level_flags = zeroed(ctx, "flags", flag_words(total));
                let first: Vec<u32> = spans
                    .iter()
                    .map(|span| span.as_ref().map_or(0, |(at, _)| *at as u32))
                    .collect();
                let setup_first = storage(ctx, "setup_first", bytemuck::cast_slice(&first));
                let binds = self.level_binds(
                    ctx,
                    &solve,
                    &buffers,
                    &stage,
                    &params_buf,
                    LevelBuffers {
                        list: &list_buf,
                        list_copy: &list_copy,
                        flags: &level_flags,
                        setup_first: &setup_first,
                        warm: &pass_warm,
                    },
                );
                // The keys of this pass's setups as their last level left them: the
                // previous level's largest gap, should this level need it.
                {
                    let mut encoder = ctx.device.create_command_encoder(&Default::default());
                    let row = u64::from(p.target_count) * 4;
                    for (i, _) in spans.iter().enumerate().filter(|(_, span)| span.is_some()) {
                        let at = i as u64 * row;
                        encoder.copy_buffer_to_buffer(&stage.keys, at, &stage.keys_before, at, row);
                    }
                    ctx.queue.submit([encoder.finish()]);
                }
                let list_chunk =
                    (chunk / u64::from(WORKGROUP_SIZE)).max(1) * u64::from(WORKGROUP_SIZE);
                let mut start = 0u64;
                while start < total {
                    if cancel.load(Ordering::Relaxed) {
                        return Ok(BatchRun::Cancelled);
                    }
                    let count = list_chunk.min(total - start);
                    let params = GpuParams {
                        eval_start: start as u32,
                        eval_count: count as u32,
                        list_mode: 1,
                        warm_write_start: parent_count as u32,
                        ..p
                    };
                    // The entries are setup by setup: their distinct setups, ascending, and
                    // the longest run of one.
                    let of_entries: Vec<u32> = entries
                        [2 * start as usize..2 * (start + count) as usize]
                        .chunks_exact(2)
                        .map(|entry| entry[0])
                        .collect();
                    let most_evals = of_entries
                        .chunk_by(|a, b| a == b)
                        .map(|run| run.len() as u64)
                        .max()
                        .unwrap_or(0);
                    let mut setups = of_entries;
                    setups.dedup();
                    let span = ChunkSetups { setups, most_evals };
                    if !self.dispatch_chunk(
                        ctx,
                        &solve,
                        (&binds, &stage),
                        &params_buf,
                        (&params, &span),
                        true,
                        false,
                        &mut parts,
                        cancel,
                        None,
                    )? {
                        return Ok(BatchRun::Cancelled);
                    }
                    start += count;
                }
                progress(
                    spans
                        .iter()
                        .flatten()
                        .map(|(_, list)| list.len() as u64)
                        .sum(),
                );
                // Only the setups of this pass have new keys: the others' metrics stand.
                let reduced: Vec<u32> = (0..setups as u32)
                    .filter(|&i| spans[i as usize].is_some())
                    .collect();
                let (mut now, flags) = self.reduce(
                    ctx,
                    &stage,
                    &p,
                    (&reduced, &[]),
                    Reduction::Keys,
                    Some(&level_flags),
                )?;
                // A level decides on its largest gap only when its coverage changed less
                // than the tolerance and it left no fan: otherwise it is not calm
                // whatever the gap did.
                let decisive: Vec<u32> = reduced
                    .iter()
                    .copied()
                    .filter(|&i| {
                        let (_, coverage, _) = rule.converged(
                            convergence_metrics(&metrics[i as usize], targets),
                            convergence_metrics(&now[i as usize], targets),
                        );
                        let fan = flags.get(i as usize).is_some_and(|&w| w != 0);
                        coverage < rule.tolerance && !fan
                    })
                    .collect();
                gaps.measure(self, ctx, (&stage, &p), &decisive, (&mut metrics, &mut now))?;
                for (i, span) in spans.into_iter().enumerate() {
                    let Some((at, list)) = span else {
                        if !deferred[i] {
                            last[i] = None;
                            homes[i] = None;
                        }
                        continue;
                    };
                    let r = &mut refinement[i];
                    r.speed_samples_used += list.len() as u32;
                    r.levels += 1;
                    let (done, coverage, gap) = rule.converged(
                        convergence_metrics(&metrics[i], targets),
                        convergence_metrics(&now[i], targets),
                    );
                    r.coverage_change = coverage;
                    r.max_gap_change_deg = gap;
                    // A level that left a fan is not calm (FAN_FACTOR).
                    let fan = flags.get(i).is_some_and(|&w| w != 0);
                    calm[i] = if done && !fan { calm[i] + 1 } else { 0 };
                    r.converged = calm[i] >= CALM_LEVELS;
                    if r.converged {
                        last[i] = None;
                    } else {
                        last_flags[i] = (0..list.len())
                            .map(|k| bit(&flags[setups as usize..], (at + k) as u64))
                            .collect();
                        homes[i] = warm.then(|| WarmRange {
                            store: pass_warm.clone(),
                            first: parent_count + at as u64,
                            count: list.len() as u64,
                        });
                        last[i] = Some(list);
                    }
                }
                // Setups that stopped keep the metrics of their last level: later levels
                // add nothing to them.
                for &i in &reduced {
                    gaps.advance(i, &mut metrics, &now);
                }
            }
            gaps.finish(self, ctx, (&stage, &p), &mut metrics, &mut refinement)?;
        }
        let mut words = read_back(
            ctx,
            &[
                &buffers.map_bits,
                &stage.map_winner,
                &buffers.stats,
                &buffers.unambiguous_bits,
                &buffers.energy_keys,
                &stage.energy_winner,
            ],
        )?
        .into_iter();
        let mut next = || words.next().unwrap_or_default();
        // The maps are padded to whole texture rows.
        let map_words = stage.map_words as usize;
        let mut map_speed_bits = next();
        map_speed_bits.truncate(map_words);
        let map_winner = next();
        let stats: Vec<SetupCounters> = bytemuck::pod_collect_to_vec(&next());
        let cut: u64 = stats.iter().map(|s| u64::from(s.loops_cut)).sum();
        if cut > 0 {
            return Err(GpuError::LoopsCut {
                adapter: ctx.describe(),
                what: format!("{cut} solves"),
                hint: "solves of many contact samples take that many (twist mode: tube-translate's from 36 per setup, at worst from 13; the dissipation model's at worst from 35, the paper model's from 64); fewer patch samples would fit".to_owned(),
            });
        }
        let unambiguous_speed_bits = next();
        let mut energy_keys = next();
        energy_keys.truncate(map_words);
        let energy_winner = next();
        let translation_bits = if p.free_count > 0 {
            read_back(ctx, &[&buffers.translation])?
                .pop()
                .unwrap_or_default()
        } else {
            Vec::new()
        };
        Ok(BatchRun::Done(Box::new(BatchOutput {
            map_speed_bits,
            map_winner,
            stats,
            metrics,
            translation_bits,
            unambiguous_speed_bits,
            energy_keys,
            energy_winner,
            refinement,
        })))
    }

    /// A zeroed warm store of `entries` ω, or an error when the device cannot bind it.
    fn warm_store(&self, ctx: &GpuContext, entries: u64) -> Result<wgpu::Buffer, GpuError> {
        let bytes = entries.max(1) * WARM_ENTRY_BYTES;
        let most = ctx
            .limits
            .max_storage_buffer_binding_size
            .min(ctx.limits.max_buffer_size);
        if bytes > most {
            return Err(GpuError::TooLarge {
                message: format!(
                    "a warm store of {} MiB, the device binds {} MiB",
                    bytes >> 20,
                    most >> 20
                ),
            });
        }
        Ok(zeroed(ctx, "warm", bytes / 4))
    }

    /// The metric stage's buffers and reduction bind groups of a batch.
    fn stage(
        &self,
        ctx: &GpuContext,
        input: &BatchInput,
        buffers: &SolveBuffers,
        setups: u64,
        chunk: u64,
    ) -> Stage {
        let p = input.params;
        let cover = &input.cover;
        let map_words = setups * u64::from(p.pixel_count);
        let target_words = setups * u64::from(p.target_count);
        let uint = wgpu::TextureFormat::R32Uint;
        let read_write =
            wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING;
        let copied = wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::TEXTURE_BINDING;
        let targets = table(
            ctx,
            "targets",
            wgpu::TextureFormat::Rgba32Uint,
            bytemuck::cast_slice(&cover.targets),
        );
        // Each target's eight jumps of a round as two texels.
        let jumps = table(ctx, "jumps", wgpu::TextureFormat::Rgba32Uint, &cover.jumps);
        let seed_centres = table(
            ctx,
            "seed_centres",
            wgpu::TextureFormat::Rgba32Uint,
            bytemuck::cast_slice(&cover.seed_centres),
        );
        // The keys are gathered into in place (a buffer) and read by the flooding through
        // a copy (a texture): whole rows of both.
        let keys = zeroed(ctx, "target_keys", whole_rows(target_words));
        let keys_before = zeroed(ctx, "target_keys_before", whole_rows(target_words));
        let keys_copy = texture(ctx, "target_keys_copy", uint, target_words, copied);
        // Per (target, setup): the seed pixel + 1 it holds and that seed's centre.
        let seeds = wgpu::TextureFormat::Rgba32Uint;
        let flood = [
            texture(ctx, "flood_a", seeds, target_words, read_write),
            texture(ctx, "flood_b", seeds, target_words, read_write),
        ];
        let metrics = zeroed(ctx, "metrics", setups * u64::from(METRIC_WORDS));
        // Batch-local setup lists, written before each reduction and each chunk.
        let setup_list = |label: &str| {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: setups * 4,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let reduce_setups = setup_list("reduce_setups");
        let flood_setups = setup_list("flood_setups");
        let chunk_setups = setup_list("chunk_setups");
        let params_buf = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("reduce_params"),
                contents: bytemuck::bytes_of(&with_stride(p)),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let cover_uniform = |step: u32| {
            ctx.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("cover_params"),
                    contents: bytemuck::bytes_of(&GpuCoverParams {
                        step,
                        target_nside: cover.target_nside,
                        first_setup: 0,
                        setup_count: 0,
                    }),
                    usage: wgpu::BufferUsages::UNIFORM,
                })
        };
        // Round r reads the seeds of round r − 1 (round 0: the targets' keys, flood_in
        // unread) and writes the other flooding texture; the last round's are the final
        // ones.
        let gap_rounds: Vec<wgpu::BindGroup> = (0..JUMP_STEPS.len())
            .map(|round| {
                bind_with_textures(
                    ctx,
                    &self.gap,
                    &[&params_buf, &cover_uniform(round as u32), &flood_setups],
                    &[
                        &view(&targets),
                        &view(&jumps),
                        &view(&seed_centres),
                        &view(&keys_copy),
                        &view(&flood[(round + 1) % 2]),
                        &view(&flood[round % 2]),
                    ],
                )
            })
            .collect();
        let flooded = &flood[(JUMP_STEPS.len() - 1) % 2];
        let map_copy = texture(ctx, "map_copy", uint, map_words, copied);
        let metrics_bind = bind_with_textures(
            ctx,
            &self.metrics,
            &[&params_buf, &metrics, &reduce_setups],
            &[
                &view(&keys_copy),
                &view(&map_copy),
                &view(flooded),
                &view(&targets),
            ],
        );
        let bucket_words = setups * u64::from(BUCKET_ROW);
        let buckets = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("buckets"),
            size: whole_rows(bucket_words) * 4,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_DST
                | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let chunk_params = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("chunk_cover_params"),
            size: std::mem::size_of::<GpuCoverParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let scan_bind = bind(
            ctx,
            &self.cover_scan,
            &[&buckets, &chunk_params, &chunk_setups],
        );
        Stage {
            targets,
            gather: table(
                ctx,
                "gather",
                wgpu::TextureFormat::Rg32Uint,
                bytemuck::cast_slice(&cover.gather),
            ),
            tile_offsets: table(ctx, "tile_offsets", uint, &cover.tile_offsets),
            tiles: table(
                ctx,
                "tiles",
                wgpu::TextureFormat::Rgba32Uint,
                bytemuck::cast_slice(&cover.tiles),
            ),
            gather_targets: table(
                ctx,
                "gather_targets",
                wgpu::TextureFormat::Rg32Uint,
                bytemuck::cast_slice(&cover.gather_targets),
            ),
            target_pairs: cover.gather_targets.len() as u32,
            walk_steps: cover.walk_steps,
            gather_overflow: ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gather_overflow"),
                size: 4,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            gather_overflow_read: ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gather_overflow_read"),
                size: 4,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            buckets,
            buckets_copy: texture(ctx, "buckets_copy", uint, bucket_words, copied),
            evals: buffers.evals.clone(),
            map_bits: buffers.map_bits.clone(),
            energy_keys: buffers.energy_keys.clone(),
            map_copy,
            energy_copy: texture(ctx, "energy_copy", uint, map_words, copied),
            map_words,
            pixel_count: p.pixel_count,
            evals_copy: texture(
                ctx,
                "evals_copy",
                wgpu::TextureFormat::Rgba32Uint,
                TEXELS_PER_EVAL * chunk,
                copied,
            ),
            slots: zeroed(ctx, "slots", chunk * 4),
            records: texture(
                ctx,
                "records",
                wgpu::TextureFormat::Rgba32Uint,
                2 * chunk,
                read_write,
            ),
            chunk_params,
            chunk_setups,
            reduce_setups,
            flood_setups,
            target_nside: cover.target_nside,
            scan_bind,
            keys,
            keys_before,
            keys_copy,
            target_words,
            map_winner: zeroed(ctx, "map_winner", map_words),
            energy_winner: zeroed(ctx, "energy_winner", map_words),
            metrics,
            gap_rounds,
            metrics_bind,
        }
    }

    /// The bind groups of one level.
    fn level_binds(
        &self,
        ctx: &GpuContext,
        solve: &wgpu::ComputePipeline,
        buffers: &SolveBuffers,
        stage: &Stage,
        params_buf: &wgpu::Buffer,
        level: LevelBuffers,
    ) -> LevelBinds {
        let LevelBuffers {
            list,
            list_copy,
            flags,
            setup_first,
            warm,
        } = level;
        LevelBinds {
            solve: buffers.bind(ctx, solve, params_buf, list, warm),
            select: bind_with_textures(
                ctx,
                &self.select,
                &[
                    params_buf,
                    &stage.map_winner,
                    &stage.energy_winner,
                    &stage.chunk_params,
                    &stage.buckets,
                    &stage.slots,
                ],
                &[
                    &view(&stage.evals_copy),
                    &view(&stage.map_copy),
                    &view(&stage.energy_copy),
                    &view(list_copy),
                ],
            ),
            cover_fill: bind_with_textures(
                ctx,
                &self.cover_fill,
                &[params_buf, &stage.chunk_params, &stage.slots, setup_first],
                &[
                    &view(&stage.evals_copy),
                    &view(list_copy),
                    &view(&stage.buckets_copy),
                    &view(&stage.records),
                ],
            ),
            cover_gather: bind_with_textures_then(
                ctx,
                &self.cover_gather,
                &[
                    params_buf,
                    &stage.chunk_params,
                    setup_first,
                    &stage.keys,
                    &stage.chunk_setups,
                ],
                &[
                    &view(&stage.buckets_copy),
                    &view(&stage.targets),
                    &view(&stage.gather_targets),
                    &view(&stage.tile_offsets),
                    &view(&stage.tiles),
                    &view(&stage.gather),
                    &view(&stage.records),
                ],
                &[&stage.gather_overflow],
            ),
            pairs: bind_with_textures(
                ctx,
                &self.pairs,
                &[params_buf, &buffers.stats],
                &[&view(&stage.evals_copy)],
            ),
            refine: bind_with_textures(
                ctx,
                &self.refine,
                &[params_buf, &buffers.setups, flags],
                &[&view(&stage.evals_copy), &view(list_copy)],
            ),
        }
    }

    /// Dispatches one chunk: the solve in parts of at most `parts.evals` evaluations, then
    /// on the whole chunk the cover stage (select with the bucket counts, scan, fill,
    /// gather over the chunk's setups), pairs (level 0) and refine. One part stays queued
    /// behind the one running, and the cover stage behind the last; as each part ends,
    /// `progress` hears of its evaluations when given and `cancel` is checked. Returns
    /// false when cancelled, once what was queued has run.
    #[allow(clippy::too_many_arguments)]
    fn dispatch_chunk(
        &self,
        ctx: &GpuContext,
        solve: &wgpu::ComputePipeline,
        (binds, stage): (&LevelBinds, &Stage),
        params_buf: &wgpu::Buffer,
        (params, setups): (&GpuParams, &ChunkSetups),
        refining: bool,
        level0: bool,
        parts: &mut Parts,
        cancel: &AtomicBool,
        mut progress: Option<&mut dyn FnMut(u64)>,
    ) -> Result<bool, GpuError> {
        let run = |encoder: &mut wgpu::CommandEncoder,
                   pipeline: &wgpu::ComputePipeline,
                   group: &wgpu::BindGroup,
                   x: u32| {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, group, &[]);
            pass.dispatch_workgroups(x, 1, 1);
        };
        ctx.queue.write_buffer(
            &stage.chunk_params,
            0,
            bytemuck::bytes_of(&GpuCoverParams {
                step: 0,
                target_nside: stage.target_nside,
                first_setup: setups.first(),
                setup_count: setups.span(),
            }),
        );
        ctx.queue
            .write_buffer(&stage.chunk_setups, 0, bytemuck::cast_slice(&setups.setups));
        let shape = GatherShape::new(stage, setups, level0, self.llvmpipe, self.max_groups)?;
        // One part stays queued behind the one running, and the cover stage behind the
        // last, so that the device does not wait for the host between them (a write to
        // params_buf is ordered after the submissions before it).
        let mut started = std::time::Instant::now();
        let mut timed = true;
        // Waits for a part and reports it; false when cancelled.
        let mut finished =
            |parts: &mut Parts, (index, part_count): (wgpu::SubmissionIndex, u32)| {
                wait_for(ctx, index)?;
                // The part's time from the end of the one before it, which is when it
                // started unless a slow report came between them.
                if timed {
                    parts.adapt(started.elapsed().as_secs_f64());
                }
                let reported = std::time::Instant::now();
                if let Some(progress) = progress.as_mut() {
                    progress(u64::from(part_count));
                }
                // A report that took long (`bench` times the kernel in some, once the
                // device has run what was queued) leaves the next part's own time unknown.
                timed = reported.elapsed().as_secs_f64() < 0.1 * PART_TARGET_S;
                started = std::time::Instant::now();
                Ok::<bool, GpuError>(!cancel.load(Ordering::Relaxed))
            };
        let mut running: Option<(wgpu::SubmissionIndex, u32)> = None;
        let mut part_start = 0u32;
        while part_start < params.eval_count {
            let part_count = parts.evals.min(params.eval_count - part_start);
            let part = GpuParams {
                part_start,
                part_count,
                ..*params
            };
            ctx.queue
                .write_buffer(params_buf, 0, bytemuck::bytes_of(&part));
            let groups = part_count.div_ceil(WORKGROUP_SIZE);
            let mut encoder = ctx.device.create_command_encoder(&Default::default());
            run(&mut encoder, solve, &binds.solve, groups);
            part_start += part_count;
            let index = ctx.queue.submit([encoder.finish()]);
            if let Some(before) = running.replace((index.clone(), part_count))
                && !finished(parts, before)?
            {
                wait_for(ctx, index)?;
                return Ok(false);
            }
        }
        let whole = GpuParams {
            part_start: 0,
            part_count: params.eval_count,
            gather_stride: shape.stride,
            gather_lane_bits: shape.split.lane_bits,
            gather_window: shape.split.window_records,
            gather_step_limit: shape.split.step_limit,
            ..*params
        };
        ctx.queue
            .write_buffer(params_buf, 0, bytemuck::bytes_of(&whole));
        let groups = params.eval_count.div_ceil(WORKGROUP_SIZE);
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        self.encode_cover_chunk(
            &mut encoder,
            (binds, stage),
            (setups, &shape),
            params.eval_count,
        );
        if level0 {
            let blocks = params
                .eval_count
                .div_ceil(crate::sweep::kernel_types::AXES_PER_INVOCATION);
            run(
                &mut encoder,
                &self.pairs,
                &binds.pairs,
                blocks.div_ceil(WORKGROUP_SIZE),
            );
        }
        if refining {
            run(&mut encoder, &self.refine, &binds.refine, groups);
        }
        let cover = ctx.queue.submit([encoder.finish()]);
        if let Some(last) = running
            && !finished(parts, last)?
        {
            wait_for(ctx, cover)?;
            return Ok(false);
        }
        wait_for(ctx, cover)?;
        self.gather_again_if_overflowed(ctx, (binds, stage), (params_buf, &whole), setups, &shape)?;
        Ok(true)
    }

    /// The cover stage of a chunk once it is solved: the copies of its evaluations and of
    /// the maps, select (winners and bucket counts), the bucket offsets, the records, and
    /// the gather into the targets' keys.
    fn encode_cover_chunk(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        (binds, stage): (&LevelBinds, &Stage),
        (setups, shape): (&ChunkSetups, &GatherShape),
        eval_count: u32,
    ) {
        copy_rows(
            encoder,
            &stage.evals,
            &stage.evals_copy,
            u64::from(eval_count) * TEXELS_PER_EVAL,
        );
        // The maps' rows of the chunk's setups, which select compares with.
        let pixels = u64::from(stage.pixel_count);
        let map_span =
            u64::from(setups.first()) * pixels..u64::from(setups.first() + setups.span()) * pixels;
        copy_row_span(encoder, &stage.map_bits, &stage.map_copy, map_span.clone());
        copy_row_span(encoder, &stage.energy_keys, &stage.energy_copy, map_span);
        encoder.clear_buffer(
            &stage.buckets,
            0,
            Some(u64::from(setups.span()) * u64::from(BUCKET_ROW) * 4),
        );
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.select);
            pass.set_bind_group(0, &binds.select, &[]);
            pass.dispatch_workgroups(eval_count.div_ceil(WORKGROUP_SIZE), 1, 1);
        }
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.cover_scan);
            pass.set_bind_group(0, &stage.scan_bind, &[]);
            pass.dispatch_workgroups(setups.setups.len() as u32, 1, 1);
        }
        copy_rows(
            encoder,
            &stage.buckets,
            &stage.buckets_copy,
            u64::from(setups.span()) * u64::from(BUCKET_ROW),
        );
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.cover_fill);
            pass.set_bind_group(0, &binds.cover_fill, &[]);
            pass.dispatch_workgroups(eval_count.div_ceil(WORKGROUP_SIZE), 1, 1);
        }
        self.encode_gather(encoder, (binds, stage), shape);
    }

    /// The gather of a chunk into its targets' keys: a row of workgroups per window, with
    /// the overflow flag cleared first (the step limit and the canary raise it) and, on
    /// llvmpipe, copied into `gather_overflow_read` after.
    fn encode_gather(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        (binds, stage): (&LevelBinds, &Stage),
        shape: &GatherShape,
    ) {
        encoder.clear_buffer(&stage.gather_overflow, 0, None);
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.cover_gather);
            pass.set_bind_group(0, &binds.cover_gather, &[]);
            pass.dispatch_workgroups(shape.groups, shape.split.windows, 1);
        }
        if self.llvmpipe {
            encoder.copy_buffer_to_buffer(
                &stage.gather_overflow,
                0,
                &stage.gather_overflow_read,
                0,
                4,
            );
        }
    }

    /// After a chunk's gather has run: if a walk overflowed its step limit (its vector
    /// might have reached llvmpipe's loop budget, and its key might be short), the chunk
    /// is gathered again with a safe split, over the same records (keys are maxima, so
    /// they end exact). `params` are the chunk's. A gather whose loops were cut short all
    /// the same (the canary, `loops_were_cut`) is an error. Only llvmpipe has the limit:
    /// elsewhere the flag is not read.
    fn gather_again_if_overflowed(
        &self,
        ctx: &GpuContext,
        (binds, stage): (&LevelBinds, &Stage),
        (params_buf, params): (&wgpu::Buffer, &GpuParams),
        setups: &ChunkSetups,
        shape: &GatherShape,
    ) -> Result<(), GpuError> {
        let overflowed = |ctx: &GpuContext| -> Result<bool, GpuError> {
            Ok(mapped_words(ctx, &stage.gather_overflow_read)?[0] != 0)
        };
        if !self.llvmpipe || !overflowed(ctx)? {
            return Ok(());
        }
        let cut = |split: &GatherSplit| GpuError::LoopsCut {
            adapter: ctx.describe(),
            what: format!("a metric-stage gather ({split:?})"),
            hint: "its split should have kept within that; please report it".to_owned(),
        };
        if shape.split.step_limit == 0 {
            return Err(cut(&shape.split));
        }
        let safe = GatherShape::safe(stage, setups, self.max_groups)?;
        ctx.queue.write_buffer(
            params_buf,
            0,
            bytemuck::bytes_of(&GpuParams {
                gather_stride: safe.stride,
                gather_lane_bits: safe.split.lane_bits,
                gather_window: safe.split.window_records,
                gather_step_limit: 0,
                ..*params
            }),
        );
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        self.encode_gather(&mut encoder, (binds, stage), &safe);
        submit_and_wait(ctx, encoder)?;
        self.regathers.fetch_add(1, Ordering::Relaxed);
        if overflowed(ctx)? {
            return Err(cut(&safe.split));
        }
        Ok(())
    }

    /// Chunks gathered again after a walk overflowed its step limit
    /// ([`GatherSplit`]), since these kernels were built.
    pub fn regathers(&self) -> u64 {
        self.regathers.load(Ordering::Relaxed)
    }

    /// Runs only the cover kernels on `evals` — given, not solved: setup-major,
    /// `setup_stride` per setup of `input`, at most one chunk — and reads back every
    /// target's key (setup-major), gathered as level 0 gathers (`crowded`) or as a
    /// refinement level does ([`GatherSplit::for_records`]). For agreement tests with the
    /// CPU twin's `CoverTables::fold`.
    pub fn cover_keys(
        &self,
        ctx: &GpuContext,
        input: &BatchInput,
        evals: &[GpuEval],
        crowded: bool,
    ) -> Result<Vec<u32>, GpuError> {
        let p = with_stride(input.params);
        let setups = input.setups.len() as u64;
        let count = evals.len() as u64;
        if count != setups * u64::from(p.setup_stride) || count > u64::from(self.chunk_evals) {
            return Err(GpuError::TooLarge {
                message: format!(
                    "cover_keys takes setup_stride evaluations per setup in one chunk, got {count}"
                ),
            });
        }
        let buffers = SolveBuffers::new(ctx, input, count);
        ctx.queue
            .write_buffer(&buffers.evals, 0, bytemuck::cast_slice(evals));
        let stage = self.stage(ctx, input, &buffers, setups, count);
        let solve = self.batch_solve_pipeline(ctx, input)?;
        let span = ChunkSetups {
            setups: (0..setups as u32).collect(),
            most_evals: u64::from(p.setup_stride),
        };
        check_gather_groups(stage.target_pairs, setups, self.max_groups)?;
        let shape = GatherShape::new(&stage, &span, crowded, self.llvmpipe, self.max_groups)?;
        let (params, params_buf) = one_chunk(ctx, p, count as u32, &shape);
        ctx.queue.write_buffer(
            &stage.chunk_params,
            0,
            bytemuck::bytes_of(&GpuCoverParams {
                step: 0,
                target_nside: stage.target_nside,
                first_setup: span.first(),
                setup_count: span.span(),
            }),
        );
        ctx.queue
            .write_buffer(&stage.chunk_setups, 0, bytemuck::cast_slice(&span.setups));
        let no_list = storage(ctx, "level_list", bytemuck::bytes_of(&0u32));
        let no_list_copy = table(
            ctx,
            "level_list_copy",
            wgpu::TextureFormat::Rg32Uint,
            &[0, 0],
        );
        let flags = zeroed(ctx, "flags", 1);
        let first: Vec<u32> = (0..setups as u32).map(|i| i * p.setup_stride).collect();
        let setup_first = storage(ctx, "setup_first", bytemuck::cast_slice(&first));
        let no_warm = cold_store(ctx);
        let binds = self.level_binds(
            ctx,
            &solve,
            &buffers,
            &stage,
            &params_buf,
            LevelBuffers {
                list: &no_list,
                list_copy: &no_list_copy,
                flags: &flags,
                setup_first: &setup_first,
                warm: &no_warm,
            },
        );
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        self.encode_cover_chunk(
            &mut encoder,
            (&binds, &stage),
            (&span, &shape),
            params.eval_count,
        );
        submit_and_wait(ctx, encoder)?;
        self.gather_again_if_overflowed(
            ctx,
            (&binds, &stage),
            (&params_buf, &params),
            &span,
            &shape,
        )?;
        let mut keys = read_back(ctx, &[&stage.keys])?.pop().unwrap_or_default();
        keys.truncate(stage.target_words as usize);
        Ok(keys)
    }

    /// The metric reduction now (gap flooding, then metrics) of the setups `reduced`
    /// (batch-local) on `keys`, read back with `flags`: every setup's metrics, the others'
    /// as last reduced. Only the setups in `flooded` are flooded: a setup whose every
    /// target has a key (an axis within 10°) needs no flooding, its distances are its
    /// keys' (the metrics read no flooded seed of a target with a key); another's
    /// worst_target_cos is measured only if it is flooded.
    fn reduce(
        &self,
        ctx: &GpuContext,
        stage: &Stage,
        p: &GpuParams,
        (reduced, flooded): (&[u32], &[u32]),
        keys: Reduction,
        flags: Option<&wgpu::Buffer>,
    ) -> Result<(Vec<GpuMetrics>, Vec<u32>), GpuError> {
        ctx.queue
            .write_buffer(&stage.reduce_setups, 0, bytemuck::cast_slice(reduced));
        ctx.queue
            .write_buffer(&stage.flood_setups, 0, bytemuck::cast_slice(flooded));
        let setups = reduced.len() as u32;
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        copy_rows(
            &mut encoder,
            match keys {
                Reduction::Keys => &stage.keys,
                Reduction::KeysBefore => &stage.keys_before,
            },
            &stage.keys_copy,
            stage.target_words,
        );
        copy_rows(
            &mut encoder,
            &stage.map_bits,
            &stage.map_copy,
            stage.map_words,
        );
        for group in stage.gap_rounds.iter().filter(|_| !flooded.is_empty()) {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.gap);
            pass.set_bind_group(0, group, &[]);
            pass.dispatch_workgroups(
                p.target_count.div_ceil(WORKGROUP_SIZE),
                flooded.len() as u32,
                1,
            );
        }
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.metrics);
            pass.set_bind_group(0, &stage.metrics_bind, &[]);
            pass.dispatch_workgroups(setups, 1, 1);
        }
        ctx.queue.submit([encoder.finish()]);
        let mut buffers = vec![&stage.metrics];
        buffers.extend(flags);
        let mut words = read_back(ctx, &buffers)?.into_iter();
        let metric_words = words.next().unwrap_or_default();
        Ok((
            bytemuck::cast_slice(&metric_words).to_vec(),
            words.next().unwrap_or_default(),
        ))
    }
}

/// Which keys a reduction measures.
#[derive(Clone, Copy)]
enum Reduction {
    /// The keys now (`Stage::keys`).
    Keys,
    /// Each setup's keys as its last level left them (`Stage::keys_before`).
    KeysBefore,
}

/// The largest gaps (max_gap_deg) of a refining batch, measured only where they decide
/// something or are reported. Flooding the far targets costs about a twentieth of a
/// sweep, and most levels do not need it: a level whose coverage changed by at least the
/// tolerance, or that left a fan, is not calm whatever its gap did. So a level's gap is
/// measured when the level is decisive (and its previous level's then too, from the keys
/// that level left: `Stage::keys_before`), and each setup's last two levels' when the
/// batch ends (its max_gap_deg and max_gap_change_deg). These are the floods of the same
/// keys that measuring every level would run, so the metrics and the decisions are the
/// same as the CPU twin's, which measures every level.
struct LazyGaps {
    /// Whether each setup's current metrics hold a measured gap: a setup whose every
    /// target has a key needs no flooding, so always.
    known: Vec<bool>,
    /// Each setup's metrics of the level before its current one, and whether their gap
    /// is measured.
    before: Vec<GpuMetrics>,
    before_known: Vec<bool>,
    /// Whether this pass measured a setup's new gap (`measure`, then `advance`).
    measured: Vec<bool>,
    target_count: u32,
}

impl LazyGaps {
    /// After level 0's reduction, `flooded` or not.
    fn new(metrics: &[GpuMetrics], target_count: u32, flooded: bool) -> Self {
        let known: Vec<bool> = metrics
            .iter()
            .map(|m| flooded || m.targets_within_10deg >= target_count)
            .collect();
        Self {
            before: metrics.to_vec(),
            before_known: known.clone(),
            measured: vec![false; known.len()],
            known,
            target_count,
        }
    }

    fn far(&self, m: &GpuMetrics) -> bool {
        m.targets_within_10deg < self.target_count
    }

    /// Floods the `setups` on `keys` and puts their gaps into `into`.
    fn flood(
        kernels: &SweepKernels,
        ctx: &GpuContext,
        (stage, p): (&Stage, &GpuParams),
        setups: &[u32],
        keys: Reduction,
        into: &mut [GpuMetrics],
    ) -> Result<(), GpuError> {
        if setups.is_empty() {
            return Ok(());
        }
        let (measured, _) = kernels.reduce(ctx, stage, p, (setups, setups), keys, None)?;
        for &i in setups {
            into[i as usize].worst_target_cos = measured[i as usize].worst_target_cos;
        }
        Ok(())
    }

    /// Measures the gaps that the `decisive` setups' convergence needs: their new level's
    /// (in `now`) and their previous level's (in `metrics`) where not yet measured.
    fn measure(
        &mut self,
        kernels: &SweepKernels,
        ctx: &GpuContext,
        stage: (&Stage, &GpuParams),
        decisive: &[u32],
        (metrics, now): (&mut [GpuMetrics], &mut [GpuMetrics]),
    ) -> Result<(), GpuError> {
        let before: Vec<u32> = decisive
            .iter()
            .copied()
            .filter(|&i| !self.known[i as usize])
            .collect();
        Self::flood(kernels, ctx, stage, &before, Reduction::KeysBefore, metrics)?;
        for &i in &before {
            self.known[i as usize] = true;
        }
        let new: Vec<u32> = decisive
            .iter()
            .copied()
            .filter(|&i| self.far(&now[i as usize]))
            .collect();
        Self::flood(kernels, ctx, stage, &new, Reduction::Keys, now)?;
        for &i in &new {
            self.measured[i as usize] = true;
        }
        Ok(())
    }

    /// Setup `i` moves on to its new level's metrics.
    fn advance(&mut self, i: u32, metrics: &mut [GpuMetrics], now: &[GpuMetrics]) {
        let i = i as usize;
        self.before[i] = metrics[i];
        self.before_known[i] = self.known[i];
        metrics[i] = now[i];
        self.known[i] = std::mem::take(&mut self.measured[i]) || !self.far(&now[i]);
    }

    /// Once no setup refines further: measures every setup's last gap and the one before
    /// it where not yet measured, and its last level's max_gap_change_deg from them.
    fn finish(
        &mut self,
        kernels: &SweepKernels,
        ctx: &GpuContext,
        stage: (&Stage, &GpuParams),
        metrics: &mut [GpuMetrics],
        refinement: &mut [Refinement],
    ) -> Result<(), GpuError> {
        let refined: Vec<bool> = refinement.iter().map(|r| r.levels > 0).collect();
        let before: Vec<u32> = (0..metrics.len() as u32)
            .filter(|&i| !self.before_known[i as usize] && refined[i as usize])
            .collect();
        Self::flood(
            kernels,
            ctx,
            stage,
            &before,
            Reduction::KeysBefore,
            &mut self.before,
        )?;
        let last: Vec<u32> = (0..metrics.len() as u32)
            .filter(|&i| !self.known[i as usize])
            .collect();
        Self::flood(kernels, ctx, stage, &last, Reduction::Keys, metrics)?;
        // Every refined setup's last change, now from measured gaps (the same as a
        // decisive last level computed).
        let gap = |m: &GpuMetrics| convergence_metrics(m, self.target_count)[2];
        for (i, r) in refinement
            .iter_mut()
            .enumerate()
            .filter(|(i, _)| refined[*i])
        {
            r.max_gap_change_deg = (gap(&metrics[i]) - gap(&self.before[i])).abs();
        }
        self.known.fill(true);
        self.before_known.fill(true);
        Ok(())
    }
}

/// cover_gather's workgroups for `setups` setups of a chunk, per window: a block of
/// WORKGROUP_SIZE >> lane_bits pairs of targets per setup, in one row that
/// `gather_stride` spreads over them ([`group_stride`]).
fn gather_groups(target_pairs: u32, setups: u64, lane_bits: u32) -> u64 {
    u64::from(target_pairs.div_ceil(WORKGROUP_SIZE >> lane_bits)) * setups
}

/// How cover_gather is dispatched for a chunk: its split (lanes per pair, windows of
/// records, step limit), and a row of `groups` workgroups per window, spread by `stride`.
struct GatherShape {
    split: GatherSplit,
    groups: u32,
    stride: u32,
}

impl GatherShape {
    /// For a dispatch without a gather.
    const NONE: Self = Self {
        split: GatherSplit {
            lane_bits: 0,
            window_records: 0,
            windows: 0,
            step_limit: 0,
        },
        groups: 0,
        stride: 0,
    };

    /// The shape for a chunk of `setups`: [`GatherSplit::for_records`] for twice its most
    /// evaluations of one setup, crowded at level 0 (`list_mode` 0); without a step limit
    /// on a device other than llvmpipe, which has no loop limit.
    fn new(
        stage: &Stage,
        setups: &ChunkSetups,
        crowded: bool,
        llvmpipe: bool,
        max_groups: u32,
    ) -> Result<Self, GpuError> {
        let mut split = GatherSplit::for_records(2 * setups.most_evals, stage.walk_steps, crowded);
        if !llvmpipe {
            split.step_limit = 0;
        }
        Self::fitted(stage, setups, split, max_groups)
    }

    /// A safe shape for the chunk, eight lanes to a pair where the dispatch fits them.
    fn safe(stage: &Stage, setups: &ChunkSetups, max_groups: u32) -> Result<Self, GpuError> {
        let split = GatherSplit::safe(3, 2 * setups.most_evals, stage.walk_steps);
        Self::fitted(stage, setups, split, max_groups)
    }

    /// The shape of `split`, with fewer lanes (safe, in more windows) where a row of
    /// workgroups would not fit a dispatch.
    fn fitted(
        stage: &Stage,
        setups: &ChunkSetups,
        mut split: GatherSplit,
        max_groups: u32,
    ) -> Result<Self, GpuError> {
        let (pairs, count) = (stage.target_pairs, setups.setups.len() as u64);
        while split.lane_bits > 0
            && gather_groups(pairs, count, split.lane_bits) > u64::from(max_groups)
        {
            split = GatherSplit::safe(split.lane_bits - 1, 2 * setups.most_evals, stage.walk_steps);
        }
        let groups = gather_groups(pairs, count, split.lane_bits);
        if groups > u64::from(max_groups) || split.windows > max_groups {
            return Err(GpuError::TooLarge {
                message: format!(
                    "a chunk of {count} setups needs {groups} x {} workgroups for the metric stage, the device dispatches {max_groups} per dimension",
                    split.windows
                ),
            });
        }
        let groups = groups as u32;
        Ok(Self {
            split,
            groups,
            stride: group_stride(groups),
        })
    }
}

/// Whether a chunk of `setups` setups can be gathered in one dispatch on this device, one
/// lane a pair. The batch budgets keep it so (at most TARGET_BUDGET_BYTES / TARGET_BYTES
/// targets per batch, a block per 64 pairs: about 22 000 workgroups); a split with more
/// lanes a pair takes fewer where its row would not fit ([`GatherShape::fitted`]).
fn check_gather_groups(target_pairs: u32, setups: u64, max_groups: u32) -> Result<u32, GpuError> {
    let groups = gather_groups(target_pairs, setups, 0);
    u32::try_from(groups)
        .ok()
        .filter(|&g| g <= max_groups)
        .ok_or_else(|| GpuError::TooLarge {
            message: format!(
                "a batch of {setups} setups needs {groups} workgroups for the metric stage, the device dispatches {max_groups}"
            ),
        })
}

/// The parameters of a batch run as one chunk and one part of `count` evaluations, cold
/// (no warm store), with cover_gather's `shape`, and their uniform buffer (writable, for
/// a second gather).
fn one_chunk(
    ctx: &GpuContext,
    p: GpuParams,
    count: u32,
    shape: &GatherShape,
) -> (GpuParams, wgpu::Buffer) {
    let params = GpuParams {
        eval_start: 0,
        eval_count: count,
        part_start: 0,
        part_count: count,
        warm_start: 0,
        gather_stride: shape.stride,
        gather_lane_bits: shape.split.lane_bits,
        gather_window: shape.split.window_records,
        gather_step_limit: shape.split.step_limit,
        ..p
    };
    let buffer = ctx
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
    (params, buffer)
}

/// Submits `encoder` and waits until the device has run it.
fn submit_and_wait(ctx: &GpuContext, encoder: wgpu::CommandEncoder) -> Result<(), GpuError> {
    let index = ctx.queue.submit([encoder.finish()]);
    wait_for(ctx, index)
}

/// Waits until the device has run every submission so far.
fn wait_for_all(ctx: &GpuContext) -> Result<(), GpuError> {
    wait_until(ctx, None)
}

/// Waits until the device has run the submission `index` (and those before it).
fn wait_for(ctx: &GpuContext, index: wgpu::SubmissionIndex) -> Result<(), GpuError> {
    wait_until(ctx, Some(index))
}

/// Waits until the device has run `index`, or without one every submission so far.
fn wait_until(ctx: &GpuContext, index: Option<wgpu::SubmissionIndex>) -> Result<(), GpuError> {
    ctx.device
        .poll(wgpu::PollType::Wait {
            submission_index: index,
            timeout: None,
        })
        .map(|_| ())
        .map_err(|e| GpuError::Readback {
            message: e.to_string(),
        })
}

/// Bytes of an entry of a warm store (ω as vec4<f32>: `warm` in solve.wgsl), counted in a
/// pass's list budget beside LIST_ENTRY_BYTES per entry.
const WARM_ENTRY_BYTES: u64 = 16;

/// Consecutive entries of a warm store: one setup's last level's ω.
struct WarmRange {
    store: wgpu::Buffer,
    first: u64,
    count: u64,
}

/// Bit `index` of a bit array.
fn bit(words: &[u32], index: u64) -> bool {
    words
        .get((index / 32) as usize)
        .is_some_and(|w| (w >> (index % 32)) & 1 == 1)
}

/// The bind groups of a level.
struct LevelBinds {
    solve: wgpu::BindGroup,
    select: wgpu::BindGroup,
    cover_fill: wgpu::BindGroup,
    cover_gather: wgpu::BindGroup,
    pairs: wgpu::BindGroup,
    refine: wgpu::BindGroup,
}

/// A level's buffers beside the batch's: its list (or the one-word stand-in), its
/// refinement flags, per setup the index of its first evaluation in the level, and the
/// warm store the level's solves read their parents' ω from and write theirs to.
struct LevelBuffers<'a> {
    /// (setup, sample, parent) per entry, for the solve.
    list: &'a wgpu::Buffer,
    /// (setup, sample) per entry, as texels (rg32uint), for the kernels after the solve.
    list_copy: &'a wgpu::Texture,
    flags: &'a wgpu::Buffer,
    setup_first: &'a wgpu::Buffer,
    warm: &'a wgpu::Buffer,
}

/// The setups (batch-local, ascending, at least one) a chunk's evaluations belong to. A
/// refinement level's list holds only the setups still refining, so these need not be
/// consecutive: cover_scan and cover_gather run on these alone.
struct ChunkSetups {
    setups: Vec<u32>,
    /// The most evaluations of one setup in the chunk.
    most_evals: u64,
}

impl ChunkSetups {
    fn first(&self) -> u32 {
        self.setups[0]
    }

    /// Setups from the first to the last: the chunk's rows of bucket counts.
    fn span(&self) -> u32 {
        self.setups[self.setups.len() - 1] - self.setups[0] + 1
    }
}

/// The metric stage's buffers of a batch and its reduction's bind groups.
struct Stage {
    // The tables of `CoverTables`, as textures (`table`).
    targets: wgpu::Texture,
    gather: wgpu::Texture,
    tile_offsets: wgpu::Texture,
    tiles: wgpu::Texture,
    gather_targets: wgpu::Texture,
    /// Number of pairs of antipodal targets (`gather_targets`).
    target_pairs: u32,
    /// `CoverTables::walk_steps`.
    walk_steps: u64,
    /// cover_gather's overflow flag (one word): set when a walk takes more loop trips
    /// than its split's step limit, or its loops were cut short (the canary).
    gather_overflow: wgpu::Buffer,
    /// The flag copied after each gather, in the gather's submission, to be mapped
    /// without another one.
    gather_overflow_read: wgpu::Buffer,
    /// Per setup of a chunk: bucket counts, then offsets (BUCKET_ROW words).
    buckets: wgpu::Buffer,
    /// The offsets, copied for cover_fill and cover_gather to read as texels.
    buckets_copy: wgpu::Texture,
    /// The solve's evaluation buffer (SolveBuffers::evals).
    evals: wgpu::Buffer,
    /// The chunk's evaluations, copied once it is solved for the kernels after the solve
    /// (TEXELS_PER_EVAL per evaluation: `load_eval` in common.wgsl).
    evals_copy: wgpu::Texture,
    /// The solve's speed and energy maps (SolveBuffers::map_bits, energy_keys), and their
    /// copies for select once a chunk is solved (and the speed map's again for metrics);
    /// `map_words` of each in use.
    map_bits: wgpu::Buffer,
    energy_keys: wgpu::Buffer,
    map_copy: wgpu::Texture,
    energy_copy: wgpu::Texture,
    map_words: u64,
    /// Pixels per setup of the maps.
    pixel_count: u32,
    /// Per evaluation of a chunk: the bucket slots and seed pixels of a and −a.
    slots: wgpu::Buffer,
    /// Two records per evaluation of a chunk (a and −a), bucket by bucket.
    records: wgpu::Texture,
    /// The chunk's setups (GpuCoverParams).
    chunk_params: wgpu::Buffer,
    /// The chunk's setups as a list (ChunkSetups::setups), for cover_scan and cover_gather.
    chunk_setups: wgpu::Buffer,
    /// The setups a reduction measures (`reduce`).
    reduce_setups: wgpu::Buffer,
    /// Those of them it floods: the ones with far targets.
    flood_setups: wgpu::Buffer,
    target_nside: u32,
    scan_bind: wgpu::BindGroup,
    keys: wgpu::Buffer,
    /// Per setup, its keys as its last level left them, copied before each pass that
    /// holds it (`LazyGaps`).
    keys_before: wgpu::Buffer,
    /// The keys, copied for the flooding to read as texels.
    keys_copy: wgpu::Texture,
    /// Setups × targets: the words of `keys` in use.
    target_words: u64,
    map_winner: wgpu::Buffer,
    energy_winner: wgpu::Buffer,
    metrics: wgpu::Buffer,
    gap_rounds: Vec<wgpu::BindGroup>,
    metrics_bind: wgpu::BindGroup,
}
