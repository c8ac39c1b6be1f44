//! `pss convert IN -o OUT`: read any format, write the one the output's extension names.

use std::path::Path;

use pss_core::PointCloud;
use pss_io::stream::{PointChunkWriter, PointChunks};
use pss_io::{PcdEncoding, PlyEncoding, WriteOptions};

use super::output::{self, Precision};
use super::{Encoding, progress, tiled};

/// Bytes a point of a whole conversion takes: the file's bytes, the model (positions and
/// normals in `f64`) and the writer's copy in `f32`. Over the budget, the points are
/// streamed.
const BYTES_PER_POINT: u64 = 120;

/// `pss convert`.
pub fn run(
    input: &Path,
    output: &Path,
    encoding: Encoding,
    memory: &tiled::MemoryArgs,
    quiet: bool,
) -> Result<(), String> {
    let options = options(encoding);
    if tiled::streams_at(input, memory.budget(), BYTES_PER_POINT, quiet) {
        return run_streamed(input, output, &options, quiet);
    }
    let loaded = progress::read::<f64>(input, quiet).map_err(|e| e.to_string())?;
    let precision = Precision::of(&loaded.model);
    output::write(output, &loaded.model, precision, &options)?;
    if !quiet {
        // What the file holds, not what was read: faces left out (--allow-loss) are not
        // counted as written.
        let kept = pss_io::Format::from_path(output)
            .map(|f| pss_io::lost_in(f, &loaded.model))
            .unwrap_or_default();
        let faces = if kept.iter().any(|l| l.ends_with(" faces")) {
            0
        } else {
            loaded.model.faces.len()
        };
        eprintln!(
            "wrote {} ({} points, {faces} faces, {:?} precision)",
            output.display(),
            loaded.model.points.len(),
            precision
        );
    }
    Ok(())
}

/// A point set larger than the budget, converted a chunk at a time: a first read for the
/// count and the precision, a second that writes. The bytes are those of the whole
/// conversion.
fn run_streamed(
    input: &Path,
    output: &Path,
    options: &WriteOptions,
    quiet: bool,
) -> Result<(), String> {
    if !matches!(
        pss_io::Format::from_path(output),
        Some(pss_io::Format::Ply | pss_io::Format::Xyz)
    ) {
        return Err(format!(
            "{}: a streamed conversion writes PLY or XYZ; choose such an output or a larger --memory",
            output.display()
        ));
    }
    let e = |e: pss_io::IoError| e.to_string();
    let mut chunks = PointChunks::<f64>::open(input).map_err(e)?;
    let (mut count, mut fits_f32, mut template) = (0u64, true, None);
    while let Some(chunk) = chunks.next_chunk(tiled::CHUNK).map_err(e)? {
        if template.is_none() {
            let mut t = tiled::empty_like(&chunk)?;
            if chunk.normals().is_some() {
                t.set_normals(Some(Vec::new())).map_err(|e| e.to_string())?;
            }
            output::check_loss_before(output, &pss_io::Model::from_points(t.clone()), &[], false)?;
            template = Some(t);
        }
        fits_f32 &= chunk.fits_f32();
        count += chunk.len() as u64;
    }
    if chunks.dropped_non_finite() > 0 {
        progress::warn_dropped(input, chunks.dropped_non_finite())?;
    }
    let template = match template {
        Some(t) => t,
        None => PointCloud::new(Vec::new()).map_err(|e| e.to_string())?,
    };
    let mut writer = if fits_f32 {
        PointChunkWriter::create::<f32>(output, count, &template.cast::<f32>(), options)
    } else {
        PointChunkWriter::create::<f64>(output, count, &template, options)
    }
    .map_err(e)?;
    let mut chunks = PointChunks::<f64>::open(input).map_err(e)?;
    while let Some(chunk) = chunks.next_chunk(tiled::CHUNK).map_err(e)? {
        if fits_f32 {
            writer.write(&chunk.cast::<f32>())
        } else {
            writer.write(&chunk)
        }
        .map_err(e)?;
    }
    writer.finish().map_err(e)?;
    if !quiet {
        eprintln!(
            "wrote {} ({count} points, 0 faces, {:?} precision; streamed)",
            output.display(),
            if fits_f32 {
                Precision::Single
            } else {
                Precision::Double
            }
        );
    }
    Ok(())
}

/// The writers' options for `encoding`.
fn options(encoding: Encoding) -> WriteOptions {
    WriteOptions {
        ply_encoding: match encoding {
            Encoding::Ascii => PlyEncoding::Ascii,
            Encoding::BinaryBigEndian => PlyEncoding::BinaryBigEndian,
            Encoding::Binary | Encoding::Compressed => PlyEncoding::BinaryLittleEndian,
        },
        pcd_encoding: match encoding {
            Encoding::Ascii => PcdEncoding::Ascii,
            Encoding::Compressed => PcdEncoding::BinaryCompressed,
            Encoding::Binary | Encoding::BinaryBigEndian => PcdEncoding::Binary,
        },
    }
}
