//! An independent reference for the set of least-power motions (MODEL.md §2, "Uniqueness"),
//! and tests of the solvers' ambiguity measure against it.
//!
//! The hard frictional power P(x) = Σ c |σ(x)| is convex but not always strictly convex: two
//! point contacts with equal μN have a whole segment of minimisers. The reference below
//! knows nothing of the crate's solvers. It works on x = (ω, v / max|q|) (rad/s throughout)
//! and uses the ellipsoid method (deep cuts, the shape kept as a factor G with E = {c + G w :
//! |w| ≤ 1}, so a thin ellipsoid stays well conditioned):
//!
//! 1. p*: minimise P with subgradient cuts from a ball of radius R0 = 10 max|u| / min|q|
//!    about 0 (again from the answer, ten times wider, while it lands in the ball's outer
//!    half); every cut keeps all minimisers, so P(c) − |Gᵀg| is a certified lower bound and
//!    the run stops once best − bound ≤ 1e-11 Σ c|u|.
//! 2. The near-minimiser set L = {P ≤ p* (1 + 1e-8) + 1e-10 Σ c|u|}: maximise linear
//!    functionals over L (feasibility cut with the subgradient where P(c) exceeds the level,
//!    objective cut otherwise), along ±e_k, ±(e_i ± e_j)/√2, the line through the two
//!    farthest points, and up to three rounds that push the two most divergent axes apart.
//! 3. Reference ambiguity: the largest angle between the ω parts of those extreme points
//!    (points with |ω| below 1e-9 of max|u| / max|q| are skipped; 0 when all points lie
//!    within 1e-9 of that scale of each other).
//!
//! Motions that change no slip at all (a free spin, e.g. about the line through two opposed
//! point contacts) are quotiented out: the reference works on the orthogonal complement of
//! the common null space of the slip Jacobians, i.e. on each motion's minimum-norm
//! representative, as the solvers' regularisation does.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::f64::consts::FRAC_1_SQRT_2;

use glam::DVec3;
use ringsweep::model::equilibrium::{SolverSettings, frictional_power, solve_dissipation};
use ringsweep::model::minimiser_set::{AMBIGUOUS_DEG, Ambiguity, SetEnd};
use ringsweep::model::twist::solve_twist;
use ringsweep::model::{ContactModel, ContactSample, Layout, RingSpec, Shape};
use ringsweep::rng::SplitMix64;

mod common;
use common::ring;

/// Most unknowns: ω and three translations.
const MAX: usize = 6;
/// A point or direction in R^MAX; entries past the problem's dimension stay zero.
type Vector = [f64; MAX];

/// L = {P ≤ p* (1 + LEVEL_REL) + LEVEL_ABS Σ c|u|} (the absolute part keeps L
/// full-dimensional when p* ≈ 0).
const LEVEL_REL: f64 = 1e-8;
/// See [`LEVEL_REL`].
const LEVEL_ABS: f64 = 1e-10;
/// The minimisation stops once its certified gap is below this fraction of Σ c|u|.
const GAP_REL: f64 = 1e-11;
/// An extreme-point search stops once the ellipsoid reaches at most this fraction of R0
/// beyond the best point found.
const EXTENT_REL: f64 = 1e-9;
/// Rows (and reduced directions) shorter than this, relative, count as zero.
const NULL_REL: f64 = 1e-9;
/// Points with |ω| below this fraction of max|u| / max|q| have no axis.
const ZERO_OMEGA_REL: f64 = 1e-9;
/// Rounds that push the two most divergent axes apart.
const ANGLE_ROUNDS: usize = 3;
/// A least-power motion's power may exceed p* by this fraction of p* ...
const POWER_REL: f64 = 1e-6;
/// ... plus this fraction of Σ c|u| (for p* ≈ 0).
const POWER_ABS: f64 = 1e-9;
/// Largest |crate − reference| ambiguity (degrees).
const AMBIGUITY_TOL_DEG: f64 = 1.0;

fn dot(a: &Vector, b: &Vector) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &Vector) -> f64 {
    dot(a, a).sqrt()
}

/// y + a x.
fn axpy(a: f64, x: &Vector, y: &Vector) -> Vector {
    std::array::from_fn(|k| y[k] + a * x[k])
}

fn scale(a: f64, x: &Vector) -> Vector {
    x.map(|v| a * v)
}

/// Angle between two vectors (degrees), accurate near 0 and 180.
fn angle_deg(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b)).to_degrees()
}

/// Orthonormal basis of the span of `directions` (Gram–Schmidt).
fn orthonormal(directions: &[DVec3]) -> Vec<DVec3> {
    let mut basis: Vec<DVec3> = Vec::new();
    for d in directions {
        let v = basis.iter().fold(*d, |v, b| v - *b * v.dot(*b));
        if v.length() > 1e-6 * d.length() {
            basis.push(v.normalize());
        }
    }
    basis
}

/// Orthonormal basis of the span of `rows` (Gram–Schmidt, largest residual first); what is
/// left below NULL_REL of the longest row counts as zero.
fn row_space_basis(rows: &[Vector], dim: usize) -> Vec<Vector> {
    let longest = rows.iter().map(norm).fold(0.0, f64::max);
    let mut residuals = rows.to_vec();
    let mut basis: Vec<Vector> = Vec::new();
    while basis.len() < dim {
        let Some(pivot) = residuals
            .iter()
            .copied()
            .max_by(|a, b| norm(a).total_cmp(&norm(b)))
        else {
            break;
        };
        if norm(&pivot) <= NULL_REL * longest {
            break;
        }
        // Once more against the basis, so rounding does not accumulate.
        let v = basis.iter().fold(pivot, |v, b| axpy(-dot(&v, b), b, &v));
        let v = scale(1.0 / norm(&v), &v);
        for r in &mut residuals {
            *r = axpy(-dot(r, &v), &v, r);
        }
        basis.push(v);
    }
    basis
}

