//! The demo's pictures: after the stages, each stage's result drawn with the thesis's
//! renderer (section 2.5, crate pss-render, software back-end) into the output folder, each
//! object from one default camera (that of its bounding box) so that its pictures compare:
//!
//! - the projected bunny coloured by MLS mean curvature (section 2.2);
//! - the down-sampled bunny (in the stage's colours, by contribution) and the up-sampled
//!   bunny as splats (sections 2.3, 2.4);
//! - the noisy and the denoised fandisk side by side, as meshes (chapter 4);
//! - the bunny's progressive point set surface decoded up to each level, as patches
//!   (chapter 3).
//!
//! [`render`] returns the pictures' file names (relative to the output folder) and
//! captions, for `report.json` and `index.html`.

use std::path::Path;
use std::time::Instant;

use pss_io::Model;
use pss_render::glam::Vec3;
use pss_render::{RgbImage, write_png};
use serde::Serialize;

use super::render::{ModeArg, frame_of, picture};

/// The side of each picture, in pixels: small enough to keep the demo quick.
const SIDE: u32 = 384;

/// The PPSS file drawn level by level (one of the PPSS stage's bounds).
const PPSS_FILE: &str = "bunny-1e-5.ppss";

/// The levels of the progressive bunny drawn; the last level is drawn too.
const PPSS_LEVELS: [usize; 3] = [0, 1, 2];

/// One picture in the output folder.
#[derive(Serialize)]
pub struct Picture {
    /// The file name, relative to the output folder.
    pub file: String,
    /// What it shows.
    pub caption: String,
    /// Width and height in pixels.
    pub size: [u32; 2],
    /// Seconds spent building the sphere trees and drawing.
    pub seconds: f64,
}

/// The pictures of each stage, as `report.json`'s `pictures` holds them.
#[derive(Serialize)]
pub struct Pictures {
    /// Stage 2: the projected bunny.
    pub mls_projection: Vec<Picture>,
    /// Stage 3: the down- and up-sampled bunny.
    pub resampling: Vec<Picture>,
    /// Stage 4: the noisy and the denoised fandisk.
    pub denoising: Vec<Picture>,
    /// Stage 5: the progressive bunny, level by level.
    pub progressive: Vec<Picture>,
    /// Seconds spent on all the pictures.
    pub seconds: f64,
}

