//! HEALPix, nested ordering (Górski et al. 2005): an equal-area grid on the sphere of
//! rotation axes. `vec_to_pixel_nest` is mirrored exactly by `healpix_pixel` in
//! `shaders/common.wgsl` (f32, same branches), so CPU and GPU bin alike.

use glam::{DVec3, Vec3};

/// Largest supported nside (pixel indices stay below 2^32 with room to spare).
pub const MAX_NSIDE: u32 = 1024;

/// Number of pixels, 12 nside².
pub fn pixel_count(nside: u32) -> u32 {
    12 * nside * nside
}

/// Whether `nside` is a power of two in 1..=MAX_NSIDE.
pub fn is_valid_nside(nside: u32) -> bool {
    nside.is_power_of_two() && nside <= MAX_NSIDE
}

/// The pixel at `to_nside` that contains nested pixel `pixel` at `from_nside` (both powers
/// of two, `to_nside <= from_nside`): its ancestor, a shift. For any direction v,
/// `ancestor(vec_to_pixel_nest(m, v), m, n) == vec_to_pixel_nest(n, v)` exactly, not only
/// up to rounding: every product with nside in [`vec_to_pixel_nest`] scales a value that
/// does not depend on nside by a power of two, which f32 does exactly.
pub fn ancestor(pixel: u32, from_nside: u32, to_nside: u32) -> u32 {
    pixel >> (2 * (from_nside.trailing_zeros() - to_nside.trailing_zeros()))
}

/// Mean pixel spacing in degrees, sqrt(4π / N) in degrees.
pub fn pixel_spacing_deg(nside: u32) -> f64 {
    (4.0 * std::f64::consts::PI / f64::from(pixel_count(nside)))
        .sqrt()
        .to_degrees()
}

/// Interleaves the bits of x (even positions) and y (odd positions).
fn xy_to_morton(x: u32, y: u32) -> u32 {
    fn spread(mut v: u32) -> u32 {
        v &= 0x0000_ffff;
        v = (v | (v << 8)) & 0x00ff_00ff;
        v = (v | (v << 4)) & 0x0f0f_0f0f;
        v = (v | (v << 2)) & 0x3333_3333;
        v = (v | (v << 1)) & 0x5555_5555;
        v
    }
    spread(x) | (spread(y) << 1)
}

fn morton_to_xy(m: u32) -> (u32, u32) {
    fn compact(mut v: u32) -> u32 {
        v &= 0x5555_5555;
        v = (v | (v >> 1)) & 0x3333_3333;
        v = (v | (v >> 2)) & 0x0f0f_0f0f;
        v = (v | (v >> 4)) & 0x00ff_00ff;
        v = (v | (v >> 8)) & 0x0000_ffff;
        v
    }
    (compact(m), compact(m >> 1))
}

/// The nested pixel containing the direction `v` (need not be unit length, must be
/// non-zero). f32 throughout, exactly as the shader computes it.
pub fn vec_to_pixel_nest(nside: u32, v: Vec3) -> u32 {
    let v = v.normalize();
    let z = v.z.clamp(-1.0, 1.0);
    let za = z.abs();
    let phi = v.y.atan2(v.x);
    let nside_f = nside as f32;
    // tt in [0, 4): longitude in units of 90°.
    let mut tt = phi * std::f32::consts::FRAC_2_PI;
    if tt < 0.0 {
        tt += 4.0;
    }
    if tt >= 4.0 {
        tt -= 4.0;
    }
    let last = nside - 1;
    let (face, ix, iy) = if za <= 2.0 / 3.0 {
        let temp1 = nside_f * (0.5 + tt);
        let temp2 = nside_f * (z * 0.75);
        let jp = (temp1 - temp2).max(0.0) as u32;
        let jm = (temp1 + temp2).max(0.0) as u32;
        let ifp = jp / nside;
        let ifm = jm / nside;
        let face = if ifp == ifm {
            (ifp % 4) | 4
        } else if ifp < ifm {
            ifp % 4
        } else {
            (ifm % 4) + 8
        };
        (face, jm & last, nside - (jp & last) - 1)
    } else {
        let ntt = (tt as u32).min(3);
        let tp = tt - ntt as f32;
        let tmp = nside_f * (3.0 * (1.0 - za)).max(0.0).sqrt();
        let jp = ((tp * tmp) as u32).min(last);
        let jm = (((1.0 - tp) * tmp) as u32).min(last);
        if z >= 0.0 {
            (ntt, nside - jm - 1, nside - jp - 1)
        } else {
            (ntt + 8, jp, jm)
        }
    };
    face * nside * nside + xy_to_morton(ix, iy)
}

const JRLL: [i64; 12] = [2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4];
const JPLL: [i64; 12] = [1, 3, 5, 7, 0, 2, 4, 6, 1, 3, 5, 7];