/// The ellipsoid {centre + G w : |w| ≤ 1} in the first `dim` coordinates.
struct Ellipsoid {
    centre: Vector,
    /// G, by rows.
    shape: [Vector; MAX],
    dim: usize,
}

impl Ellipsoid {
    fn ball(centre: Vector, radius: f64, dim: usize) -> Self {
        let mut shape = [[0.0; MAX]; MAX];
        for (k, row) in shape.iter_mut().enumerate().take(dim) {
            row[k] = radius;
        }
        Self { centre, shape, dim }
    }

    fn transpose_times(&self, g: &Vector) -> Vector {
        let mut h = [0.0; MAX];
        for (row, gi) in self.shape.iter().zip(g) {
            for (hj, entry) in h.iter_mut().zip(row) {
                *hj += entry * gi;
            }
        }
        h
    }

    /// max over the ellipsoid of g·(x − centre) = |Gᵀg|.
    fn width(&self, g: &Vector) -> f64 {
        norm(&self.transpose_times(g))
    }

    /// Replaces the ellipsoid by the smallest one holding its part where
    /// g·(x − centre) ≤ −depth (depth ≥ 0: a deep cut). False when that part is empty or
    /// the ellipsoid is degenerate along g.
    fn cut(&mut self, g: &Vector, depth: f64) -> bool {
        let h = self.transpose_times(g);
        let width = norm(&h);
        if !width.is_normal() {
            return false;
        }
        let alpha = (depth / width).max(0.0);
        if alpha >= 1.0 {
            return false;
        }
        let n = self.dim as f64;
        let unit = scale(1.0 / width, &h);
        let step = self.shape.map(|row| dot(&row, &unit));
        // Scale along Gĥ and across it (A' = G'G'ᵀ is the textbook deep-cut update).
        let along = n * (1.0 - alpha) / (n + 1.0);
        let across = if self.dim > 1 {
            n * ((1.0 - alpha * alpha) / (n * n - 1.0)).sqrt()
        } else {
            1.0
        };
        self.centre = axpy(-(1.0 + n * alpha) / (n + 1.0), &step, &self.centre);
        for (row, s) in self.shape.iter_mut().zip(step) {
            for (entry, u) in row.iter_mut().zip(unit) {
                *entry = across * (*entry - s * u) + along * s * u;
            }
        }
        true
    }
}

/// One sample's slip as an affine function of the reduced coordinates z:
/// σ = offset + Σ z_i columns_i.
struct Term {
    weight_n: f64,
    offset_mm_s: DVec3,
    columns: [DVec3; MAX],
}

impl Term {
    fn slip(&self, z: &Vector) -> DVec3 {
        self.columns
            .iter()
            .zip(z)
            .fold(self.offset_mm_s, |slip, (column, zi)| slip + *column * *zi)
    }
}

/// The hard power on reduced coordinates z, with the map back to (ω, v).
struct Power {
    terms: Vec<Term>,
    /// Dimension of the reduced problem (3 + free directions, less any free motion).
    dim: usize,
    /// Orthonormal basis (in y = (ω, β / max|q|)) of the motions that change some slip.
    basis: Vec<Vector>,
    /// Orthonormal free translation directions t_k: v = Σ max|q| y_{3+k} t_k.
    free: Vec<DVec3>,
    lever_mm: f64,
    /// max|u| / max|q| (rad/s).
    omega_scale: f64,
    /// Σ c|u| = P(0) ≥ p* (mW).
    power_scale: f64,
    /// R0 (rad/s).
    radius: f64,
}

/// The best point of a minimisation and its certificate.
struct Minimum {
    point: Vector,
    power: f64,
    lower_bound: f64,
    iterations: usize,
}

impl Power {
    fn new(samples: &[ContactSample], free_directions: &[DVec3]) -> Self {
        let free = orthonormal(free_directions);
        assert!(free.len() <= 3, "at most three free directions");
        let lever_mm = samples
            .iter()
            .map(|s| s.point_mm.length())
            .fold(0.0, f64::max);
        let min_lever_mm = samples
            .iter()
            .map(|s| s.point_mm.length())
            .fold(f64::INFINITY, f64::min);
        let max_speed = samples
            .iter()
            .map(|s| s.belt_velocity_mm_s.length())
            .fold(0.0, f64::max);
        // σ = P(u − v − ω × q) = P u + Σ_k ω_k P(q × e_k) − Σ_k max|q| y_{3+k} P t_k.
        let full_columns: Vec<[DVec3; MAX]> = samples
            .iter()
            .map(|s| {
                let project = |v: DVec3| v - s.normal * v.dot(s.normal);
                let mut columns = [DVec3::ZERO; MAX];
                for (column, axis) in columns.iter_mut().zip([DVec3::X, DVec3::Y, DVec3::Z]) {
                    *column = project(s.point_mm.cross(axis));
                }
                for (column, t) in columns.iter_mut().skip(3).zip(&free) {
                    *column = -lever_mm * project(*t);
                }
                columns
            })
            .collect();
        let rows: Vec<Vector> = full_columns
            .iter()
            .flat_map(|&columns| (0..3).map(move |m| columns.map(|c| c.to_array()[m])))
            .collect();
        let basis = row_space_basis(&rows, 3 + free.len());
        let terms = samples
            .iter()
            .zip(&full_columns)
            .map(|(s, full)| {
                let mut columns = [DVec3::ZERO; MAX];
                for (column, b) in columns.iter_mut().zip(&basis) {
                    *column = full.iter().zip(b).map(|(c, bk)| *c * *bk).sum();
                }
                let u = s.belt_velocity_mm_s;
                Term {
                    weight_n: s.weight_n,
                    offset_mm_s: u - s.normal * u.dot(s.normal),
                    columns,
                }
            })
            .collect::<Vec<_>>();
        let power_scale: f64 = terms
            .iter()
            .map(|t| t.weight_n * t.offset_mm_s.length())
            .sum();
        Self {
            dim: basis.len(),
            terms,
            basis,
            free,
            lever_mm,
            omega_scale: max_speed / lever_mm,
            power_scale,
            radius: 10.0 * max_speed.max(1e-12) / min_lever_mm,
        }
    }

