//! Writing images: PNG, and animated GIF for turntables, each to a temporary file beside
//! the target that is renamed into place, so a failed write never leaves half a file.

use std::io::BufWriter;
use std::path::{Path, PathBuf};

use image::RgbImage;

use crate::RenderError;

/// A temporary path beside `path`.
fn temporary(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "image".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Writes through `encode` to a temporary file and renames it to `path`.
fn atomically(
    path: &Path,
    encode: impl FnOnce(&mut BufWriter<std::fs::File>) -> Result<(), image::ImageError>,
) -> Result<(), RenderError> {
    let tmp = temporary(path);
    let io = |source| RenderError::Write {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(&tmp).map_err(io)?;
    let mut writer = BufWriter::new(file);
    let result = encode(&mut writer)
        .map_err(|source| RenderError::Encode {
            path: path.to_path_buf(),
            source,
        })
        .and_then(|()| {
            writer
                .into_inner()
                .map_err(|e| io(e.into_error()))?
                .sync_all()
                .map_err(io)
        })
        .and_then(|()| std::fs::rename(&tmp, path).map_err(io));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `image` as a PNG at `path`.
pub fn write_png(image: &RgbImage, path: &Path) -> Result<(), RenderError> {
    atomically(path, |w| image.write_to(w, image::ImageFormat::Png))
}

/// Writes `frames` as an animated GIF at `path`, looping, `delay_ms` per frame.
pub fn write_gif(frames: &[RgbImage], path: &Path, delay_ms: u32) -> Result<(), RenderError> {
    if frames.is_empty() {
        return Err(RenderError::Empty("an animation needs at least one frame"));
    }
    atomically(path, |w| {
        let mut encoder = image::codecs::gif::GifEncoder::new_with_speed(w, 10);
        encoder.set_repeat(image::codecs::gif::Repeat::Infinite)?;
        for f in frames {
            let rgba = image::DynamicImage::ImageRgb8(f.clone()).into_rgba8();
            encoder.encode_frame(image::Frame::from_parts(
                rgba,
                0,
                0,
                image::Delay::from_numer_denom_ms(delay_ms, 1),
            ))?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_and_gif_round_trip_and_leave_no_temporary_file() {
        let dir = std::env::temp_dir().join(format!("pss-render-out-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let img = RgbImage::from_fn(8, 4, |x, y| image::Rgb([x as u8 * 30, y as u8 * 60, 7]));
        let png = dir.join("a.png");
        write_png(&img, &png).unwrap();
        let back = image::open(&png).unwrap().into_rgb8();
        assert_eq!(back, img);
        let gif = dir.join("a.gif");
        write_gif(&[img.clone(), img], &gif, 50).unwrap();
        assert!(std::fs::metadata(&gif).unwrap().len() > 0);
        assert!(write_gif(&[], &gif, 50).is_err());
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(left.is_empty());
        // A folder that does not exist: an error, not a panic.
        assert!(write_png(&RgbImage::new(1, 1), &dir.join("no/such/dir/x.png")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
