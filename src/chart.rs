//! What every picture needs and nothing draws: the equal-area Mollweide projection of the
//! sphere of directions, the colour maps, and round tick values. Pure functions, shared by
//! the explorer's views and the CLI's figures (both drawn with egui, see `ui::figures`).

use glam::DVec3;

/// An sRGB colour, 8 bits per channel.
pub type Rgb = [u8; 3];

/// Colour of a direction with no value (an axis not reached).
pub const NO_VALUE: Rgb = [190, 190, 190];

/// Viridis, sampled at 0, ¼, ½, ¾, 1 and interpolated linearly, at t ∈ [0, 1].
pub fn viridis(t: f64) -> Rgb {
    const STOPS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    std::array::from_fn(|k| (STOPS[i][k] + (STOPS[i + 1][k] - STOPS[i][k]) * f).round() as u8)
}

/// Blue–white–red at t ∈ [−1, 1] (white at 0), for signed differences.
pub fn diverging(t: f64) -> Rgb {
    let t = if t.is_finite() {
        t.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let (r, g, b) = if t < 0.0 {
        (1.0 + t, 1.0 + t, 1.0)
    } else {
        (1.0, 1.0 - t, 1.0 - t)
    };
    [r, g, b].map(|c: f64| (c * 255.0).round() as u8)
}

/// How values map to colours on a map and its colour bar.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColourMap {
    /// Viridis from `lo` to `hi` for positive magnitudes (speeds, detour factors): NaN or
    /// a value ≤ 0 is "no value" (an axis not reached).
    Magnitude,
    /// Viridis from `lo` to `hi` for any finite value (angles, which may be 0): only NaN
    /// is "no value".
    Sequential,
    /// Blue–white–red, white halfway between `lo` and `hi`, for signed differences: only
    /// NaN is "no value".
    Diverging,
    /// Viridis on log₁₀ of the value from `lo` to `hi` (both > 0), for positive values
    /// that span decades (energies per radian): NaN or a value ≤ 0 is "no value".
    Logarithmic,
}

impl ColourMap {
    /// The colour of `value` on [lo, hi], or `None` for "no value".
    pub fn colour(self, value: f64, lo: f64, hi: f64) -> Option<Rgb> {
        let t = (value - lo) / (hi - lo).max(1e-12);
        match self {
            Self::Magnitude => (value.is_finite() && value > 0.0).then(|| viridis(t)),
            Self::Sequential => value.is_finite().then(|| viridis(t)),
            Self::Diverging => value.is_finite().then(|| diverging(2.0 * t - 1.0)),
            Self::Logarithmic => {
                (value.is_finite() && value > 0.0).then(|| viridis(self.position(value, lo, hi)))
            }
        }
    }

    /// Where `value` sits along a colour bar from `lo` to `hi` (0 to 1; logarithmic for
    /// [`ColourMap::Logarithmic`]).
    pub fn position(self, value: f64, lo: f64, hi: f64) -> f64 {
        match self {
            Self::Logarithmic => {
                let (lo, hi) = (lo.max(f64::MIN_POSITIVE), hi.max(f64::MIN_POSITIVE));
                (value / lo).ln() / (hi / lo).ln().max(1e-12)
            }
            _ => (value - lo) / (hi - lo).max(1e-12),
        }
    }

    /// Tick values for a colour bar from `lo` to `hi`: 1-2-5 steps, or on a logarithmic
    /// bar the decades (with 2× and 5× when fewer than three decades fit).
    pub fn ticks(self, lo: f64, hi: f64) -> Vec<f64> {
        match self {
            Self::Logarithmic => log_ticks(lo, hi),
            _ => nice_ticks(lo, hi, 5),
        }
    }

    /// The colour at position t ∈ [0, 1] along a colour bar.
    pub fn at(self, t: f64) -> Rgb {
        match self {
            Self::Magnitude | Self::Sequential | Self::Logarithmic => viridis(t),
            Self::Diverging => diverging(2.0 * t - 1.0),
        }
    }
}