    fn iteration_cap(&self) -> usize {
        if self.dim <= 3 { 4000 } else { 15000 }
    }

    fn value(&self, z: &Vector) -> f64 {
        self.terms
            .iter()
            .map(|t| t.weight_n * t.slip(z).length())
            .sum()
    }

    /// Σ c Jᵀσ/|σ| over the slipping samples (a sticking one contributes 0).
    fn subgradient(&self, z: &Vector) -> Vector {
        let mut g = [0.0; MAX];
        for term in &self.terms {
            let slip = term.slip(z);
            let length = slip.length();
            if length > 0.0 {
                for (gi, column) in g.iter_mut().zip(&term.columns) {
                    *gi += term.weight_n * column.dot(slip) / length;
                }
            }
        }
        g
    }

    /// y = Σ z_i basis_i.
    fn full(&self, z: &Vector) -> Vector {
        self.basis
            .iter()
            .zip(z)
            .fold([0.0; MAX], |y, (b, zi)| axpy(*zi, b, &y))
    }

    /// The reduced coordinates of the functional y ↦ direction·y.
    fn reduce(&self, direction: &Vector) -> Vector {
        let mut z = [0.0; MAX];
        for (zi, b) in z.iter_mut().zip(&self.basis) {
            *zi = dot(b, direction);
        }
        z
    }

    fn omega(&self, z: &Vector) -> DVec3 {
        let y = self.full(z);
        DVec3::new(y[0], y[1], y[2])
    }

    fn velocity(&self, z: &Vector) -> DVec3 {
        let y = self.full(z);
        self.free
            .iter()
            .zip(&y[3..])
            .map(|(t, yk)| *t * (self.lever_mm * yk))
            .sum()
    }

    /// Minimises P from the ball of `radius` about `centre`.
    fn minimise(&self, centre: &Vector, radius: f64) -> Minimum {
        let mut ellipsoid = Ellipsoid::ball(*centre, radius, self.dim);
        let mut minimum = Minimum {
            point: *centre,
            power: self.value(centre),
            lower_bound: 0.0,
            iterations: 0,
        };
        while minimum.iterations < self.iteration_cap() {
            minimum.iterations += 1;
            let centre = ellipsoid.centre;
            let power = self.value(&centre);
            if power < minimum.power {
                minimum.point = centre;
                minimum.power = power;
            }
            let g = self.subgradient(&centre);
            // Every cut keeps all minimisers, so they lie in the ellipsoid, where
            // P ≥ P(c) + g·(x − c) ≥ P(c) − |Gᵀg|.
            minimum.lower_bound = minimum.lower_bound.max(power - ellipsoid.width(&g));
            if minimum.power - minimum.lower_bound <= GAP_REL * self.power_scale
                || !ellipsoid.cut(&g, power - minimum.power)
            {
                break;
            }
        }
        minimum
    }

    /// The point of {P ≤ level} farthest along `direction` (full coordinates y), starting
    /// from a point `start` of that set, which lies within `radius` of it; None when the
    /// direction moves no slip.
    fn extreme(
        &self,
        direction: &Vector,
        start: &Vector,
        level: f64,
        radius: f64,
    ) -> Option<Vector> {
        let d = self.reduce(direction);
        let length = norm(&d);
        if length <= NULL_REL * norm(direction) {
            return None;
        }
        let d = scale(1.0 / length, &d);
        let against = scale(-1.0, &d);
        let tolerance = EXTENT_REL * self.radius;
        let mut ellipsoid = Ellipsoid::ball(*start, radius, self.dim);
        let mut best = *start;
        let mut best_along = dot(&d, start);
        for _ in 0..self.iteration_cap() {
            let centre = ellipsoid.centre;
            let along = dot(&d, &centre);
            if along + ellipsoid.width(&d) - best_along <= tolerance {
                break;
            }
            let power = self.value(&centre);
            let kept = if power > level {
                ellipsoid.cut(&self.subgradient(&centre), power - level)
            } else {
                if along > best_along {
                    best = centre;
                    best_along = along;
                }
                ellipsoid.cut(&against, best_along - along)
            };
            if !kept {
                break;
            }
        }
        Some(best)
    }

    /// The largest angle (degrees) between the ω parts of two points, and which two.
    fn widest(&self, points: &[Vector]) -> (f64, Option<(usize, usize)>) {
        let omegas: Vec<DVec3> = points.iter().map(|z| self.omega(z)).collect();
        let floor = ZERO_OMEGA_REL * self.omega_scale;
        let mut spread = 0.0_f64;
        let mut widest = (0.0, None);
        for (i, a) in omegas.iter().enumerate() {
            for (j, b) in omegas.iter().enumerate().skip(i + 1) {
                spread = spread.max((*a - *b).length());
                if a.length() >= floor && b.length() >= floor {
                    let angle = angle_deg(*a, *b);
                    if angle > widest.0 {
                        widest = (angle, Some((i, j)));
                    }
                }
            }
        }
        if spread <= ZERO_OMEGA_REL * self.omega_scale {
            (0.0, None)
        } else {
            widest
        }
    }

