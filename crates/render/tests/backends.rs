//! The wgpu back-end draws the frames the software rasteriser draws (feature `gpu`): the
//! bundled bunny in every tree mode and with the environment map, and the fandisk mesh flat
//! and Gouraud shaded, from three views each, compared by PSNR.
//!
//! Where no adapter exists (no Vulkan driver), the test says so and passes, unless
//! `PSS_REQUIRE_GPU=1` (set by `.ci/run`, which installs Mesa's lavapipe) makes that a
//! failure.
#![cfg(feature = "gpu")]

#[path = "../../../tests/support/psnr.rs"]
mod psnr;
use psnr::psnr;

use std::path::PathBuf;

use glam::Vec3;
use pss_render::gpu::{AdapterChoice, GpuRasteriser};
use pss_render::{
    BuildOptions, Camera, Lighting, Mode, RenderError, RenderSettings, SoftwareRasteriser,
    SurfaceTree, TriangleMesh, View, render_mesh, render_tree,
};

fn bundled(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(name)
}

fn gpu() -> Option<GpuRasteriser> {
    match GpuRasteriser::new(AdapterChoice::Any) {
        Ok(g) => {
            eprintln!("GPU back-end on {}", g.adapter_name());
            Some(g)
        }
        Err(e @ RenderError::NoAdapter(_))
            if !std::env::var("PSS_REQUIRE_GPU").is_ok_and(|v| v == "1") =>
        {
            eprintln!("SKIPPED: the wgpu back-end test, {e}");
            None
        }
        Err(e) => panic!("{e}"),
    }
}

/// The three views: front, side and above, at 256 × 256.
fn views(min: Vec3, max: Vec3) -> Vec<View> {
    [(0.0, 15.0), (90.0, 10.0), (200.0, 50.0)]
        .iter()
        .map(|&(azimuth, elevation)| {
            View::new(
                Camera::fit_box(min, max, azimuth, elevation, 1.0).unwrap(),
                256,
                256,
            )
            .unwrap()
        })
        .collect()
}

/// The two back-ends agree to 44.8–67.7 dB over these modes and views on lavapipe (the
/// differences are edge pixels and the interpolation of normals and colours, see the module
/// docs of `pss_render::gpu`; the patch-id colours' hard edges are the lowest). A
/// disagreement of substance (a flipped axis, a lost light, a wrong depth order, a view
/// off by a few degrees) costs far more than the 5 dB of margin kept here.
const MIN_PSNR: f64 = 40.0;

#[test]
fn both_back_ends_draw_the_bunny_alike_in_every_mode() {
    let Some(mut gpu) = gpu() else { return };
    let points = pss_io::read::<f64>(&bundled("bunny.ply"))
        .unwrap()
        .model
        .points;
    let tree = SurfaceTree::build(&points, &BuildOptions::default()).unwrap();
    let (min, max) = tree.bounds;
    let environment = RenderSettings {
        lighting: Lighting {
            environment: true,
            ..Lighting::default()
        },
        ..RenderSettings::default()
    };
    let cases = [
        (Mode::Patches, RenderSettings::default()),
        (Mode::Splats, RenderSettings::default()),
        (Mode::Points, RenderSettings::default()),
        (Mode::PatchIds, RenderSettings::default()),
        (Mode::Curvature, RenderSettings::default()),
        (Mode::Patches, environment),
    ];
    for (v, view) in views(min, max).iter().enumerate() {
        for (mode, settings) in &cases {
            let (soft, _) = render_tree(
                &tree,
                view,
                *mode,
                settings,
                &mut SoftwareRasteriser::default(),
            )
            .unwrap();
            let (hard, _) = render_tree(&tree, view, *mode, settings, &mut gpu).unwrap();
            let p = psnr(soft.as_raw(), hard.as_raw());
            eprintln!(
                "view {v} {:?}{}: {p:.2} dB",
                mode,
                if settings.lighting.environment {
                    " (environment)"
                } else {
                    ""
                }
            );
            assert!(p >= MIN_PSNR, "view {v}, {mode:?}: {p:.2} dB");
        }
    }
}

#[test]
fn both_back_ends_draw_a_mesh_alike() {
    let Some(mut gpu) = gpu() else { return };
    let model = pss_io::read::<f64>(&bundled("fandisk.off")).unwrap().model;
    let mesh = TriangleMesh::new(model.points.positions(), &model.faces).unwrap();
    let (min, max) = mesh.positions.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(a, b), &p| (a.min(p), b.max(p)),
    );
    for view in views(min, max) {
        for flat in [false, true] {
            let settings = RenderSettings {
                flat_mesh: flat,
                ..RenderSettings::default()
            };
            let soft =
                render_mesh(&mesh, &view, &settings, &mut SoftwareRasteriser::default()).unwrap();
            let hard = render_mesh(&mesh, &view, &settings, &mut gpu).unwrap();
            let p = psnr(soft.as_raw(), hard.as_raw());
            eprintln!("mesh flat={flat}: {p:.2} dB");
            assert!(p >= MIN_PSNR, "flat={flat}: {p:.2} dB");
        }
    }
}

/// The GPU's image does not depend on what it drew before: the same frame twice, with
/// another frame of another size between, gives the same bits.
#[test]
fn the_gpu_back_end_repeats_itself() {
    let Some(mut gpu) = gpu() else { return };
    let points = pss_io::read::<f64>(&bundled("bunny.ply"))
        .unwrap()
        .model
        .points;
    let tree = SurfaceTree::build(&points, &BuildOptions::default()).unwrap();
    let (min, max) = tree.bounds;
    let view = views(min, max)[0];
    let other = View::new(view.camera, 100, 60).unwrap();
    let settings = RenderSettings::default();
    let (first, _) = render_tree(&tree, &view, Mode::Patches, &settings, &mut gpu).unwrap();
    let (small, _) = render_tree(&tree, &other, Mode::Splats, &settings, &mut gpu).unwrap();
    assert_eq!(small.dimensions(), (100, 60));
    let (again, _) = render_tree(&tree, &view, Mode::Patches, &settings, &mut gpu).unwrap();
    assert!(first == again);
}
