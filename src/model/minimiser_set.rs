//! When the least-power motion is not unique (MODEL.md §2, "Uniqueness").
//!
//! P(x) = Σ c |σ_j(x)| is convex in the motion x = (ω, β) but not always strictly convex:
//! two point contacts whose friction forces balance along the line between them leave a
//! whole segment of motions with the same, least power. This module measures that set at
//! a minimiser x*:
//!
//! 1. Along a direction d in which the set extends, every slipping sample's slip changes
//!    parallel to itself (J d ∥ σ̂, otherwise |σ| would curve up) and every sticking
//!    sample's not at all (J d = 0, since x* lies inside the set). These are linear
//!    conditions on d: the candidate directions are the null space of
//!    Σ_slipping r rᵀ + Σ_sticking JᵀJ, r = Jᵀ(n × σ̂).
//! 2. Along each candidate direction (both signs) a line search on the hard power finds
//!    how far P stays within `SET_POWER_REL` of P(x*): the ends of the set. A set that
//!    reaches `UNBOUNDED_SCALE` natural scales is unbounded (a free spin).
//! 3. `ambiguity_deg` is the largest angle between the axes of two motions found; the
//!    reported motion is the midpoint of the two ends that span it (for two slipping
//!    contacts: the point of equal slips, which is also the limit of the ε-smoothed
//!    minimiser and what a symmetric hand does in a rigid-body simulation).
//!
//! Unknowns are scaled so that they share one unit: ω (rad/s) and β / max|q| (rad/s).

use glam::DVec3;

use super::layout::ContactSample;
use super::linalg::{MAX_UNKNOWNS, symmetric_eigen};

/// A motion is called ambiguous (`underdetermined`) when the axes of equally good motions
/// span more than this (degrees).
pub const AMBIGUOUS_DEG: f64 = 0.5;
/// The set is {x : P(x) ≤ P(x*) (1 + SET_POWER_REL) + SET_POWER_REL Σ c |u|}: equal power
/// to working precision (the second term keeps it meaningful when P(x*) ≈ 0).
pub const SET_POWER_REL: f64 = 1e-9;
/// A set shorter than this many natural scales (max|u| / max|q|) is a point: its axes
/// span less than ~0.06°, and its "ends" would only reflect the curvature at the minimum.
pub const SET_EXTENT_MIN: f64 = 1e-3;
/// A sample sticks when its slip is at most this fraction of the largest belt speed (at
/// the polished minimiser, whose smoothing is far smaller).
pub const STICKING_SLIP_REL: f64 = 1e-6;
/// Null directions: eigenvalues of the condition matrix at most this fraction of its trace.
pub const NULL_EIGENVALUE_REL: f64 = 1e-9;
/// A set that reaches this many natural scales (max|u| / max|q|) is unbounded.
pub const UNBOUNDED_SCALE: f64 = 1e4;
/// Slip smoothing of the polished minimiser the set is measured at, as a fraction of the
/// largest belt speed (the smoothed power then exceeds the hard one by at most that).
pub const POLISH_SMOOTHING_REL: f64 = 1e-8;

/// One end of the minimiser set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SetEnd {
    /// Angular velocity ω (rad/s, hand frame).
    pub omega_rad_s: DVec3,
    /// Translation v (mm/s, hand frame; zero in rotation mode).
    pub velocity_mm_s: DVec3,
}

/// How far the least-power motions reach.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ambiguity {
    /// Largest angle between the axes of two least-power motions (degrees): 0 when the
    /// motion is unique, 180 when the set is unbounded.
    pub ambiguity_deg: f64,
    /// The two ends of the set whose axes span `ambiguity_deg`; empty when the set is a
    /// point or unbounded.
    pub ends: Vec<SetEnd>,
    /// The set is unbounded (a spin or a translation that costs nothing).
    pub unbounded: bool,
}

impl Ambiguity {
    /// Whether the model has no single answer worth the name (axes spread above
    /// [`AMBIGUOUS_DEG`], or a free motion).
    pub fn is_ambiguous(&self) -> bool {
        self.unbounded || self.ambiguity_deg > AMBIGUOUS_DEG
    }