    /// The two points farthest apart (in y), if any two differ.
    fn farthest_pair(&self, points: &[Vector]) -> Option<(Vector, Vector)> {
        let full: Vec<Vector> = points.iter().map(|z| self.full(z)).collect();
        let mut farthest = (0.0, None);
        for (i, a) in full.iter().enumerate() {
            for b in full.iter().skip(i + 1) {
                let distance = norm(&axpy(-1.0, b, a));
                if distance > farthest.0 {
                    farthest = (distance, Some((*a, *b)));
                }
            }
        }
        farthest.1
    }
}

/// What the reference finds for one contact set.
struct Reference {
    /// Least hard power found (mW): an upper bound of the minimum.
    p_star: f64,
    /// Certified lower bound of the minimum (mW).
    lower_bound: f64,
    /// How far a least-power motion's power may be from p*: POWER_REL p* + POWER_ABS Σ c|u|.
    tolerance: f64,
    /// Iterations of the minimisation.
    iterations: usize,
    /// Extreme points of the near-minimiser set, (ω, v).
    extremes: Vec<(DVec3, DVec3)>,
    /// Largest angle between the axes of two of them (degrees).
    ambiguity_deg: f64,
}

/// The reference for `samples` (rotation mode when `free_directions` is empty).
fn near_minimisers(samples: &[ContactSample], free_directions: &[DVec3]) -> Reference {
    let power = Power::new(samples, free_directions);
    // A minimiser in the outer half of the ball may stand for one outside it (a nearly
    // singular slip Jacobian puts sticking solutions far out): search again from there in a
    // ball ten times as wide.
    let mut centre = [0.0; MAX];
    let mut radius = power.radius;
    let mut minimum = power.minimise(&centre, radius);
    for _ in 0..3 {
        if norm(&axpy(-1.0, &centre, &minimum.point)) < 0.5 * radius {
            break;
        }
        centre = minimum.point;
        radius *= 10.0;
        minimum = power.minimise(&centre, radius);
    }
    let tolerance = POWER_REL * minimum.power + POWER_ABS * power.power_scale;
    assert!(
        minimum.power - minimum.lower_bound <= 0.1 * tolerance,
        "reference minimisation did not converge: p* {} > bound {} after {} iterations",
        minimum.power,
        minimum.lower_bound,
        minimum.iterations
    );
    assert!(
        norm(&axpy(-1.0, &centre, &minimum.point)) < 0.5 * radius,
        "reference minimiser {:?} is near the edge of its ball (radius {radius})",
        power.full(&minimum.point)
    );
    // The near-minimisers lie in that ball, so within 2 radius of the minimiser.
    let reach = 2.0 * radius;
    let level = minimum.power * (1.0 + LEVEL_REL) + LEVEL_ABS * power.power_scale;
    let start = minimum.point;
    let full_dim = 3 + power.free.len();
    let unit = |k: usize| -> Vector {
        let mut e = [0.0; MAX];
        e[k] = 1.0;
        e
    };
    let mut directions: Vec<Vector> = Vec::new();
    for i in 0..full_dim {
        directions.push(unit(i));
        for j in i + 1..full_dim {
            directions.push(scale(FRAC_1_SQRT_2, &axpy(1.0, &unit(j), &unit(i))));
            directions.push(scale(FRAC_1_SQRT_2, &axpy(-1.0, &unit(j), &unit(i))));
        }
    }
    let mut points = vec![start];
    for d in &directions {
        for sign in [1.0, -1.0] {
            points.extend(power.extreme(&scale(sign, d), &start, level, reach));
        }
    }
    // One round along the line through the two points farthest apart.
    if let Some((a, b)) = power.farthest_pair(&points) {
        let d = axpy(-1.0, &b, &a);
        for sign in [1.0, -1.0] {
            points.extend(power.extreme(&scale(sign, &d), &start, level, reach));
        }
    }
    // Rounds that move each of the two most divergent axes away from the other.
    let mut widest = power.widest(&points);
    for _ in 0..ANGLE_ROUNDS {
        let Some((i, j)) = widest.1 else {
            break;
        };
        let a = power.omega(&points[i]).normalize();
        let b = power.omega(&points[j]).normalize();
        for away in [a * a.dot(b) - b, b * a.dot(b) - a] {
            if away.length() > 1e-12 {
                let away = away.normalize();
                let lifted: Vector = [away.x, away.y, away.z, 0.0, 0.0, 0.0];
                points.extend(power.extreme(&lifted, &start, level, reach));
            }
        }
        let next = power.widest(&points);
        let grown = next.0 - widest.0;
        widest = next;
        if grown <= 1e-3 {
            break;
        }
    }
    Reference {
        p_star: minimum.power,
        lower_bound: minimum.lower_bound,
        tolerance,
        iterations: minimum.iterations,
        extremes: points
            .iter()
            .map(|z| (power.omega(z), power.velocity(z)))
            .collect(),
        ambiguity_deg: widest.0,
    }
}