/// How much of its colour a pale (ambiguous-only) pixel keeps.
pub const PALE_COLOUR_SHARE: f64 = 0.45;

/// `colour` washed out toward white: a pixel reached only by equilibria that are not
/// unique (lighter than the grey of "not reached").
pub fn pale(colour: Rgb) -> Rgb {
    colour.map(|c| (f64::from(c) * PALE_COLOUR_SHARE + 255.0 * (1.0 - PALE_COLOUR_SHARE)) as u8)
}

/// Mollweide projection of (longitude, latitude) in radians to x ∈ [−2√2, 2√2],
/// y ∈ [−√2, √2].
pub fn mollweide(lon: f64, lat: f64) -> (f64, f64) {
    let target = std::f64::consts::PI * lat.sin();
    let mut theta = lat;
    for _ in 0..30 {
        let f = 2.0 * theta + (2.0 * theta).sin() - target;
        let d = 2.0 + 2.0 * (2.0 * theta).cos();
        if d.abs() < 1e-12 {
            break;
        }
        theta -= f / d;
    }
    let sqrt2 = std::f64::consts::SQRT_2;
    (
        2.0 * sqrt2 / std::f64::consts::PI * lon * theta.cos(),
        sqrt2 * theta.sin(),
    )
}

/// Inverse Mollweide: the direction at projected (x, y), or `None` outside the ellipse.
pub fn inverse_mollweide(x: f64, y: f64) -> Option<DVec3> {
    let sqrt2 = std::f64::consts::SQRT_2;
    if (x / (2.0 * sqrt2)).powi(2) + (y / sqrt2).powi(2) > 1.0 {
        return None;
    }
    let theta = (y / sqrt2).clamp(-1.0, 1.0).asin();
    let lat = ((2.0 * theta + (2.0 * theta).sin()) / std::f64::consts::PI)
        .clamp(-1.0, 1.0)
        .asin();
    let lon = std::f64::consts::PI * x / (2.0 * sqrt2 * theta.cos().max(1e-12));
    if lon.abs() > std::f64::consts::PI {
        return None;
    }
    Some(DVec3::new(
        lat.cos() * lon.cos(),
        lat.cos() * lon.sin(),
        lat.sin(),
    ))
}

/// Where direction `d` lies on a Mollweide map, as fractions (u, v) ∈ [0, 1]² of the
/// map's width (from the left, longitude −180°) and height (from the top, +z).
pub fn mollweide_fraction(d: DVec3) -> (f64, f64) {
    let sqrt2 = std::f64::consts::SQRT_2;
    let d = d.normalize_or_zero();
    let (x, y) = mollweide(d.y.atan2(d.x), d.z.clamp(-1.0, 1.0).asin());
    (
        (x + 2.0 * sqrt2) / (4.0 * sqrt2),
        (sqrt2 - y) / (2.0 * sqrt2),
    )
}

/// The direction at fractions (u, v) of a Mollweide map (see [`mollweide_fraction`]), or
/// `None` outside the ellipse.
pub fn mollweide_direction(u: f64, v: f64) -> Option<DVec3> {
    let sqrt2 = std::f64::consts::SQRT_2;
    inverse_mollweide(u * 4.0 * sqrt2 - 2.0 * sqrt2, sqrt2 - v * 2.0 * sqrt2)
}

/// About `target` round tick values covering [lo, hi]: steps of 1, 2 or 5 times a power
/// of ten.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return vec![lo];
    }
    let step = tick_step(span / target.max(1) as f64);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// Ticks of a logarithmic axis from `lo` to `hi` (> 0): the powers of ten within, with
/// their 2× and 5× multiples when fewer than three powers fit.
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return vec![lo];
    }
    let (first, last) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let within = |v: &f64| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9);
    let decades: Vec<f64> = (first..=last)
        .map(|k| 10f64.powi(k))
        .filter(within)
        .collect();
    if decades.len() >= 3 {
        return decades;
    }
    (first..=last)
        .flat_map(|k| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(k)))
        .filter(within)
        .collect()
}