    /// The midpoint of the ends, the reported motion when the set is a bounded segment.
    pub fn midpoint(&self) -> Option<SetEnd> {
        match self.ends.as_slice() {
            [a, b] => Some(SetEnd {
                omega_rad_s: (a.omega_rad_s + b.omega_rad_s) * 0.5,
                velocity_mm_s: (a.velocity_mm_s + b.velocity_mm_s) * 0.5,
            }),
            _ => None,
        }
    }
}

/// Slips as an affine function of the scaled unknowns y: σ_j(y) = a_j + Σ_k y_k J_jk.
struct AffineSlips<'a> {
    samples: &'a [ContactSample],
    /// Orthonormal free translation directions (empty in rotation mode).
    basis: &'a [DVec3],
    /// max|q| (mm): β = y · max|q| for the translation unknowns.
    radius_mm: f64,
    n: usize,
}

impl AffineSlips<'_> {
    fn columns(&self, s: &ContactSample) -> [DVec3; MAX_UNKNOWNS] {
        let project = |v: DVec3| v - s.normal * v.dot(s.normal);
        let mut columns = [DVec3::ZERO; MAX_UNKNOWNS];
        for (k, e) in [DVec3::X, DVec3::Y, DVec3::Z].into_iter().enumerate() {
            columns[k] = project(s.point_mm.cross(e));
        }
        for (k, t) in self.basis.iter().enumerate() {
            columns[3 + k] = -project(*t) * self.radius_mm;
        }
        columns
    }

    fn motion(&self, y: &[f64; MAX_UNKNOWNS]) -> SetEnd {
        let velocity_mm_s = self
            .basis
            .iter()
            .enumerate()
            .map(|(k, t)| *t * (y[3 + k] * self.radius_mm))
            .sum();
        SetEnd {
            omega_rad_s: DVec3::new(y[0], y[1], y[2]),
            velocity_mm_s,
        }
    }

    fn slip(&self, s: &ContactSample, y: &[f64; MAX_UNKNOWNS]) -> DVec3 {
        let m = self.motion(y);
        let relative = s.belt_velocity_mm_s - m.velocity_mm_s - m.omega_rad_s.cross(s.point_mm);
        relative - s.normal * relative.dot(s.normal)
    }

    /// The hard (unsmoothed) frictional power (N·mm/s).
    fn power(&self, y: &[f64; MAX_UNKNOWNS]) -> f64 {
        self.samples
            .iter()
            .map(|s| s.weight_n * self.slip(s, y).length())
            .sum()
    }
}

