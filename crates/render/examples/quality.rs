//! Image quality of patches against splats (issue 16): the dense Stanford bunny mesh
//! (`bun_zipper.ply`, 35,947 vertices) rendered in `mesh` mode is the reference; the
//! vertices of the sparser `bun_zipper_res2.ply` (8,171 points, no faces used) are rendered
//! as `patches` and as `splats` from the same cameras, and each is compared with the
//! reference by PSNR (RGB, 8-bit) and SSIM (image-compare's MSSIM on the luma).
//!
//! ```text
//! cargo run --release -p pss-render --example quality -- [DATA_DIR] [OUT_DIR]
//! ```
//!
//! DATA_DIR is the folder holding `bun_zipper.ply` and `bun_zipper_res2.ply` (default: the
//! shared data's `bunny/` beside the workspace); OUT_DIR, where the renders are written
//! (default: none written). The cameras are the default orbit cameras of the reference's
//! bounding box ([`Camera::fit_box`]) at four azimuth/elevation pairs, 512 × 512.
//!
//! PSNR is given over the whole image (the usual figure, lifted by the white background
//! that both share) and over the object: the pixels where either image is not background.

use std::path::{Path, PathBuf};

use image::RgbImage;
use pss_render::{
    BuildOptions, Camera, Mode, RenderSettings, SoftwareRasteriser, SurfaceTree, TriangleMesh,
    View, render_mesh, render_tree, write_png,
};

/// The views: (azimuth, elevation) in degrees.
const VIEWS: [(f32, f32); 4] = [(0.0, 15.0), (90.0, 15.0), (200.0, 30.0), (300.0, -10.0)];

/// PSNR in dB of 8-bit RGB, 10·log10(255²/MSE): over every pixel, or with `object_only`
/// over those where either image is not the white background.
fn psnr(a: &RgbImage, b: &RgbImage, object_only: bool) -> f64 {
    let white = [255u8; 3];
    let (mut sum, mut n) = (0.0, 0usize);
    for (p, q) in a.pixels().zip(b.pixels()) {
        if object_only && p.0 == white && q.0 == white {
            continue;
        }
        for k in 0..3 {
            let d = f64::from(p.0[k]) - f64::from(q.0[k]);
            sum += d * d;
        }
        n += 3;
    }
    let mse = sum / n.max(1) as f64;
    if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    }
}

/// SSIM of the luma images.
fn ssim(a: &RgbImage, b: &RgbImage) -> Result<f64, Box<dyn std::error::Error>> {
    let gray = |i: &RgbImage| image::DynamicImage::ImageRgb8(i.clone()).into_luma8();
    Ok(image_compare::gray_similarity_structure(
        &image_compare::Algorithm::MSSIMSimple,
        &gray(a),
        &gray(b),
    )?
    .score)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut args = std::env::args().skip(1);
    let data = args
        .next()
        .map_or_else(|| root.join("../shared/data/bunny"), PathBuf::from);
    let out = args.next().map(PathBuf::from);
    if let Some(out) = &out {
        std::fs::create_dir_all(out)?;
    }
    let dense = pss_io::read::<f64>(&data.join("bun_zipper.ply"))?.model;
    let sparse = pss_io::read::<f64>(&data.join("bun_zipper_res2.ply"))?.model;
    let mesh = TriangleMesh::new(dense.points.positions(), &dense.faces)?;
    // Only the sparse file's vertices: its faces are not used.
    let tree = SurfaceTree::build(&sparse.points, &BuildOptions::default())?;
    println!(
        "reference: {} vertices, {} triangles; test: {} points, h = {:.6}",
        mesh.positions.len(),
        mesh.triangles.len(),
        tree.leaves.len(),
        tree.h
    );
    let (min, max) = mesh.bounds();
    let settings = RenderSettings::default();
    let mut backend = SoftwareRasteriser::default();
    println!("| view (az, el) | mode | PSNR image (dB) | PSNR object (dB) | SSIM |");
    println!("|---|---|---|---|---|");
    let mut margins = Vec::new();
    for (azimuth, elevation) in VIEWS {
        let view = View::new(
            Camera::fit_box(min, max, azimuth, elevation, 1.0)?,
            512,
            512,
        )?;
        let reference = render_mesh(&mesh, &view, &settings, &mut backend)?;
        let mut image_psnr = Vec::new();
        for mode in [Mode::Patches, Mode::Splats] {
            let (image, _) = render_tree(&tree, &view, mode, &settings, &mut backend)?;
            let (p, po, s) = (
                psnr(&image, &reference, false),
                psnr(&image, &reference, true),
                ssim(&image, &reference)?,
            );
            println!(
                "| {azimuth:.0}, {elevation:.0} | {} | {p:.2} | {po:.2} | {s:.4} |",
                mode.name()
            );
            image_psnr.push(p);
            if let Some(out) = &out {
                write_png(
                    &image,
                    &out.join(format!("{}_{azimuth:.0}_{elevation:.0}.png", mode.name())),
                )?;
            }
        }
        if let Some(out) = &out {
            write_png(
                &reference,
                &out.join(format!("mesh_{azimuth:.0}_{elevation:.0}.png")),
            )?;
        }
        margins.push(image_psnr[0] - image_psnr[1]);
    }
    let worst = margins.iter().copied().fold(f64::INFINITY, f64::min);
    println!(
        "patches minus splats, image PSNR: {} dB; smallest {worst:.2} dB (target 2 dB: {})",
        margins
            .iter()
            .map(|m| format!("{m:.2}"))
            .collect::<Vec<_>>()
            .join(", "),
        if worst >= 2.0 { "met" } else { "missed" }
    );
    Ok(())
}