/// Reads a model the stages wrote into `dir`.
fn read(dir: &Path, name: &str) -> Result<Model<f64>, String> {
    let path = dir.join(name);
    pss_io::read::<f64>(&path)
        .map(|loaded| loaded.model)
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The box that frames `model`.
fn frame(model: &Model<f64>, name: &str) -> Result<(Vec3, Vec3), String> {
    frame_of(&model.points).ok_or_else(|| format!("{name}: no points to draw"))
}

/// The images side by side, left to right (all of one height).
fn side_by_side(images: &[RgbImage]) -> RgbImage {
    let width = images.iter().map(RgbImage::width).sum();
    let height = images.iter().map(RgbImage::height).max().unwrap_or(0);
    let mut out = RgbImage::new(width, height);
    let mut x0 = 0;
    for image in images {
        for (x, y, pixel) in image.enumerate_pixels() {
            out.put_pixel(x0 + x, y, *pixel);
        }
        x0 += image.width();
    }
    out
}

/// Draws `models` side by side in `mode` from the camera of `frame` into `dir/file`.
fn draw(
    dir: &Path,
    file: &str,
    caption: &str,
    models: &[&Model<f64>],
    mode: ModeArg,
    frame: (Vec3, Vec3),
) -> Result<Picture, String> {
    let start = Instant::now();
    let images = models
        .iter()
        .map(|m| picture(m, mode, (SIDE, SIDE), frame))
        .collect::<Result<Vec<_>, _>>()?;
    let image = side_by_side(&images);
    write_png(&image, &dir.join(file)).map_err(|e| e.to_string())?;
    Ok(Picture {
        file: file.to_string(),
        caption: caption.to_string(),
        size: [image.width(), image.height()],
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The progressive bunny decoded up to each of [`PPSS_LEVELS`] and its last level, as
/// patches from the camera of the whole decoded set.
fn progressive(dir: &Path) -> Result<Vec<Picture>, String> {
    let path = dir.join(PPSS_FILE);
    let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let decode = |up_to| {
        pss_ppss::decode(&bytes, up_to, &mut |_, _| {})
            .map_err(|e| format!("{}: {e}", path.display()))
            .and_then(|d| {
                pss_core::PointCloud::new(d.points)
                    .map(|c| (Model::from_points(c), d.totals.len()))
                    .map_err(|e| e.to_string())
            })
    };
    let (all, count) = decode(None)?;
    let frame = frame(&all, PPSS_FILE)?;
    let last = count.saturating_sub(1);
    let mut levels: Vec<usize> = PPSS_LEVELS.iter().copied().filter(|&k| k < last).collect();
    levels.push(last);
    let stem = PPSS_FILE.trim_end_matches(".ppss");
    let mut pictures = Vec::new();
    for k in levels {
        let model = if k == last {
            None
        } else {
            Some(decode(Some(k))?.0)
        };
        let model = model.as_ref().unwrap_or(&all);
        let caption = format!(
            "{PPSS_FILE} decoded up to level {k}{}: {} points, patches",
            if k == last { " (all)" } else { "" },
            model.points.len()
        );
        let file = format!("{stem}_level{k}.png");
        pictures.push(draw(
            dir,
            &file,
            &caption,
            &[model],
            ModeArg::Patches,
            frame,
        )?);
    }
    Ok(pictures)
}

/// Draws the pictures of the demo's stages from the files they wrote into `dir`.
pub fn render(dir: &Path, quiet: bool) -> Result<Pictures, String> {
    let start = Instant::now();
    let projected = read(dir, "bunny_projected.ply")?;
    let bunny = frame(&projected, "bunny_projected.ply")?;
    let mls_projection = vec![draw(
        dir,
        "bunny_projected_curvature.png",
        "The projected bunny, coloured by MLS mean curvature (red convex, blue concave)",
        &[&projected],
        ModeArg::Curvature,
        bunny,
    )?];
    let (down, up) = (read(dir, "bunny_10k.ply")?, read(dir, "upsampled.ply")?);
    let resampling = vec![
        draw(
            dir,
            "bunny_10k_splats.png",
            &format!(
                "Down-sampled to {} points, as splats coloured by each point's contribution",
                down.points.len()
            ),
            &[&down],
            ModeArg::Splats,
            bunny,
        )?,
        draw(
            dir,
            "upsampled_splats.png",
            &format!("Up-sampled to {} points, as splats", up.points.len()),
            &[&up],
            ModeArg::Splats,
            bunny,
        )?,
    ];
    let (noisy, denoised) = (read(dir, "noisy.ply")?, read(dir, "denoised.ply")?);
    let denoising = vec![draw(
        dir,
        "fandisk_noisy_denoised.png",
        "Fandisk with noise (left) and denoised (right), as meshes",
        &[&noisy, &denoised],
        ModeArg::Mesh,
        frame(&denoised, "denoised.ply")?,
    )?];
    let progressive = progressive(dir)?;
    let pictures = Pictures {
        mls_projection,
        resampling,
        denoising,
        progressive,
        seconds: start.elapsed().as_secs_f64(),
    };
    if !quiet {
        let count = [
            &pictures.mls_projection,
            &pictures.resampling,
            &pictures.denoising,
            &pictures.progressive,
        ]
        .iter()
        .map(|p| p.len())
        .sum::<usize>();
        eprintln!(
            "drew {count} pictures in {:.2} s into {}",
            pictures.seconds,
            dir.display()
        );
    }
    Ok(pictures)
}
