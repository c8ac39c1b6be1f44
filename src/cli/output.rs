//! Writing results in the precision of their source, without silent loss.
//!
//! A result is written only when its format holds all of it: a format that would leave out
//! faces, colours, confidence or scalars (curvature into XYZ, faces into PCD) is refused
//! with the list of what would be lost, unless `--allow-loss` accepts it. Outputs are
//! checked ([`check_target`]) before the work, so an unwritable or unknown `-o` is said at
//! once rather than after minutes of work.
//!
//! The CLI computes in `f64`. A result is written in single precision when its source held
//! nothing finer (every value an `f32`, or the decimal an `f32` prints as), so converting
//! or smoothing a float PLY gives a float PLY, not one twice its size; sources with more
//! digits keep `f64`.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use pss_io::{Format, Model, WriteOptions};

/// The floating-point precision to write results in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// `float` properties (PLY), `F 4` fields (PCD), shortest `f32` decimals (text).
    Single,
    /// `double` properties, `F 8` fields, shortest `f64` decimals.
    Double,
}

impl Precision {
    /// The precision that loses nothing of `source`.
    pub fn of(source: &Model<f64>) -> Self {
        if source.points.fits_f32() {
            Precision::Single
        } else {
            Precision::Double
        }
    }
}

static ALLOW_LOSS: AtomicBool = AtomicBool::new(false);

/// Accepts (`--allow-loss`) writing results into formats that cannot hold all of them.
pub fn set_allow_loss(allow: bool) {
    ALLOW_LOSS.store(allow, Ordering::Relaxed);
}

/// [`check_target`] for a file that is not a model (a `.ppss`): only the folder is checked.
pub fn check_folder(path: &Path) -> Result<(), String> {
    pss_io::check_folder(path).map_err(|e| e.to_string())
}

/// Fails, before any work, when `path` cannot be written: an unknown or read-only format,
/// a missing folder, a folder where the file should be, no permission.
pub fn check_target(path: &Path) -> Result<(), String> {
    pss_io::check_target(path)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// Fails with the list of what writing `model` to `path` would leave out, unless there is
/// nothing or `--allow-loss` was given (then it says on stderr what was left out: a loss
/// the user accepted is still worth one line).
pub fn check_loss<S: pss_core::Real>(path: &Path, model: &Model<S>) -> Result<(), String> {
    let Some(format) = Format::from_path(path) else {
        return Ok(());
    };
    let lost = pss_io::lost_in(format, model);
    if lost.is_empty() {
        return Ok(());
    }
    if ALLOW_LOSS.load(Ordering::Relaxed) {
        eprintln!(
            "{}: left out (--allow-loss): {}",
            path.display(),
            lost.join(", ")
        );
        return Ok(());
    }
    Err(format!(
        "{}: {format} cannot hold {}; write .ply (or .pcd for points) to keep them, or pass --allow-loss to drop them",
        path.display(),
        lost.join(", ")
    ))
}

/// [`check_loss`] before the work, from what the result will hold: the attributes of
/// `input` (which the result keeps) and, where `scalars` names them, scalars (and, with
/// `colours`, colours) that the command adds. So `project --curvature -o out.xyz` is
/// refused at once, not after the projection.
pub fn check_loss_before<S: pss_core::Real>(
    path: &Path,
    input: &Model<S>,
    scalars: &[&str],
    colours: bool,
) -> Result<(), String> {
    let Some(format) = Format::from_path(path) else {
        return Ok(());
    };
    let mut lost = pss_io::lost_in(format, input);
    // What the format holds, asked of a one-point model with the added attributes.
    let mut probe = pss_core::PointCloud::new(vec![pss_core::Point3::new(0.0f64, 0.0, 0.0)])
        .map_err(|e| e.to_string())?;
    for s in scalars {
        probe.set_scalar(s, vec![0.0]).map_err(|e| e.to_string())?;
    }
    if colours {
        probe
            .set_colors(Some(vec![[0, 0, 0]]))
            .map_err(|e| e.to_string())?;
    }
    for l in pss_io::lost_in(format, &Model::from_points(probe)) {
        if !lost.contains(&l) {
            lost.push(l);
        }
    }
    if lost.is_empty() || ALLOW_LOSS.load(Ordering::Relaxed) {
        // Said once, when written.
        return Ok(());
    }
    Err(format!(
        "{}: {format} cannot hold {}; write .ply (or .pcd for points) to keep them, or pass --allow-loss to drop them",
        path.display(),
        lost.join(", ")
    ))
}

/// Writes `model` to `path` as it is (format from the extension, atomically), after
/// [`check_loss`].
pub fn save<S: pss_core::Real>(
    path: &Path,
    model: &Model<S>,
    options: &WriteOptions,
) -> Result<(), String> {
    check_loss(path, model)?;
    pss_io::write(path, model, options).map_err(|e| e.to_string())
}

/// Writes `model` to `path` (format from the extension, atomically) in `precision`, after
/// [`check_loss`].
pub fn write(
    path: &Path,
    model: &Model<f64>,
    precision: Precision,
    options: &WriteOptions,
) -> Result<(), String> {
    check_loss(path, model)?;
    let result = match precision {
        Precision::Double => pss_io::write(path, model, options),
        Precision::Single => {
            let single = Model {
                points: model.points.cast::<f32>(),
                faces: model.faces.clone(),
            };
            pss_io::write(path, &single, options)
        }
    };
    result.map_err(|e| e.to_string())
}

/// `x` for printed text in exponent form with `digits` decimals (`{:.digits$e}`), except
/// that zero, of either sign, is `0` (not `0.000e0` or `-0.000e0`), and a value that is
/// not finite is `n/a`: a report says what is missing rather than print NaN.
pub fn sci(x: f64, digits: usize) -> String {
    if x == 0.0 {
        "0".into()
    } else if x.is_finite() {
        format!("{x:.digits$e}")
    } else {
        "n/a".into()
    }
}

/// `x` for printed text in fixed form with `digits` decimals (`{:.digits$}`), except that
/// zero is `0`, a value that rounds to zero has no minus sign (not `-0.000000`), and a
/// value that is not finite is `n/a`.
pub fn fixed(x: f64, digits: usize) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return "n/a".into();
    }
    let s = format!("{x:.digits$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
        _ => s,
    }
}

#[cfg(test)]
mod tests {
    use super::{fixed, sci};

    #[test]
    fn zero_prints_as_zero_and_nan_as_missing() {
        assert_eq!(sci(0.0, 3), "0");
        assert_eq!(sci(-0.0, 3), "0");
        assert_eq!(sci(1.5e-7, 3), "1.500e-7");
        assert_eq!(sci(f64::NAN, 3), "n/a");
        assert_eq!(fixed(-0.0, 6), "0");
        assert_eq!(fixed(-1e-9, 6), "0.000000");
        assert_eq!(fixed(-0.25, 2), "-0.25");
        assert_eq!(fixed(f64::INFINITY, 2), "n/a");
    }
}
