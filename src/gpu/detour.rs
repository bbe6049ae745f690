//! The GPU backend of the detour value iteration: values ping-pong between two buffers,
//! one dispatch per Jacobi sweep, each reading the last sweep's values (and the axes) as
//! texels copied from them; only the per-sweep largest change is read back until the
//! field has converged.

use wgpu::util::DeviceExt;

use super::context::{GpuContext, GpuError};
use super::shaders::{Specialisation, assemble};
use super::sweep::{bind_with_textures, copy_rows, read_back, table, texture, view, whole_rows};
use crate::sweep::detour::{
    CONVERGENCE_STEP_FRACTION, DETOUR_WORKGROUP_SIZE, DetourField, DetourProblem,
};

/// Sweeps submitted between two convergence checks.
const SWEEPS_PER_CHECK: u32 = 3;

/// The compiled detour kernel.
pub struct DetourKernel {
    pipeline: wgpu::ComputePipeline,
}

impl DetourKernel {
    /// Compiles the kernel.
    pub fn new(ctx: &GpuContext) -> Result<Self, GpuError> {
        let source =
            assemble("detour", Specialisation::NONE).ok_or_else(|| GpuError::Pipeline {
                kernel: "detour".to_owned(),
                message: "no such kernel".to_owned(),
            })?;
        Ok(Self {
            pipeline: ctx.compute_pipeline("detour", &source)?,
        })
    }

    /// Runs value iteration to convergence (or `max_sweeps`) and reads the field back;
    /// `None` when `cancel` was set (polled between windows of SWEEPS_PER_CHECK sweeps).
    pub fn solve(
        &self,
        ctx: &GpuContext,
        problem: &DetourProblem,
        max_sweeps: u32,
        cancel: &std::sync::atomic::AtomicBool,
    ) -> Result<Option<DetourField>, GpuError> {
        // Each cell's sweep is one loop over the axes: llvmpipe would end it at its loop
        // limit (GpuError::LoopsCut), and the cell would miss the axes after.
        let axes = problem.axes.len() as u64;
        if ctx.is_llvmpipe() && axes > crate::sweep::cover::LOOP_BUDGET {
            return Err(GpuError::LoopsCut {
                adapter: ctx.describe(),
                what: format!("value iteration over {axes} axes"),
                hint: "each cell's relaxation loops once over every axis; a coarser [detour] axis_nside would fit".to_owned(),
            });
        }
        let cells = problem.grid.cell_count() as u64;
        let initial = problem.initial_values();
        let device = &ctx.device;
        let usage = wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST;
        // The sweeps write a buffer; the next reads it through a copy in texels
        // (copy_rows: whole rows).
        let mut padded: Vec<u32> = initial.iter().map(|v| v.to_bits()).collect();
        padded.resize(whole_rows(cells) as usize, 0);
        let values = [
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("detour values a"),
                contents: bytemuck::cast_slice(&padded),
                usage,
            }),
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("detour values b"),
                contents: bytemuck::cast_slice(&padded),
                usage,
            }),
        ];
        let values_in = texture(
            ctx,
            "detour values in",
            wgpu::TextureFormat::R32Uint,
            cells,
            wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("detour params"),
            contents: bytemuck::bytes_of(&problem.params()),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let axes = table(
            ctx,
            "detour axes",
            wgpu::TextureFormat::Rgba32Uint,
            bytemuck::cast_slice(&problem.axes),
        );
        // One change word per sweep of a check window.
        let changes: Vec<wgpu::Buffer> = (0..SWEEPS_PER_CHECK)
            .map(|_| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("detour change"),
                    size: 4,
                    usage,
                    mapped_at_creation: false,
                })
            })
            .collect();
        // A sweep from values[from] writes values[1 − from].
        let group = |from: usize, slot: usize| {
            bind_with_textures(
                ctx,
                &self.pipeline,
                &[&params, &values[1 - from], &changes[slot]],
                &[&view(&axes), &view(&values_in)],
            )
        };
        let groups: Vec<[wgpu::BindGroup; 2]> = (0..SWEEPS_PER_CHECK as usize)
            .map(|slot| [group(0, slot), group(1, slot)])
            .collect();
        let workgroups = cells.div_ceil(u64::from(DETOUR_WORKGROUP_SIZE)) as u32;
        let tolerance =
            CONVERGENCE_STEP_FRACTION * problem.grid.spacing_rad * problem.best_cost_per_rad;
        let mut sweeps = 0u32;
        let mut current = 0usize;
        let mut final_change = 0.0f32;
        let mut converged = false;
        while sweeps < max_sweeps && !converged {
            if cancel.load(std::sync::atomic::Ordering::Relaxed) {
                return Ok(None);
            }
            let window = SWEEPS_PER_CHECK.min(max_sweeps - sweeps);
            for change in &changes {
                ctx.queue.write_buffer(change, 0, &[0u8; 4]);
            }
            let mut encoder = device.create_command_encoder(&Default::default());
            for slot_groups in groups.iter().take(window as usize) {
                copy_rows(&mut encoder, &values[current], &values_in, cells);
                let mut pass = encoder.begin_compute_pass(&Default::default());
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &slot_groups[current], &[]);
                pass.dispatch_workgroups(workgroups, 1, 1);
                drop(pass);
                current = 1 - current;
            }
            ctx.queue.submit([encoder.finish()]);
            let words = read_back(
                ctx,
                &changes.iter().take(window as usize).collect::<Vec<_>>(),
            )?;
            sweeps += window;
            final_change = words
                .last()
                .and_then(|w| w.first())
                .map_or(f32::INFINITY, |w| f32::from_bits(*w));
            converged = final_change <= tolerance;
        }
        let values = read_back(ctx, &[&values[current]])?
            .pop()
            .unwrap_or_default()
            .into_iter()
            .take(cells as usize)
            .map(f32::from_bits)
            .collect();
        Ok(Some(DetourField {
            grid: problem.grid,
            values,
            best_cost_per_rad: problem.best_cost_per_rad,
            sweeps,
            final_change,
            converged,
            single_axis: None,
        }))
    }
}