/// Hard power Σ c |P(u − v − ω × q)| of a twist (mW).
fn twist_power(samples: &[ContactSample], omega_rad_s: DVec3, velocity_mm_s: DVec3) -> f64 {
    samples
        .iter()
        .map(|s| {
            let relative = s.belt_velocity_mm_s - velocity_mm_s - omega_rad_s.cross(s.point_mm);
            s.weight_n * (relative - s.normal * relative.dot(s.normal)).length()
        })
        .sum()
}

fn report(what: &str, ambiguity: &Ambiguity, reference: &Reference, power_at_answer: f64) {
    eprintln!(
        "{what}: ambiguity {:.3}° (reference {:.3}°), unbounded {}, {} ends; p* {:.9} mW \
         (bound {:.9}, {} iterations), P(answer)/p* − 1 = {:.1e}",
        ambiguity.ambiguity_deg,
        reference.ambiguity_deg,
        ambiguity.unbounded,
        ambiguity.ends.len(),
        reference.p_star,
        reference.lower_bound,
        reference.iterations,
        power_at_answer / reference.p_star.max(1e-300) - 1.0,
    );
}

/// Σ c ε: how much the hard power at the minimiser of the ε-smoothed power may exceed p*
/// (P ≤ P_ε ≤ P + Σ c ε). The reported answer is that minimiser when the motion is unique;
/// with a sticking contact it is ~1e-5 p* above p*, more than POWER_REL.
fn smoothing_allowance(samples: &[ContactSample], smoothing_mm_s: f64) -> f64 {
    samples.iter().map(|s| s.weight_n).sum::<f64>() * smoothing_mm_s
}

/// What every mode shares: the solver's answer is a least-power motion up to its smoothing
/// (`answer_allowance`, see [`smoothing_allowance`]) and each end one within the
/// reference's tolerance of p* (and not below its certified bound); ends come as a pair;
/// an unbounded set reads 180° with no ends; otherwise the ambiguity is within
/// AMBIGUITY_TOL_DEG of the reference, and an ambiguous set names its two ends.
fn check_ambiguity(
    what: &str,
    ambiguity: &Ambiguity,
    reference: &Reference,
    power_at_answer: f64,
    answer_allowance: f64,
    power_of: impl Fn(&SetEnd) -> f64,
) {
    let tolerance = reference.tolerance;
    assert!(
        power_at_answer <= reference.p_star + tolerance + answer_allowance,
        "{what}: P(answer) {power_at_answer} > p* {} + {tolerance} + smoothing {answer_allowance}",
        reference.p_star
    );
    assert!(
        ambiguity.ends.is_empty() || ambiguity.ends.len() == 2,
        "{what}: {} ends",
        ambiguity.ends.len()
    );
    for end in &ambiguity.ends {
        let power = power_of(end);
        assert!(
            power <= reference.p_star + tolerance && power >= reference.lower_bound - tolerance,
            "{what}: end {} (v {}) has power {power}, p* {} (bound {}, tolerance {tolerance})",
            end.omega_rad_s,
            end.velocity_mm_s,
            reference.p_star,
            reference.lower_bound
        );
    }
    if ambiguity.unbounded {
        assert!(
            (ambiguity.ambiguity_deg - 180.0).abs() < 1e-9 && ambiguity.ends.is_empty(),
            "{what}: unbounded but ambiguity {}° with {} ends",
            ambiguity.ambiguity_deg,
            ambiguity.ends.len()
        );
    } else {
        assert!(
            (ambiguity.ambiguity_deg - reference.ambiguity_deg).abs() <= AMBIGUITY_TOL_DEG,
            "{what}: ambiguity {}° but the reference finds {}°",
            ambiguity.ambiguity_deg,
            reference.ambiguity_deg
        );
        if ambiguity.ambiguity_deg > AMBIGUOUS_DEG {
            assert_eq!(ambiguity.ends.len(), 2, "{what}: ambiguous without ends");
        }
    }
}

fn sphere(radius_mm: f64) -> Shape {
    Shape::Sphere { radius_mm }
}

/// MODEL.md §2's example, the bundled `two-rings-sphere`: rings toward (±1, 0, 0.2) on a
/// 30 mm sphere (11° above the equator, so not a pinch), finger axis z, tilt 30°.
fn opposed_pair(contact: ContactModel) -> Layout {
    let rings = vec![
        ring(DVec3::new(1.0, 0.0, 0.2), DVec3::Z, 30.0),
        ring(DVec3::new(-1.0, 0.0, 0.2), DVec3::Z, 30.0),
    ];
    Layout::new(sphere(30.0), rings, contact).unwrap()
}

/// Three rings at 120° about z, slightly above the equator, finger axis z, tilt 30°.
fn three_at_120(contact: ContactModel) -> Layout {
    let rings = [0.0_f64, 120.0, 240.0]
        .into_iter()
        .map(|deg| {
            let t = deg.to_radians();
            ring(DVec3::new(t.cos(), t.sin(), 0.2), DVec3::Z, 30.0)
        })
        .collect();
    Layout::new(sphere(30.0), rings, contact).unwrap()
}

/// Two rings neither opposed nor symmetric, finger axis z, tilt 30°.
fn skewed_pair(contact: ContactModel) -> Layout {
    let rings = vec![
        ring(DVec3::new(1.0, 0.3, 0.2), DVec3::Z, 30.0),
        ring(DVec3::new(-0.6, 0.7, -0.3), DVec3::Z, 30.0),
    ];
    Layout::new(sphere(30.0), rings, contact).unwrap()
}