/// Measures the minimiser set at `omega_rad_s`, `velocity_mm_s` (a minimiser of P for
/// `samples`, polished to [`POLISH_SMOOTHING_REL`]; `basis`: orthonormal free translation
/// directions, empty in rotation mode).
pub fn measure(
    samples: &[ContactSample],
    basis: &[DVec3],
    omega_rad_s: DVec3,
    velocity_mm_s: DVec3,
) -> Ambiguity {
    let (max_speed, radius_mm) = super::equilibrium::scales(samples);
    if max_speed == 0.0 || radius_mm == 0.0 {
        return Ambiguity::default();
    }
    let slips = AffineSlips {
        samples,
        basis,
        radius_mm,
        n: 3 + basis.len().min(3),
    };
    let n = slips.n;
    let mut start = [0.0; MAX_UNKNOWNS];
    start[..3].copy_from_slice(&omega_rad_s.to_array());
    for (k, t) in basis.iter().enumerate() {
        start[3 + k] = velocity_mm_s.dot(*t) / radius_mm;
    }
    let null = null_basis(&slips, &start, max_speed);
    if null.is_empty() {
        return Ambiguity::default();
    }
    let scale = max_speed / radius_mm;
    let power_scale: f64 = samples
        .iter()
        .map(|s| s.weight_n * s.belt_velocity_mm_s.length())
        .sum();
    let level = slips.power(&start) * (1.0 + SET_POWER_REL) + SET_POWER_REL * power_scale;
    // The end of the set from `start` along `d`, `None` when it is unbounded.
    let end_along = |d: &[f64; MAX_UNKNOWNS]| {
        reach(&slips, &start, d, level, scale).map(|t| {
            let mut end = start;
            for k in 0..n {
                end[k] += t * d[k];
            }
            end
        })
    };
    let mut points = vec![start];
    let mut unbounded = false;
    if null.len() == 2 {
        // A planar set (a polygon): rays around the plane, then each end of the widest
        // pair refined by a golden-section search over the ray's angle.
        let in_plane = |theta: f64| {
            let mut d = [0.0; MAX_UNKNOWNS];
            for k in 0..n {
                d[k] = theta.cos() * null[0][k] + theta.sin() * null[1][k];
            }
            d
        };
        let step = std::f64::consts::TAU / PLANE_RAYS as f64;
        let mut rays = Vec::new();
        for i in 0..PLANE_RAYS {
            let theta = i as f64 * step;
            match end_along(&in_plane(theta)) {
                Some(end) => rays.push((theta, end)),
                None => unbounded = true,
            }
        }
        if !unbounded && let Some((_, Some((i, j)))) = widest(&slips, &rays_points(&rays), scale) {
            let (mut a, mut b) = (rays[i], rays[j]);
            for _round in 0..PLANE_REFINEMENTS {
                for moving_a in [true, false] {
                    let (moving, fixed) = if moving_a { (a, b) } else { (b, a) };
                    let angle_to_fixed = |theta: f64| {
                        end_along(&in_plane(theta))
                            .map(|end| axis_angle_deg(&slips, &end, &fixed.1, scale))
                            .unwrap_or(0.0)
                    };
                    let theta =
                        golden_section_max(angle_to_fixed, moving.0 - step, moving.0 + step);
                    if let Some(end) = end_along(&in_plane(theta))
                        && axis_angle_deg(&slips, &end, &fixed.1, scale)
                            >= axis_angle_deg(&slips, &moving.1, &fixed.1, scale)
                    {
                        if moving_a {
                            a = (theta, end);
                        } else {
                            b = (theta, end);
                        }
                    }
                }
            }
            rays.push(a);
            rays.push(b);
        }
        points.extend(rays_points(&rays));
    } else {
        for d in directions_in(&null, n) {
            match end_along(&d) {
                Some(end) => points.push(end),
                None => unbounded = true,
            }
        }
    }
    if unbounded {
        return Ambiguity {
            ambiguity_deg: 180.0,
            ends: Vec::new(),
            unbounded: true,
        };
    }
    match widest(&slips, &points, scale) {
        Some((angle, Some((i, j)))) => Ambiguity {
            ambiguity_deg: angle,
            ends: vec![slips.motion(&points[i]), slips.motion(&points[j])],
            unbounded: false,
        },
        _ => Ambiguity::default(),
    }
}

/// Rays around a planar set.
const PLANE_RAYS: usize = 36;
/// Refinement rounds of the widest pair of a planar set.
const PLANE_REFINEMENTS: usize = 3;

fn rays_points(rays: &[(f64, [f64; MAX_UNKNOWNS])]) -> Vec<[f64; MAX_UNKNOWNS]> {
    rays.iter().map(|(_, p)| *p).collect()
}

/// Angle between the axes of two motions (degrees; 0 when either barely turns).
fn axis_angle_deg(
    slips: &AffineSlips,
    a: &[f64; MAX_UNKNOWNS],
    b: &[f64; MAX_UNKNOWNS],
    scale: f64,
) -> f64 {
    let floor = 1e-9 * scale;
    let (a, b) = (slips.motion(a).omega_rad_s, slips.motion(b).omega_rad_s);
    if a.length() > floor && b.length() > floor {
        a.angle_between(b).to_degrees()
    } else {
        0.0
    }
}

/// The pair of `points` whose axes are farthest apart (ties: the farthest apart in
/// motion), with that angle; the pair is `None` when all points lie within
/// [`SET_EXTENT_MIN`] natural scales of each other.
fn widest(
    slips: &AffineSlips,
    points: &[[f64; MAX_UNKNOWNS]],
    scale: f64,
) -> Option<(f64, Option<(usize, usize)>)> {
    let mut best: Option<(f64, f64, usize, usize)> = None;
    for i in 0..points.len() {
        for j in i + 1..points.len() {
            let distance: f64 = (0..slips.n)
                .map(|k| (points[i][k] - points[j][k]).powi(2))
                .sum();
            let angle = axis_angle_deg(slips, &points[i], &points[j], scale);
            if best.is_none_or(|(best_angle, best_distance, _, _)| {
                (angle, distance) > (best_angle, best_distance)
            }) {
                best = Some((angle, distance, i, j));
            }
        }
    }
    best.map(|(angle, distance, i, j)| {
        if distance.sqrt() > SET_EXTENT_MIN * scale {
            (angle, Some((i, j)))
        } else {
            (0.0, None)
        }
    })
}