/// The 1-2-5 step nearest to `raw` (on a log scale).
pub fn tick_step(raw: f64) -> f64 {
    let magnitude = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .min_by(|a, b| (a / raw).ln().abs().total_cmp(&(b / raw).ln().abs()))
        .unwrap_or(magnitude)
}

/// A tick label with as many decimals as the tick spacing needs, with a true minus sign.
pub fn tick_label(value: f64, step: f64) -> String {
    // The fewest decimals that write the step exactly (0.5 needs 1, 20 needs 0).
    let decimals = (0..=6)
        .find(|&d| {
            let scaled = step.abs() * 10f64.powi(d);
            (scaled - scaled.round()).abs() < 1e-6 * scaled.max(1.0)
        })
        .unwrap_or(6) as usize;
    let text = format!("{value:.decimals$}");
    if text
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".to_owned()
    } else {
        text.replace('-', "−")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_ticks_are_decades_or_1_2_5_within_the_range() {
        assert_eq!(
            log_ticks(3.0, 20_000.0),
            vec![10.0, 100.0, 1000.0, 10_000.0]
        );
        assert_eq!(log_ticks(30.0, 900.0), vec![50.0, 100.0, 200.0, 500.0]);
        let map = ColourMap::Logarithmic;
        assert!((map.position(100.0, 10.0, 1000.0) - 0.5).abs() < 1e-12);
        assert_eq!(map.colour(0.0, 10.0, 1000.0), None);
        assert_eq!(map.colour(f64::NAN, 10.0, 1000.0), None);
    }

    #[test]
    fn ticks_are_round_1_2_5_steps_covering_the_range() {
        assert_eq!(nice_ticks(0.0, 90.0, 6), vec![0.0, 20.0, 40.0, 60.0, 80.0]);
        let t = nice_ticks(0.0, 1.23, 5);
        assert_eq!(t.first(), Some(&0.0));
        assert!(
            t.windows(2).all(|w| ((w[1] - w[0]) - 0.2).abs() < 1e-12),
            "{t:?}"
        );
        for raw in [0.013, 0.7, 3.3, 42.0, 999.0] {
            let step = tick_step(raw);
            let mantissa = step / 10f64.powf(step.log10().floor());
            assert!(
                [1.0, 2.0, 5.0].iter().any(|m| (m - mantissa).abs() < 1e-9),
                "{raw} → {step}"
            );
            assert!(step > raw / 2.0 && step < raw * 2.5, "{raw} → {step}");
        }
        assert_eq!(tick_label(0.2, 0.2), "0.2");
        assert_eq!(tick_label(40.0, 20.0), "40");
        assert_eq!(tick_label(-0.5, 0.5), "−0.5");
        assert_eq!(tick_label(-1e-17, 0.5), "0");
    }

    #[test]
    fn mollweide_round_trips_and_is_equal_area() {
        for d in [
            DVec3::X,
            DVec3::new(0.3, -0.5, 0.8).normalize(),
            DVec3::new(-0.2, 0.9, -0.1).normalize(),
        ] {
            let (u, v) = mollweide_fraction(d);
            let back = mollweide_direction(u, v).unwrap();
            assert!((back - d).length() < 1e-9, "{d} → {back}");
        }
        // Equal area: the share of a uniform grid of the ellipse above latitude 30° is the
        // cap's share of the sphere, (1 − sin 30°) / 2 = 0.25.
        let (mut inside, mut above) = (0u32, 0u32);
        for i in 0..400 {
            for j in 0..200 {
                let (u, v) = ((f64::from(i) + 0.5) / 400.0, (f64::from(j) + 0.5) / 200.0);
                if let Some(d) = mollweide_direction(u, v) {
                    inside += 1;
                    above += u32::from(d.z > 0.5);
                }
            }
        }
        let share = f64::from(above) / f64::from(inside);
        assert!((share - 0.25).abs() < 0.005, "{share}");
    }
}