/// `count` rings at random directions on a random sphere (20–40 mm), finger axes near z,
/// random tilts; all forces 1 N or random in 0.5–1.5 N. No two contacts lie (nearly) on
/// one line through the centre, which would leave a spin free.
fn random_sphere_layout(
    rng: &mut SplitMix64,
    count: usize,
    contact: ContactModel,
    equal_forces: bool,
) -> Layout {
    let shape = sphere(rng.range(20.0, 40.0));
    loop {
        let directions: Vec<DVec3> = (0..count).map(|_| rng.unit_vector()).collect();
        let collinear = directions
            .iter()
            .enumerate()
            .any(|(i, a)| directions[i + 1..].iter().any(|b| a.dot(*b).abs() > 0.95));
        let rings: Vec<RingSpec> = directions
            .iter()
            .map(|&direction| {
                let finger_axis = (DVec3::Z + 0.4 * rng.unit_vector()).normalize();
                RingSpec {
                    tilt_deg: rng.range(0.0, 90.0),
                    normal_force_n: if equal_forces {
                        1.0
                    } else {
                        rng.range(0.5, 1.5)
                    },
                    ..ring(direction, finger_axis, 0.0)
                }
            })
            .collect();
        let grazing = rings
            .iter()
            .any(|r| r.finger_axis.dot(r.direction).abs() > 0.9);
        if collinear || grazing {
            continue;
        }
        if let Ok(layout) = Layout::new(shape.clone(), rings, contact) {
            return layout;
        }
    }
}

/// Rotation mode on 40 random layouts (2–4 rings, point and 5-sample patch contacts,
/// equal and unequal forces, random speeds in ±10 mm/s; every fourth an equal-force
/// two-ring point layout, the kind with a segment of minimisers): every end has power
/// within 1e-6 p* (+1e-9 Σc|u|) of the reference's p*, the answer within that plus its
/// smoothing allowance Σ c ε, and the ambiguity is within 1° of the reference's. At least
/// three cases must be ambiguous (reference > 1°), so the comparison is not only of zeros.
#[test]
fn ends_are_minimisers_and_ambiguity_matches_reference() {
    let settings = SolverSettings::default();
    let mut rng = SplitMix64::new(20_260_501);
    let mut ambiguous = 0;
    for case in 0..40 {
        let pinch = case % 4 == 0;
        let count = if pinch { 2 } else { 2 + rng.below(3) };
        let contact = if pinch || rng.below(2) == 0 {
            ContactModel::Point
        } else {
            ContactModel::Patch { samples: 5 }
        };
        let equal_forces = pinch || rng.below(2) == 0;
        let layout = random_sphere_layout(&mut rng, count, contact, equal_forces);
        let speeds: Vec<f64> = (0..count).map(|_| rng.range(-10.0, 10.0)).collect();
        let samples = layout.samples(&speeds);
        let eq = solve_dissipation(&samples, &settings);
        let reference = near_minimisers(&samples, &[]);
        let what = format!(
            "case {case}: {count} rings, {contact:?}, {} forces, speeds {speeds:.2?}",
            if equal_forces { "equal" } else { "unequal" }
        );
        let power = frictional_power(&samples, eq.omega_rad_s);
        report(&what, &eq.ambiguity, &reference, power);
        check_ambiguity(
            &what,
            &eq.ambiguity,
            &reference,
            power,
            smoothing_allowance(&samples, eq.smoothing_mm_s),
            |end| frictional_power(&samples, end.omega_rad_s),
        );
        if reference.ambiguity_deg > 1.0 {
            ambiguous += 1;
        }
    }
    assert!(
        ambiguous >= 3,
        "only {ambiguous} of 40 cases have a set of minimisers wider than 1°"
    );
}

