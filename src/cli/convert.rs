//! `pss convert IN -o OUT`: read any format, write the one the output's extension names.

use std::path::Path;

use pss_io::{PcdEncoding, PlyEncoding, WriteOptions};

use super::output::{self, Precision};
use super::{Encoding, progress};

/// `pss convert`.
pub fn run(input: &Path, output: &Path, encoding: Encoding, quiet: bool) -> Result<(), String> {
    let loaded = progress::read::<f64>(input, quiet).map_err(|e| e.to_string())?;
    let options = WriteOptions {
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
    };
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
