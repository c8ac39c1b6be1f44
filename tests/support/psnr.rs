//! The PSNR of two images, shared by the image tests of the workspace (included with
//! `#[path]`).

/// The PSNR in dB of the 8-bit samples `b` against `a` (the raw buffers of two images of
/// the same size and layout, such as `RgbImage::as_raw`): infinite where they agree.
pub fn psnr(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len(), "images of different sizes");
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2))
        .sum();
    let mse = sum / a.len() as f64;
    10.0 * (255.0f64 * 255.0 / mse).log10()
}