/// MODEL.md §2's example, rings at ±x at speeds (10, 10): in the (ω_y, ω_z) plane (spin
/// about x is free and quotiented out) P = μN (|(A, 5 + B)| + |(A, 5 − B)|) with
/// A = 10 cos 30° + 30 ω_z, B = 30 ω_y, least (8 mW) on A = 0, |B| ≤ 5: axes 30° either side
/// of −z, 60° apart. Checks: the reference finds p* = 8 (1e-8 relative), extremes on that
/// segment (ω_z within 1e-3 rad/s, |ω_y| ≤ 1/6 + 1e-6) and 60 ± 0.5°; the crate reports a
/// bounded set, ambiguity within 2° of 59 and 1° of the reference, two ends of power
/// within 1e-6 of p* and spanning the reported angle (0.5°), zero velocity, and ω their
/// midpoint (1e-6 relative).
///
/// Patches do not help this layout: the segment runs along ω_y, ⟂ both normals, so at a
/// sample p + t l̂ the extra slip t P(l̂ × ω) stays zero on the whole segment (l̂ × ω is
/// along the normal) and the 5-sample 18 mm patch has the same 60° set (reference and crate
/// within 1°, reference 60 ± 0.5°). Patches do make a generic pinch unique: a skewed pair
/// with point contacts at (10, 10) is ambiguous (reference > 1°), with patches below
/// AMBIGUOUS_DEG (0.5°), as are three point rings at 120° at random speeds, for the crate
/// and the reference.
#[test]
fn opposed_two_rings_at_10_10_span_about_59_degrees() {
    let settings = SolverSettings::default();
    let samples = opposed_pair(ContactModel::Point).samples(&[10.0, 10.0]);
    let eq = solve_dissipation(&samples, &settings);
    let reference = near_minimisers(&samples, &[]);
    let ambiguity = &eq.ambiguity;
    let power = frictional_power(&samples, eq.omega_rad_s);
    report("opposed pair, point", ambiguity, &reference, power);

    // Mirror symmetry (rings swap under x → −x at equal speeds): the set lies in ω_x = 0.
    for (omega, _) in &reference.extremes {
        assert!(
            omega.x.abs() <= 1e-3,
            "reference extreme {omega} leaves the plane ω_x = 0"
        );
    }
    assert!(
        !ambiguity.unbounded,
        "the contacts are not antipodal: no free spin"
    );
    assert!(
        (ambiguity.ambiguity_deg - 59.0).abs() <= 2.0,
        "ambiguity {}°",
        ambiguity.ambiguity_deg
    );
    check_ambiguity(
        "opposed pair, point",
        ambiguity,
        &reference,
        power,
        smoothing_allowance(&samples, eq.smoothing_mm_s),
        |end| frictional_power(&samples, end.omega_rad_s),
    );
    assert_eq!(ambiguity.ends.len(), 2);
    let (a, b) = (&ambiguity.ends[0], &ambiguity.ends[1]);
    for end in [a, b] {
        assert!(
            end.velocity_mm_s.length() <= 1e-12,
            "rotation mode end with velocity {}",
            end.velocity_mm_s
        );
    }
    let spanned = angle_deg(a.omega_rad_s, b.omega_rad_s);
    assert!(
        (spanned - ambiguity.ambiguity_deg).abs() <= 0.5,
        "ends {} and {} span {spanned}°, ambiguity {}°",
        a.omega_rad_s,
        b.omega_rad_s,
        ambiguity.ambiguity_deg
    );
    let midpoint = 0.5 * (a.omega_rad_s + b.omega_rad_s);
    assert!(
        (eq.omega_rad_s - midpoint).length() <= 1e-6 * midpoint.length(),
        "ω {} is not the midpoint {midpoint} of the ends",
        eq.omega_rad_s
    );

    // Belt patches make it unique (MODEL.md §2).
    let samples = opposed_pair(ContactModel::Patch { samples: 5 }).samples(&[10.0, 10.0]);
    let eq = solve_dissipation(&samples, &settings);
    let reference = near_minimisers(&samples, &[]);
    let power = frictional_power(&samples, eq.omega_rad_s);
    report("opposed pair, patch", &eq.ambiguity, &reference, power);
    check_ambiguity(
        "opposed pair, patch",
        &eq.ambiguity,
        &reference,
        power,
        smoothing_allowance(&samples, eq.smoothing_mm_s),
        |end| frictional_power(&samples, end.omega_rad_s),
    );
    assert!(
        eq.ambiguity.ambiguity_deg < AMBIGUOUS_DEG && reference.ambiguity_deg < AMBIGUOUS_DEG,
        "with patches: ambiguity {}°, reference {}°",
        eq.ambiguity.ambiguity_deg,
        reference.ambiguity_deg
    );

    // A generic pinch: ambiguous with point contacts, unique with patches.
    for contact in [ContactModel::Point, ContactModel::Patch { samples: 5 }] {
        let samples = skewed_pair(contact).samples(&[10.0, 10.0]);
        let eq = solve_dissipation(&samples, &settings);
        let reference = near_minimisers(&samples, &[]);
        let power = frictional_power(&samples, eq.omega_rad_s);
        let what = format!("skewed pair, {contact:?}");
        report(&what, &eq.ambiguity, &reference, power);
        check_ambiguity(
            &what,
            &eq.ambiguity,
            &reference,
            power,
            smoothing_allowance(&samples, eq.smoothing_mm_s),
            |end| frictional_power(&samples, end.omega_rad_s),
        );
        if contact == ContactModel::Point {
            assert!(
                reference.ambiguity_deg > 1.0,
                "{what}: reference {}°",
                reference.ambiguity_deg
            );
        } else {
            assert!(
                eq.ambiguity.ambiguity_deg < AMBIGUOUS_DEG
                    && reference.ambiguity_deg < AMBIGUOUS_DEG,
                "{what}: ambiguity {}°, reference {}°",
                eq.ambiguity.ambiguity_deg,
                reference.ambiguity_deg
            );
        }
    }

    // Three point rings in general position are unique too.
    let layout = three_at_120(ContactModel::Point);
    let mut rng = SplitMix64::new(120);
    for _ in 0..4 {
        let speeds: Vec<f64> = (0..3).map(|_| rng.range(-10.0, 10.0)).collect();
        let samples = layout.samples(&speeds);
        let eq = solve_dissipation(&samples, &settings);
        let reference = near_minimisers(&samples, &[]);
        let power = frictional_power(&samples, eq.omega_rad_s);
        let what = format!("three rings at 120°, speeds {speeds:.2?}");
        report(&what, &eq.ambiguity, &reference, power);
        check_ambiguity(
            &what,
            &eq.ambiguity,
            &reference,
            power,
            smoothing_allowance(&samples, eq.smoothing_mm_s),
            |end| frictional_power(&samples, end.omega_rad_s),
        );
        assert!(
            eq.ambiguity.ambiguity_deg < AMBIGUOUS_DEG && reference.ambiguity_deg < AMBIGUOUS_DEG,
            "{what}: ambiguity {}°, reference {}°",
            eq.ambiguity.ambiguity_deg,
            reference.ambiguity_deg
        );
    }
}

