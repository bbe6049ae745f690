//! Every kernel in shaders/ parses and validates with naga, assembled exactly as the app
//! assembles it at run time, and every .wgsl file is part of some kernel.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ringsweep::gpu::shaders::{KERNELS, Specialisation, assemble, assemble_source};
use ringsweep::rng::SplitMix64;
use ringsweep::sweep::kernel_types::MAX_SAMPLES_PER_SETUP;
use wgpu::util::DeviceExt;

mod common;

#[test]
fn every_shader_validates_as_assembled() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders");
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "wgsl"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert!(files.len() >= 2, "found no shaders in {dir}: {files:?}");
    assert!(
        files.iter().any(|f| f == "common"),
        "shaders/common.wgsl is missing"
    );
    let mut validated = 0;
    for file in files.iter().filter(|f| *f != "common") {
        assert!(
            KERNELS.iter().any(|(name, _)| name == file),
            "shaders/{file}.wgsl is not in gpu::shaders::KERNELS"
        );
        // The solve kernel is specialised on the samples per setup and on twist mode:
        // check the extremes of both.
        for (sample_count, twist) in [
            (1, false),
            (3, false),
            (3, true),
            (15, true),
            (MAX_SAMPLES_PER_SETUP as u32, false),
            (MAX_SAMPLES_PER_SETUP as u32, true),
        ] {
            let source = assemble(
                file,
                Specialisation {
                    sample_count,
                    twist,
                    point_contacts: !twist,
                },
            )
            .unwrap();
            let module = naga::front::wgsl::parse_str(&source)
                .unwrap_or_else(|e| panic!("{file}: {}", e.emit_to_string(&source)));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::default(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{file}: {}", e.emit_to_string(&source)));
            assert!(
                module.entry_points.iter().any(|e| e.name == "main"),
                "{file} has no entry point main"
            );
        }
        validated += 1;
    }
    assert_eq!(validated, KERNELS.len(), "every kernel must have its file");
}

/// Runs `source` — binding 0 `input` (read), binding 1 an output of as many words — with
/// `invocations` invocations in workgroups of 64, and reads back the output.
fn run_words_kernel(
    ctx: &ringsweep::gpu::GpuContext,
    source: &str,
    input: &[u32],
    invocations: usize,
) -> Vec<u32> {
    let pipeline = ctx.compute_pipeline("test kernel", source).unwrap();
    let input = ctx
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("input"),
            contents: bytemuck::cast_slice(input),
            usage: wgpu::BufferUsages::STORAGE,
        });
    let out = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("out"),
        size: input.size().max(4),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: input.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: out.as_entire_binding(),
            },
        ],
    });
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.dispatch_workgroups((invocations as u32).div_ceil(64), 1, 1);
    }
    ctx.queue.submit([encoder.finish()]);
    ringsweep::gpu::sweep::read_back(ctx, &[&out])
        .unwrap()
        .remove(0)
}

/// The kernel that runs common.wgsl's udiv and umod over (n, d) pairs.
const DIVIDE_KERNEL: &str = "
@group(0) @binding(0) var<storage, read> pairs: array<vec2<u32>>;
@group(0) @binding(1) var<storage, read_write> out: array<vec2<u32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x < arrayLength(&pairs)) {
        let p = pairs[gid.x];
        out[gid.x] = vec2<u32>(udiv(p.x, p.y), umod(p.x, p.y));
    }
}
";

/// The (n, d) pairs the division is checked on: every divisor the sweeps use in kind
/// (strides, grid resolutions and their powers, powers of two and their neighbours, up
/// to 2^30 − 1) with the dividends where an f32 estimate is most likely off: 0, 1, the
/// multiples of d and their neighbours, the f32 rounding boundaries near 2^24 and the top
/// of the u32 range; then random pairs.
fn division_cases() -> Vec<[u32; 2]> {
    let mut divisors: Vec<u32> = vec![
        1, 2, 3, 5, 6, 7, 10, 64, 100, 104, 832, 1664, 6656, 10_816, 64_896, 65_536, 692_224,
        2_768_896, 11_075_584,
    ];
    for k in 1..30 {
        divisors.extend([(1u32 << k) - 1, 1 << k, (1 << k) + 1]);
    }
    let mut rng = SplitMix64::new(12);
    for _ in 0..200 {
        divisors.push(1 + rng.below(1 << 30) as u32);
    }
    let mut cases = Vec::new();
    for &d in &divisors {
        let mut dividends: Vec<u64> = vec![0, 1, 2, u64::from(u32::MAX), u64::from(u32::MAX) - 1];
        for base in [1u64 << 24, 1 << 31, u64::from(u32::MAX) - u64::from(d)] {
            for delta in 0..4 {
                dividends.extend([base + delta, base.saturating_sub(delta + 1)]);
            }
        }
        for q in (0..64u64).chain((0..64).map(|_| rng.below((u32::MAX / d) as usize + 1) as u64)) {
            let m = q * u64::from(d);
            dividends.extend([m, m + 1, m + u64::from(d) - 1, m.saturating_sub(1)]);
        }
        for _ in 0..64 {
            dividends.push(rng.below(1 << 32) as u64);
        }
        for n in dividends {
            if let Ok(n) = u32::try_from(n) {
                cases.push([n, d]);
            }
        }
    }
    cases
}

