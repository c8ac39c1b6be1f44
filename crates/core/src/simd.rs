//! Runtime dispatch to AVX2: the hot loops of the projection written once and run
//! compiled for AVX2 where the CPU has it (detected at run time), for the x86-64 baseline
//! (SSE2) elsewhere, so that the default build stays portable.

/// Runs `f` compiled for AVX2 where the CPU has it, for the baseline target otherwise: the
/// code of `f` and of everything inlined into it (mark the loop it wraps
/// `#[inline(always)]`) is built twice, and the check is one cached load and a branch.
///
/// The bits are the same either way: AVX2 alone enables no fused multiply–add (and Rust
/// never contracts a product and a sum on its own), and neither build reorders
/// floating-point operations, so wider registers only run the same operations on more
/// lanes at once.
///
/// Setting the environment variable `PSS_NO_AVX2` (to anything) before the first call
/// takes the baseline path on every CPU: the progressive decoder's tests use it to show
/// that both paths regenerate the same points.
#[inline(always)]
pub fn with_avx2<T>(f: impl FnOnce() -> T) -> T {
    #[cfg(target_arch = "x86_64")]
    if avx2_enabled() {
        // SAFETY: the one requirement of the function, AVX2, was just detected.
        return unsafe { on_avx2(f) };
    }
    f()
}

/// Whether the CPU has AVX2 and `PSS_NO_AVX2` is unset: decided once, then one load.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn avx2_enabled() -> bool {
    static ENABLED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ENABLED.get_or_init(|| {
        std::arch::is_x86_feature_detected!("avx2") && std::env::var_os("PSS_NO_AVX2").is_none()
    })
}

/// `f()`, compiled for AVX2.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn on_avx2<T>(f: impl FnOnce() -> T) -> T {
    f()
}

#[cfg(test)]
mod tests {
    use super::with_avx2;

    /// A loop of the kinds the projection runs (lane-wise products, sums, a square root, a
    /// minimum and a comparison) gives the same bits through [`with_avx2`] as called
    /// directly.
    #[inline(always)]
    fn mixed(values: &[f64], out: &mut [f64]) -> f64 {
        let mut sum = 0.0;
        for (o, &v) in out.iter_mut().zip(values) {
            let w = (v * 1.000_000_1 - 0.3).abs().sqrt();
            *o = if w < 0.7 { w * v + 0.1 } else { w.min(v) };
            sum += *o * w;
        }
        sum
    }

    #[test]
    fn the_dispatched_build_gives_the_same_bits() {
        let values: Vec<f64> = (0..1001).map(|i| (i as f64 * 0.731).sin() * 3.0).collect();
        let (mut direct, mut dispatched) = (vec![0.0; values.len()], vec![0.0; values.len()]);
        let a = mixed(&values, &mut direct);
        let b = with_avx2(|| mixed(&values, &mut dispatched));
        assert_eq!(a.to_bits(), b.to_bits());
        for (x, y) in direct.iter().zip(&dispatched) {
            assert_eq!(x.to_bits(), y.to_bits());
        }
    }
}
