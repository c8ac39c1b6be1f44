//! Colour maps of the analysis modes: patch identities (Figure 2.11 e/f), curvature and
//! per-point scalars.

/// A colour for patch `id`: a hue from the golden-ratio sequence, so neighbouring ids get
/// clearly different colours, at fixed saturation and value.
pub fn patch_color(id: u32) -> [f32; 3] {
    let hue = (id as f32 * 0.618_034).fract();
    let s = 0.65;
    let v = 0.95;
    let h = hue * 6.0;
    let c = v * s;
    let x = c * (1.0 - ((h % 2.0) - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r + m, g + m, b + m]
}

/// A diverging map for signed values: blue at t = −1, white at 0, red at +1 (t clamped).
pub fn diverging(t: f32) -> [f32; 3] {
    let t = if t.is_finite() {
        t.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    if t < 0.0 {
        let a = -t;
        [1.0 - 0.8 * a, 1.0 - 0.6 * a, 1.0]
    } else {
        [1.0, 1.0 - 0.7 * t, 1.0 - 0.8 * t]
    }
}

/// A sequential map for t in [0, 1] (clamped): dark blue, teal, green, yellow, a sketch of
/// viridis by linear interpolation between five of its colours.
pub fn sequential(t: f32) -> [f32; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.267, 0.005, 0.329],
        [0.229, 0.322, 0.546],
        [0.128, 0.567, 0.551],
        [0.369, 0.789, 0.383],
        [0.993, 0.906, 0.144],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * 4.0;
    let i = (t as usize).min(3);
    let f = t - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [
        a[0] + (b[0] - a[0]) * f,
        a[1] + (b[1] - a[1]) * f,
        a[2] + (b[2] - a[2]) * f,
    ]
}

/// The range [lo, hi] holding the central `keep` fraction of the finite `values` (from
/// the (1 − keep)/2 to the (1 + keep)/2 quantile), so that a few outliers do not wash out
/// a colour map; `None` when no value is finite.
pub fn robust_range(values: impl Iterator<Item = f32>, keep: f32) -> Option<(f32, f32)> {
    let mut v: Vec<f32> = values.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_unstable_by(f32::total_cmp);
    let tail = ((1.0 - keep.clamp(0.0, 1.0)) * 0.5 * (v.len() - 1) as f32) as usize;
    Some((v[tail], v[v.len() - 1 - tail]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_hit_their_end_colours_and_clamp() {
        assert_eq!(diverging(0.0), [1.0, 1.0, 1.0]);
        assert_eq!(diverging(5.0), diverging(1.0));
        assert!(diverging(-1.0)[2] > diverging(-1.0)[0]);
        assert_eq!(sequential(-1.0), sequential(0.0));
        let top = sequential(1.0);
        assert!((top[0] - 0.993).abs() < 1e-6 && (top[2] - 0.144).abs() < 1e-6);
        assert_eq!(sequential(f32::NAN), sequential(0.0));
        assert_ne!(patch_color(1), patch_color(2));
        for id in 0..100 {
            assert!(patch_color(id).iter().all(|c| (0.0..=1.0).contains(c)));
        }
    }

    #[test]
    fn the_robust_range_drops_outliers() {
        let mut v: Vec<f32> = (0..100).map(|i| i as f32).collect();
        v.push(1e9);
        v.push(f32::NAN);
        let (lo, hi) = robust_range(v.into_iter(), 0.9).unwrap();
        assert!(lo >= 4.0 && hi <= 96.0, "{lo} {hi}");
        assert_eq!(robust_range(std::iter::empty(), 0.9), None);
    }
}
