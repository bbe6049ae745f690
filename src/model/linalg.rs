//! Small 3×3 helpers the solvers need beyond glam.

use glam::{DMat3, DVec3};

/// The cross-product matrix \[q\]×, with \[q\]× v = q × v.
pub fn skew(q: DVec3) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(0.0, q.z, -q.y),
        DVec3::new(-q.z, 0.0, q.x),
        DVec3::new(q.y, -q.x, 0.0),
    )
}

/// P = I − n nᵀ, the projector onto the plane normal to unit `n`.
pub fn tangent_projector(n: DVec3) -> DMat3 {
    DMat3::IDENTITY - DMat3::from_cols(n * n.x, n * n.y, n * n.z)
}

/// Smallest eigenvalue of a symmetric 3×3 matrix (closed form, Smith 1961).
pub fn smallest_eigenvalue_symmetric(a: DMat3) -> f64 {
    let (a00, a11, a22) = (a.x_axis.x, a.y_axis.y, a.z_axis.z);
    let (a01, a02, a12) = (a.y_axis.x, a.z_axis.x, a.z_axis.y);
    let off = a01 * a01 + a02 * a02 + a12 * a12;
    if off == 0.0 {
        return a00.min(a11).min(a22);
    }
    let mean = (a00 + a11 + a22) / 3.0;
    let spread =
        ((a00 - mean).powi(2) + (a11 - mean).powi(2) + (a22 - mean).powi(2) + 2.0 * off) / 6.0;
    let p = spread.sqrt();
    let b = (a - DMat3::from_diagonal(DVec3::splat(mean))) * (1.0 / p);
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    mean + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos()
}

/// Largest size of the small symmetric systems the model solves: ω and three translations.
pub const MAX_UNKNOWNS: usize = 6;

/// Eigen-decomposition of the leading `n`×`n` block of a symmetric matrix by cyclic Jacobi
/// rotations: (eigenvalues, eigenvectors as rows), unsorted. Exact to working precision for
/// the n ≤ 6 systems here.
pub fn symmetric_eigen(
    a: &[[f64; MAX_UNKNOWNS]; MAX_UNKNOWNS],
    n: usize,
) -> ([f64; MAX_UNKNOWNS], [[f64; MAX_UNKNOWNS]; MAX_UNKNOWNS]) {
    let mut m = *a;
    let mut vectors = [[0.0; MAX_UNKNOWNS]; MAX_UNKNOWNS];
    for (i, row) in vectors.iter_mut().enumerate().take(n) {
        row[i] = 1.0;
    }
    for _sweep in 0..64 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| m[i][j] * m[i][j])
            .sum();
        let diagonal: f64 = (0..n).map(|i| m[i][i] * m[i][i]).sum();
        if off <= 1e-30 * diagonal.max(f64::MIN_POSITIVE) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if m[p][q] == 0.0 {
                    continue;
                }
                let theta = (m[q][q] - m[p][p]) / (2.0 * m[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let cos = 1.0 / (t * t + 1.0).sqrt();
                let sin = t * cos;
                // Columns p and q, then rows p and q: m ← Jᵀ m J.
                for row in m.iter_mut().take(n) {
                    let (mkp, mkq) = (row[p], row[q]);
                    row[p] = cos * mkp - sin * mkq;
                    row[q] = sin * mkp + cos * mkq;
                }
                let (mp, mq) = (m[p], m[q]);
                for k in 0..n {
                    m[p][k] = cos * mp[k] - sin * mq[k];
                    m[q][k] = sin * mp[k] + cos * mq[k];
                }
                let (vp, vq) = (vectors[p], vectors[q]);
                for k in 0..n {
                    vectors[p][k] = cos * vp[k] - sin * vq[k];
                    vectors[q][k] = sin * vp[k] + cos * vq[k];
                }
            }
        }
    }
    let mut values = [0.0; MAX_UNKNOWNS];
    for (i, v) in values.iter_mut().enumerate().take(n) {
        *v = m[i][i];
    }
    (values, vectors)
}

/// Solves the symmetric positive definite n×n system H x = r by Cholesky; `None` if H is
/// not positive definite.
pub fn cholesky_solve(
    h: &[[f64; MAX_UNKNOWNS]; MAX_UNKNOWNS],
    r: &[f64; MAX_UNKNOWNS],
    n: usize,
) -> Option<[f64; MAX_UNKNOWNS]> {
    let mut l = [[0.0; MAX_UNKNOWNS]; MAX_UNKNOWNS];
    for i in 0..n {
        for j in 0..=i {
            let sum = h[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                if sum <= 0.0 {
                    return None;
                }
                l[i][i] = sum.sqrt();
            } else {
                l[i][j] = sum / l[j][j];
            }
        }
    }
    let mut y = [0.0; MAX_UNKNOWNS];
    for i in 0..n {
        y[i] = (r[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
    }
    let mut x = [0.0; MAX_UNKNOWNS];
    for i in (0..n).rev() {
        x[i] = (y[i] - (i + 1..n).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skew_is_cross_product() {
        let q = DVec3::new(1.0, -2.0, 3.0);
        let v = DVec3::new(0.5, 4.0, -1.0);
        assert!((skew(q) * v - q.cross(v)).length() < 1e-12);
    }

    #[test]
    fn projector_removes_normal_component() {
        let n = DVec3::new(1.0, 2.0, 2.0) / 3.0;
        let v = DVec3::new(3.0, -1.0, 0.5);
        let p = tangent_projector(n) * v;
        assert!(p.dot(n).abs() < 1e-12);
        assert!((p - (v - v.dot(n) * n)).length() < 1e-12);
    }

    #[test]
    fn smallest_eigenvalue_of_rotated_diagonal() {
        let rotation = DMat3::from_axis_angle(DVec3::new(1.0, 1.0, 0.3).normalize(), 0.7);
        let a = rotation * DMat3::from_diagonal(DVec3::new(3.0, 0.25, 1.5)) * rotation.transpose();
        assert!((smallest_eigenvalue_symmetric(a) - 0.25).abs() < 1e-12);
        let singular =
            rotation * DMat3::from_diagonal(DVec3::new(2.0, 0.0, 1.0)) * rotation.transpose();
        assert!(smallest_eigenvalue_symmetric(singular).abs() < 1e-12);
    }

    #[test]
    fn jacobi_recovers_eigenpairs() {
        let mut a = [[0.0; MAX_UNKNOWNS]; MAX_UNKNOWNS];
        let rows = [
            [4.0, 1.0, 0.5, 0.0],
            [1.0, 3.0, 0.2, 0.1],
            [0.5, 0.2, 1.0, 0.0],
            [0.0, 0.1, 0.0, 2.0],
        ];
        for (i, row) in rows.iter().enumerate() {
            a[i][..4].copy_from_slice(row);
        }
        let (values, vectors) = symmetric_eigen(&a, 4);
        for i in 0..4 {
            for r in 0..4 {
                let av: f64 = (0..4).map(|c| a[r][c] * vectors[i][c]).sum();
                assert!((av - values[i] * vectors[i][r]).abs() < 1e-12);
            }
            let norm: f64 = vectors[i][..4].iter().map(|v| v * v).sum();
            assert!((norm - 1.0).abs() < 1e-12);
        }
    }
}
