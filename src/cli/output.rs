//! Writing results in the precision of their source.
//!
//! The CLI computes in `f64`. A result is written in single precision when its source held
//! nothing finer (every value an `f32`, or the decimal an `f32` prints as), so converting
//! or smoothing a float PLY gives a float PLY, not one twice its size; sources with more
//! digits keep `f64`.

use std::path::Path;

use pss_io::{Model, WriteOptions};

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

/// Writes `model` to `path` (format from the extension, atomically) in `precision`.
pub fn write(
    path: &Path,
    model: &Model<f64>,
    precision: Precision,
    options: &WriteOptions,
) -> Result<(), String> {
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