/// Twist mode on a few layouts (three rings at 120° free along z, with patches, and free
/// along x and y; the opposed pair free along z, which at unequal speeds has a segment of
/// minimisers with ω_z between −s_1 cos 30°/30 and −s_2 cos 30°/30; a skewed pair free along
/// z, nearly singular, where both contacts stick at p* ≈ 0). Three equal rings at 120° free
/// along x and y have a 2-D (triangular) set of minimisers: tilting ω in the xy-plane moves
/// every contact sideways alike, which v cancels, and the vertical slips left over sum to
/// zero since Σ q_j has no horizontal part. Two random speed vectors each: the ends have
/// power within 1e-6 p* (+1e-9 Σc|u|) of the reference's p* (the answer within that plus
/// Σ c ε), ends move only along the free directions (1e-9 relative), and the ambiguity is
/// within 1° of the reference's; at least one case is ambiguous (reference > 1°).
#[test]
fn twist_ambiguity_matches_reference() {
    let settings = SolverSettings::default();
    let cases = [
        (
            "three rings, free z",
            three_at_120(ContactModel::Point),
            vec![DVec3::Z],
        ),
        (
            "three patch rings, free z",
            three_at_120(ContactModel::Patch { samples: 5 }),
            vec![DVec3::Z],
        ),
        (
            "three rings, free x and y",
            three_at_120(ContactModel::Point),
            vec![DVec3::X, DVec3::Y],
        ),
        (
            "opposed pair, free z",
            opposed_pair(ContactModel::Point),
            vec![DVec3::Z],
        ),
        (
            "skewed pair, free z",
            skewed_pair(ContactModel::Point),
            vec![DVec3::Z],
        ),
    ];
    let mut rng = SplitMix64::new(7_157);
    let mut ambiguous = 0;
    for (name, layout, free) in &cases {
        let free_basis = orthonormal(free);
        for _ in 0..2 {
            let speeds: Vec<f64> = (0..layout.rings.len())
                .map(|_| rng.range(-10.0, 10.0))
                .collect();
            let samples = layout.samples(&speeds);
            let eq = solve_twist(&samples, free, &settings);
            let reference = near_minimisers(&samples, free);
            let what = format!("{name}, speeds {speeds:.2?}");
            let power = twist_power(&samples, eq.omega_rad_s, eq.velocity_mm_s);
            report(&what, &eq.ambiguity, &reference, power);
            check_ambiguity(
                &what,
                &eq.ambiguity,
                &reference,
                power,
                smoothing_allowance(&samples, eq.smoothing_mm_s),
                |end| twist_power(&samples, end.omega_rad_s, end.velocity_mm_s),
            );
            for end in &eq.ambiguity.ends {
                let v = end.velocity_mm_s;
                let outside = free_basis.iter().fold(v, |v, t| v - *t * v.dot(*t));
                assert!(
                    outside.length() <= 1e-9 * v.length().max(10.0),
                    "{what}: end velocity {v} leaves the free directions"
                );
            }
            if reference.ambiguity_deg > 1.0 {
                ambiguous += 1;
            }
        }
    }
    assert!(
        ambiguous >= 1,
        "no twist case has a set of minimisers wider than 1°"
    );
}

/// `solve`'s `power_mw` (friction energy issue): the frictional power P = Σ μN/M |σ| at the
/// reported motion equals the reference's least power p* within 0.5 % (it is a minimiser),
/// and the rings' shares add up to it, on random presets with 2–4 rings, point and patch
/// contacts.
#[test]
fn solve_reports_the_least_frictional_power() {
    let dir = std::env::temp_dir().join(format!("ringsweep-power-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = SplitMix64::new(816);
    for case in 0..12 {
        let rings = 2 + case % 3;
        let contact = if case % 2 == 0 { "point" } else { "patch" };
        let mut text = format!(
            "[object]\nshape = \"sphere\"\nradius_mm = {:.2}\n\n[model]\ncontact = \"{contact}\"\n\n",
            rng.range(20.0, 40.0)
        );
        for i in 0..rings {
            let azimuth = (i as f64 * 360.0 / rings as f64 + rng.range(-30.0, 30.0)).to_radians();
            text.push_str(&format!(
                "[[rings]]\ndirection = [{:.4}, {:.4}, {:.3}]\nfinger_axis = [0.1, 0.2, 1.0]\ntilt_deg = {:.1}\nnormal_force_n = {:.3}\n\n",
                azimuth.cos(),
                azimuth.sin(),
                rng.range(-0.3, 0.3),
                rng.range(10.0, 80.0),
                rng.range(0.5, 1.5)
            ));
        }
        let path = dir.join(format!("power-{case}.toml"));
        std::fs::write(&path, &text).unwrap();
        let speeds: Vec<f64> = (0..rings).map(|_| rng.range(-10.0, 10.0)).collect();
        let speeds_text: Vec<String> = speeds.iter().map(|s| format!("{s:.4}")).collect();
        let output = std::process::Command::new(env!("CARGO_BIN_EXE_ringsweep"))
            .args([
                "solve",
                path.to_str().unwrap(),
                "--speeds",
                &speeds_text.join(","),
                "--json",
            ])
            .output()
            .unwrap();
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
        let power = json["power_mw"].as_f64().unwrap();
        let shares: f64 = json["rings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["power_mw"].as_f64().unwrap())
            .sum();
        let preset = ringsweep::preset::Preset::resolve(path.to_str().unwrap()).unwrap();
        let parsed: Vec<f64> = speeds_text.iter().map(|s| s.parse().unwrap()).collect();
        let reference = near_minimisers(&preset.layout.samples(&parsed), &[]);
        eprintln!(
            "case {case}: {rings} rings, {contact}: power_mw {power:.6}, reference p* {:.6}",
            reference.p_star
        );
        assert!(
            (power - reference.p_star).abs() <= 0.005 * reference.p_star + 1e-9,
            "case {case}: power_mw {power}, reference {}",
            reference.p_star
        );
        assert!((shares - power).abs() <= 1e-9 * power.max(1.0));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
