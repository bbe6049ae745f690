//! The WGSL kernels, assembled exactly as the app runs them: generated constants, then
//! `shaders/common.wgsl`, then the kernel. The naga test validates these same strings.

use crate::sweep::cover::wgsl_cover_constants;
use crate::sweep::coverage::wgsl_coverage_constants;
use crate::sweep::detour::{DETOUR_WORKGROUP_SIZE, UNREACHABLE};
use crate::sweep::kernel_types::wgsl_constants;

/// Code shared by every kernel.
pub const COMMON: &str = include_str!("../../shaders/common.wgsl");

/// (name, source) of every kernel, in pipeline order.
pub const KERNELS: &[(&str, &str)] = &[
    ("solve", include_str!("../../shaders/solve.wgsl")),
    ("select", include_str!("../../shaders/select.wgsl")),
    ("cover_scan", include_str!("../../shaders/cover_scan.wgsl")),
    ("cover_fill", include_str!("../../shaders/cover_fill.wgsl")),
    (
        "cover_gather",
        include_str!("../../shaders/cover_gather.wgsl"),
    ),
    ("gap", include_str!("../../shaders/gap.wgsl")),
    ("pairs", include_str!("../../shaders/pairs.wgsl")),
    ("refine", include_str!("../../shaders/refine.wgsl")),
    ("metrics", include_str!("../../shaders/metrics.wgsl")),
    ("detour", include_str!("../../shaders/detour.wgsl")),
];

/// What the solve kernel is specialised on (the other kernels ignore it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Specialisation {
    /// Contact samples per setup (fixed-trip loops over private arrays).
    pub sample_count: u32,
    /// Twist mode: compile the (ω, v) solve; rotation-only kernels leave it out, so it
    /// costs them no registers.
    pub twist: bool,
    /// One contact sample per ring: compile the split Newton step for sticking point
    /// contacts (`split_newton_solve`), which patch kernels leave out.
    pub point_contacts: bool,
}

impl Specialisation {
    /// For kernels that do not depend on it.
    pub const NONE: Self = Self {
        sample_count: 1,
        twist: false,
        point_contacts: false,
    };
}

/// The full source of kernel `name` specialised on `spec`, or `None` if there is no such
/// kernel.
pub fn assemble(name: &str, spec: Specialisation) -> Option<String> {
    KERNELS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, kernel)| assemble_source(kernel, spec))
}

/// `kernel` (WGSL source) after the generated constants and `shaders/common.wgsl`, as
/// [`assemble`] builds every kernel (tests run common functions through it).
pub fn assemble_source(kernel: &str, spec: Specialisation) -> String {
    format!(
        "{}{}{}const SAMPLE_COUNT: u32 = {}u;\nconst TWIST: bool = {};\nconst POINT_CONTACTS: bool = {};\nconst DETOUR_WORKGROUP_SIZE: u32 = {DETOUR_WORKGROUP_SIZE}u;\nconst DETOUR_UNREACHABLE: f32 = {UNREACHABLE:e};\n{COMMON}\n{kernel}",
        wgsl_constants(),
        wgsl_coverage_constants(),
        wgsl_cover_constants(),
        spec.sample_count.max(1),
        spec.twist,
        spec.point_contacts
    )
}