/// Unit vector at the centre of nested pixel `pixel`.
pub fn pixel_to_vec_nest(nside: u32, pixel: u32) -> DVec3 {
    let npface = nside * nside;
    let face = (pixel / npface) as usize;
    let (ix, iy) = morton_to_xy(pixel % npface);
    let n = i64::from(nside);
    let (ix, iy) = (i64::from(ix), i64::from(iy));
    let jr = JRLL[face] * n - ix - iy - 1;
    let nf = n as f64;
    let (nr, z, kshift) = if jr < n {
        let nr = jr;
        (nr, 1.0 - (nr * nr) as f64 / (3.0 * nf * nf), 0)
    } else if jr > 3 * n {
        let nr = 4 * n - jr;
        (nr, (nr * nr) as f64 / (3.0 * nf * nf) - 1.0, 0)
    } else {
        (n, (2 * n - jr) as f64 * 2.0 / (3.0 * nf), (jr - n) & 1)
    };
    let mut jp = (JPLL[face] * nr + ix - iy + 1 + kshift) / 2;
    if jp > 4 * n {
        jp -= 4 * n;
    }
    if jp < 1 {
        jp += 4 * n;
    }
    let phi = (jp as f64 - (kshift + 1) as f64 * 0.5) * (std::f64::consts::FRAC_PI_2 / nr as f64);
    let sin_theta = (1.0 - z * z).max(0.0).sqrt();
    DVec3::new(sin_theta * phi.cos(), sin_theta * phi.sin(), z)
}

/// Centres of all pixels, in pixel order.
pub fn pixel_centres(nside: u32) -> Vec<DVec3> {
    (0..pixel_count(nside))
        .map(|p| pixel_to_vec_nest(nside, p))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    #[test]
    fn centres_bin_back_to_their_pixel() {
        for nside in [1, 2, 4, 8, 16, 32, 64] {
            for pixel in 0..pixel_count(nside) {
                let centre = pixel_to_vec_nest(nside, pixel);
                assert!((centre.length() - 1.0).abs() < 1e-12);
                assert_eq!(
                    vec_to_pixel_nest(nside, centre.as_vec3()),
                    pixel,
                    "nside {nside}"
                );
            }
        }
    }

    #[test]
    fn pixels_are_equal_area() {
        // Uniform random directions fill every pixel about equally.
        let nside = 4;
        let mut counts = vec![0u32; pixel_count(nside) as usize];
        let mut rng = SplitMix64::new(3);
        let samples = 192_000;
        for _ in 0..samples {
            counts[vec_to_pixel_nest(nside, rng.unit_vector().as_vec3()) as usize] += 1;
        }
        let expected = samples as f64 / counts.len() as f64;
        for (pixel, &count) in counts.iter().enumerate() {
            assert!(
                (f64::from(count) - expected).abs() < 5.0 * expected.sqrt(),
                "pixel {pixel}: {count} vs {expected}"
            );
        }
    }

    #[test]
    fn nearby_directions_share_a_pixel_or_a_neighbour() {
        // A point is never farther from its pixel centre than the largest pixel radius.
        let nside = 16;
        let limit = pixel_spacing_deg(nside).to_radians() * 1.5;
        let mut rng = SplitMix64::new(4);
        for _ in 0..20_000 {
            let v = rng.unit_vector();
            let centre = pixel_to_vec_nest(nside, vec_to_pixel_nest(nside, v.as_vec3()));
            assert!(v.angle_between(centre) < limit, "{v}");
        }
    }

    #[test]
    fn a_pixel_at_a_finer_nside_names_the_coarser_pixel_exactly() {
        // Random directions and directions on (f32 roundings of) the pixel boundaries at
        // nside 1024, where a coarser nside could round the other way if it did not
        // compute the same values scaled by powers of two.
        let mut rng = SplitMix64::new(11);
        let mut directions: Vec<Vec3> = (0..20_000).map(|_| rng.unit_vector().as_vec3()).collect();
        for k in 0..4096u32 {
            let phi = std::f32::consts::FRAC_PI_2 * k as f32 / 1024.0;
            for z in [0.0f32, 0.25, -0.5, 2.0 / 3.0, -2.0 / 3.0, 0.9, -0.999] {
                let z = z + (k % 7) as f32 / (0.75 * 1024.0) * (1.0 - z.abs());
                let r = (1.0 - z * z).max(0.0).sqrt();
                directions.push(Vec3::new(r * phi.cos(), r * phi.sin(), z));
            }
        }
        let nsides = [1u32, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024];
        for v in directions {
            for (i, &fine) in nsides.iter().enumerate() {
                let pixel = vec_to_pixel_nest(fine, v);
                for &coarse in &nsides[..=i] {
                    assert_eq!(
                        ancestor(pixel, fine, coarse),
                        vec_to_pixel_nest(coarse, v),
                        "{v} at nside {fine} -> {coarse}"
                    );
                }
            }
        }
    }
}