/// The θ in [lo, hi] where `f` is largest, for `f` unimodal there (golden-section search).
fn golden_section_max(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let ratio = (5.0_f64.sqrt() - 1.0) / 2.0;
    let mut x1 = hi - ratio * (hi - lo);
    let mut x2 = lo + ratio * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..40 {
        if f1 < f2 {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + ratio * (hi - lo);
            f2 = f(x2);
        } else {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - ratio * (hi - lo);
            f1 = f(x1);
        }
    }
    0.5 * (lo + hi)
}

/// An orthonormal basis of the directions along which the set may extend from `y`.
fn null_basis(
    slips: &AffineSlips,
    y: &[f64; MAX_UNKNOWNS],
    max_speed: f64,
) -> Vec<[f64; MAX_UNKNOWNS]> {
    let n = slips.n;
    let mut conditions = [[0.0; MAX_UNKNOWNS]; MAX_UNKNOWNS];
    let mut add = |row: &[f64; MAX_UNKNOWNS]| {
        for a in 0..n {
            for b in 0..n {
                conditions[a][b] += row[a] * row[b];
            }
        }
    };
    for s in slips.samples {
        let columns = slips.columns(s);
        let sigma = slips.slip(s, y);
        // Rows in units of 1 (columns are ~ max|q|).
        let row_of = |w: DVec3| {
            let mut row = [0.0; MAX_UNKNOWNS];
            for k in 0..n {
                row[k] = columns[k].dot(w) / slips.radius_mm;
            }
            row
        };
        if sigma.length() > STICKING_SLIP_REL * max_speed {
            add(&row_of(s.normal.cross(sigma.normalize())));
        } else {
            // J d = 0: both tangent components.
            let e1 = s.normal.any_orthonormal_vector();
            add(&row_of(e1));
            add(&row_of(s.normal.cross(e1)));
        }
    }
    let trace: f64 = (0..n).map(|k| conditions[k][k]).sum();
    let (values, vectors) = symmetric_eigen(&conditions, n);
    (0..n)
        .filter(|&k| values[k] <= NULL_EIGENVALUE_REL * trace)
        .map(|k| vectors[k])
        .collect()
}

/// Unit directions in the span of `null`: its basis and, for two or more, the diagonals of
/// pairs, each with both signs.
fn directions_in(null: &[[f64; MAX_UNKNOWNS]], n: usize) -> Vec<[f64; MAX_UNKNOWNS]> {
    let mut directions = Vec::new();
    for (i, a) in null.iter().enumerate() {
        directions.push(*a);
        for b in &null[i + 1..] {
            for sign in [1.0, -1.0] {
                let mut d = [0.0; MAX_UNKNOWNS];
                for k in 0..n {
                    d[k] = (a[k] + sign * b[k]) / std::f64::consts::SQRT_2;
                }
                directions.push(d);
            }
        }
    }
    let negated: Vec<_> = directions.iter().map(|d| d.map(|v| -v)).collect();
    directions.extend(negated);
    directions
}

/// The largest t ≥ 0 with P(y + t d) ≤ `level` (bisection on the convex power), or `None`
/// when it exceeds UNBOUNDED_SCALE · `scale`.
fn reach(
    slips: &AffineSlips,
    y: &[f64; MAX_UNKNOWNS],
    d: &[f64; MAX_UNKNOWNS],
    level: f64,
    scale: f64,
) -> Option<f64> {
    let at = |t: f64| {
        let mut x = *y;
        for k in 0..slips.n {
            x[k] += t * d[k];
        }
        slips.power(&x)
    };
    let mut inside = 0.0;
    let mut outside = 1e-6 * scale;
    while at(outside) <= level {
        inside = outside;
        outside *= 2.0;
        if outside > UNBOUNDED_SCALE * scale {
            return None;
        }
    }
    for _ in 0..64 {
        let middle = 0.5 * (inside + outside);
        if at(middle) <= level {
            inside = middle;
        } else {
            outside = middle;
        }
    }
    Some(inside)
}
