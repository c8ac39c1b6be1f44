//! The README's pictures, after thesis Figure 2.11: the bunny as points, splats and
//! patches side by side, and its patches colour-coded, from the default camera.
//!
//! ```text
//! cargo run --release -p pss-render --example pictures -- [INPUT] [OUT_DIR] [SIZE] [NAME]
//! ```
//!
//! INPUT defaults to the workspace's `data/bunny.ply`, OUT_DIR to `docs/images`, SIZE to
//! 384 pixels a side per picture, NAME (the files' prefix) to `bunny`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use image::{GenericImage, RgbImage};
use pss_render::{
    BuildOptions, Camera, Lighting, Mode, RenderSettings, SoftwareRasteriser, SurfaceTree, View,
    render_tree, write_png,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut args = std::env::args().skip(1);
    let input = args
        .next()
        .map_or_else(|| root.join("data/bunny.ply"), PathBuf::from);
    let out = args
        .next()
        .map_or_else(|| root.join("docs/images"), PathBuf::from);
    let size: u32 = args.next().map_or(Ok(384), |s| s.parse())?;
    let name = args.next().unwrap_or_else(|| "bunny".into());
    std::fs::create_dir_all(&out)?;
    let cloud = pss_io::read::<f64>(&input)?.model.points;
    let start = Instant::now();
    let tree = SurfaceTree::build(&cloud, &BuildOptions::default())?;
    eprintln!(
        "{} leaves in {:.2} s",
        tree.leaves.len(),
        start.elapsed().as_secs_f64()
    );
    let (min, max) = tree.bounds;
    // The bunny fills more of the frame a little closer than the bounding sphere's fit.
    let camera = Camera::fit_box(min, max, 0.0, 10.0, 0.75)?;
    let view = View::new(camera, size, size)?;
    let mut backend = SoftwareRasteriser::default();
    let settings = RenderSettings::default();
    let mut strip = RgbImage::new(3 * size, size);
    for (k, mode) in [Mode::Points, Mode::Splats, Mode::Patches]
        .into_iter()
        .enumerate()
    {
        let (image, stats) = render_tree(&tree, &view, mode, &settings, &mut backend)?;
        eprintln!("{}: {stats:?}", mode.name());
        strip.copy_from(&image, k as u32 * size, 0)?;
    }
    write_png(
        &strip,
        &out.join(format!("{name}_points_splats_patches.png")),
    )?;
    let mut strip = RgbImage::new(2 * size, size);
    let (ids, _) = render_tree(&tree, &view, Mode::PatchIds, &settings, &mut backend)?;
    strip.copy_from(&ids, 0, 0)?;
    let environment = RenderSettings {
        lighting: Lighting {
            environment: true,
            ..Lighting::default()
        },
        ..settings
    };
    let (env, _) = render_tree(&tree, &view, Mode::Patches, &environment, &mut backend)?;
    strip.copy_from(&env, size, 0)?;
    write_png(
        &strip,
        &out.join(format!("{name}_patch_ids_environment.png")),
    )?;
    let (curv, _) = render_tree(&tree, &view, Mode::Curvature, &settings, &mut backend)?;
    write_png(&curv, &out.join(format!("{name}_curvature.png")))?;
    eprintln!("wrote {}", out.display());
    Ok(())
}