#[test]
fn udiv_and_umod_divide_exactly_on_the_gpu() {
    let Some(ringsweep::engine::Backend::Gpu { ctx, .. }) = common::gpu_backend() else {
        return;
    };
    let cases = division_cases();
    let source = assemble_source(DIVIDE_KERNEL, Specialisation::NONE);
    let words = run_words_kernel(&ctx, &source, bytemuck::cast_slice(&cases), cases.len());
    let mut wrong = Vec::new();
    for (k, &[n, d]) in cases.iter().enumerate() {
        let got = [words[2 * k], words[2 * k + 1]];
        if got != [n / d, n % d] {
            wrong.push(format!("{n} / {d}: {got:?}, not {:?}", [n / d, n % d]));
        }
    }
    assert!(
        wrong.is_empty(),
        "{} of {} divisions wrong on {}, e.g. {:?}",
        wrong.len(),
        cases.len(),
        ctx.describe(),
        &wrong[..wrong.len().min(5)]
    );
    eprintln!("{} divisions exact on {}", cases.len(), ctx.describe());
}

/// A kernel in which invocation i runs a loop of counts[i] iterations, nested in an
/// outer loop of three (llvmpipe counts every loop's iterations against one budget), then
/// asks common.wgsl's canary whether its loops were cut (counts[63]: the canary's trips):
/// out[i] is the iterations run, with bit 31 set when the canary says so.
const LOOP_KERNEL: &str = "
@group(0) @binding(0) var<storage, read> counts: array<u32>;
@group(0) @binding(1) var<storage, read_write> out: array<u32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = counts[gid.x];
    var done = 0u;
    for (var round = 0u; round < 3u; round = round + 1u) {
        for (var i = 0u; i < n / 3u; i = i + 1u) {
            done = done + 1u;
        }
    }
    out[gid.x] = done | (u32(loops_were_cut(counts[63])) << 31u);
}
";

/// The loop budget the gather keeps to (`sweep::cover::LOOP_BUDGET`, for llvmpipe, which
/// ends every loop of a SIMD vector once it has run 65 535 iterations in all) runs in
/// full on this adapter, in every lane of a vector, and the canary (`loops_were_cut`)
/// sees no cut; on llvmpipe a longer loop is indeed cut short, which is what the budget
/// is for, and the canary says so.
#[test]
fn the_loop_budget_runs_in_full_and_the_canary_sees_cuts() {
    use ringsweep::sweep::cover::{LOOP_BUDGET, VECTOR_LANES};
    let Some(ringsweep::engine::Backend::Gpu { ctx, .. }) = common::gpu_backend() else {
        return;
    };
    let budget = LOOP_BUDGET as u32 / 3 * 3;
    // Lanes 0..8 at the budget; lanes 8..16 at 120 000.
    let counts: Vec<u32> = (0..64u32)
        .map(|i| match i {
            0..8 => budget,
            8..16 => 120_000,
            63 => ringsweep::sweep::kernel_types::LOOP_CANARY_TRIPS,
            _ => 0,
        })
        .collect();
    let source = assemble_source(LOOP_KERNEL, Specialisation::NONE);
    let words = run_words_kernel(&ctx, &source, &counts, counts.len());
    let done: Vec<u32> = words.iter().map(|w| w & 0x7fff_ffff).collect();
    let cut: Vec<bool> = words.iter().map(|w| w >> 31 == 1).collect();
    let llvmpipe = ctx.is_llvmpipe();
    for (i, &cut) in cut.iter().enumerate() {
        assert_eq!(
            cut,
            llvmpipe && (8..16).contains(&i),
            "the canary of invocation {i}"
        );
    }
    assert_eq!(
        &done[..VECTOR_LANES as usize],
        &vec![budget; VECTOR_LANES as usize][..],
        "loops of the budget cut short on {}",
        ctx.describe()
    );
    eprintln!(
        "on {}: loops of {budget} iterations run in full; of 120000: {}",
        ctx.describe(),
        done[8]
    );
    if llvmpipe {
        assert!(
            done[8] < 120_000,
            "llvmpipe ran 120000 loop iterations: {}",
            done[8]
        );
    }
}
