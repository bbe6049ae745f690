//! HEALPix (nested) against an independent implementation: the CDS `cdshealpix` crate.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::{DVec3, Vec3};
use ringsweep::healpix::{pixel_centres, pixel_count, pixel_to_vec_nest, vec_to_pixel_nest};
use ringsweep::rng::SplitMix64;

fn lon_lat(v: DVec3) -> (f64, f64) {
    let v = v.normalize();
    (v.y.atan2(v.x), v.z.clamp(-1.0, 1.0).asin())
}

fn from_lon_lat(lon: f64, lat: f64) -> DVec3 {
    DVec3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin())
}

const NSIDES: [u32; 8] = [1, 2, 4, 8, 16, 32, 64, 128];

#[test]
fn pixel_centres_are_those_of_cdshealpix() {
    for nside in NSIDES {
        let depth = cdshealpix::depth(nside);
        assert_eq!(u64::from(pixel_count(nside)), cdshealpix::n_hash(depth));
        let centres = pixel_centres(nside);
        for pixel in 0..pixel_count(nside) {
            let (lon, lat) = cdshealpix::nested::center(depth, u64::from(pixel));
            let reference = from_lon_lat(lon, lat);
            let ours = pixel_to_vec_nest(nside, pixel);
            assert!(
                (ours - reference).length() < 1e-12,
                "nside {nside} pixel {pixel}: {ours} against {reference}"
            );
            assert!((centres[pixel as usize] - reference).length() < 1e-12);
        }
    }
}

#[test]
fn directions_fall_in_the_pixels_cdshealpix_puts_them_in() {
    let mut rng = SplitMix64::new(5);
    for nside in NSIDES {
        let depth = cdshealpix::depth(nside);
        let layer = cdshealpix::nested::get(depth);
        let (mut same, mut boundary) = (0, 0);
        for _ in 0..20_000 {
            let v = rng.unit_vector().as_vec3();
            // The reference sees exactly the f32 direction ours bins.
            let (lon, lat) = lon_lat(v.as_dvec3());
            let ours = u64::from(vec_to_pixel_nest(nside, v));
            if ours == layer.hash(lon, lat) {
                same += 1;
                continue;
            }
            // ringsweep bins in f32 (as the shader does): a direction within f32 rounding
            // of a pixel edge may land on the neighbour. It must then be one of the pixels
            // the reference finds within 1e-5 rad.
            let near = (0..16).any(|k| {
                let a = f64::from(k) * std::f64::consts::TAU / 16.0;
                layer.hash(
                    lon + 1e-5 * a.cos() / lat.cos().max(1e-3),
                    lat + 1e-5 * a.sin(),
                ) == ours
            });
            assert!(
                near,
                "nside {nside}: {v} in pixel {ours}, not {}",
                layer.hash(lon, lat)
            );
            boundary += 1;
        }
        assert!(
            boundary * 1000 <= same,
            "nside {nside}: {boundary} edge cases of {}",
            same + boundary
        );
    }
    // The poles and the equator's seams.
    for v in [Vec3::Z, -Vec3::Z, Vec3::X, Vec3::Y, -Vec3::X, -Vec3::Y] {
        for nside in NSIDES {
            let depth = cdshealpix::depth(nside);
            let (lon, lat) = lon_lat(v.as_dvec3());
            let ours = u64::from(vec_to_pixel_nest(nside, v));
            let reference = cdshealpix::nested::hash(depth, lon, lat);
            let centre = pixel_to_vec_nest(nside, ours as u32);
            let other = pixel_to_vec_nest(nside, reference as u32);
            // On a seam either side is right; the two pixels then touch the point.
            let spacing = ringsweep::healpix::pixel_spacing_deg(nside).to_radians();
            assert!(
                ours == reference
                    || (centre.angle_between(v.as_dvec3()) < 1.5 * spacing
                        && other.angle_between(v.as_dvec3()) < 1.5 * spacing),
                "nside {nside}: {v} in {ours}, reference {reference}"
            );
        }
    }
}
