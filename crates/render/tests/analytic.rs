//! Analytic tests of the whole renderer: a sphere covers the disc it should, the nearer
//! of two surfaces wins, and the image is the same bits at one and two threads.

use glam::Vec3;
use pss_core::{Point3, PointCloud, Polygons};
use pss_render::{
    Backend, BuildOptions, Camera, Lighting, Mode, Primitive, RenderFrame, RenderSettings,
    RgbImage, SoftwareRasteriser, SurfaceTree, TriangleMesh, View, render_mesh, render_tree,
};

/// `n` points on a sphere of radius `r` about the origin (a Fibonacci lattice).
fn sphere(n: usize, r: f64) -> PointCloud<f64> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let points = (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let s = (1.0 - y * y).sqrt();
            let t = golden * i as f64;
            Point3::new(r * s * t.cos(), r * y, r * s * t.sin())
        })
        .collect();
    PointCloud::new(points).unwrap()
}

fn is_background(p: &image::Rgb<u8>) -> bool {
    p.0 == [255, 255, 255]
}

/// The sphere of radius R seen from distance D covers the disc of angular radius
/// asin(R/D): radius f·tan(asin(R/D)) pixels about the image centre.
#[test]
fn a_sphere_in_patches_mode_covers_its_disc() {
    let tree = SurfaceTree::build(&sphere(3000, 1.0), &BuildOptions::default()).unwrap();
    let camera = Camera::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y, 40.0).unwrap();
    let view = View::new(camera, 200, 200).unwrap();
    let settings = RenderSettings::default();
    for mode in [Mode::Patches, Mode::Splats, Mode::PatchIds, Mode::Curvature] {
        let (image, stats) = render_tree(
            &tree,
            &view,
            mode,
            &settings,
            &mut SoftwareRasteriser::default(),
        )
        .unwrap();
        let radius = view.focal * (1f32 / 4.0).asin().tan();
        let (mut inside_missed, mut outside_hit, mut inside) = (0, 0, 0);
        for (x, y, p) in image.enumerate_pixels() {
            let d = ((x as f32 + 0.5 - 100.0).powi(2) + (y as f32 + 0.5 - 100.0).powi(2)).sqrt();
            // One pixel of tolerance at the silhouette: pixel centres against a smooth edge.
            if d < radius - 1.0 {
                inside += 1;
                inside_missed += usize::from(is_background(p));
            } else if d > radius + 1.0 {
                outside_hit += usize::from(!is_background(p));
            }
        }
        // Patches: no holes at all, and hardly anything outside (patch polynomials extend a
        // little past the sphere at the silhouette). Splats are flat discs: they overhang.
        let (max_missed, max_outside) = match mode {
            Mode::Splats => (0, 600),
            _ => (0, 60),
        };
        assert!(
            inside_missed <= max_missed,
            "{mode:?}: {inside_missed} of {inside} missed"
        );
        assert!(
            outside_hit <= max_outside,
            "{mode:?}: {outside_hit} pixels outside"
        );
        // Back-face culling removes roughly the far half of the leaves.
        assert!(stats.backface_culled > 0, "{stats:?}");
        assert!(stats.leaves_drawn < 2000, "{stats:?}");
    }
}

/// Two triangles at different depths, drawn in either order: the nearer is seen.
#[test]
fn the_nearer_surface_wins_in_either_order() {
    let square = |z: f64| {
        vec![
            Point3::new(-1.0, -1.0, z),
            Point3::new(1.0, -1.0, z),
            Point3::new(1.0, 1.0, z),
            Point3::new(-1.0, 1.0, z),
        ]
    };
    let camera = Camera::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 40.0).unwrap();
    let view = View::new(camera, 64, 64).unwrap();
    let mut polys = Polygons::new();
    polys.push(&[0, 1, 2, 3]);
    let near = TriangleMesh::new(&square(0.5), &polys).unwrap();
    let far = TriangleMesh::new(&square(-0.5), &polys).unwrap();
    let lighting = Lighting::default();
    let red = Primitive::Point {
        position: Vec3::new(0.0, 0.0, -0.5),
        normal: Vec3::Z,
        color: [1.0, 0.0, 0.0],
        size: 20.0,
    };
    let blue = Primitive::Point {
        position: Vec3::new(0.0, 0.0, 0.5),
        normal: Vec3::Z,
        color: [0.0, 0.0, 1.0],
        size: 20.0,
    };
    for order in [[red.clone(), blue.clone()], [blue.clone(), red.clone()]] {
        let image = SoftwareRasteriser::default()
            .draw(&RenderFrame {
                view: &view,
                lighting: &lighting,
                primitives: &order,
            })
            .unwrap();
        // Blue albedo plus the white highlight: blue dominates, red is only the highlight.
        let p = image.get_pixel(32, 32).0;
        assert!(p[2] == 255 && p[0] == p[1] && p[0] < 200, "{p:?}");
    }
    // The same with meshes: the near square is drawn in the base colour, and covers the
    // far one whichever comes first; its projected side is larger.
    let both = [
        pss_render::mesh_primitives(&far, false),
        pss_render::mesh_primitives(&near, true),
    ]
    .concat();
    let image = SoftwareRasteriser::default()
        .draw(&RenderFrame {
            view: &view,
            lighting: &lighting,
            primitives: &both,
        })
        .unwrap();
    let flat = RenderSettings {
        flat_mesh: true,
        ..RenderSettings::default()
    };
    let alone = render_mesh(&near, &view, &flat, &mut SoftwareRasteriser::default()).unwrap();
    let differing: Vec<_> = image
        .enumerate_pixels()
        .filter(|(x, y, p)| *p != alone.get_pixel(*x, *y))
        .map(|(x, y, p)| (x, y, p.0, alone.get_pixel(x, y).0))
        .take(5)
        .collect();
    assert!(differing.is_empty(), "{differing:?}");
}

/// The same image bits at one and at two threads, and with other band heights.
#[test]
fn images_are_the_same_bits_at_any_thread_count() {
    let tree = SurfaceTree::build(&sphere(2000, 1.0), &BuildOptions::default()).unwrap();
    let camera = Camera::orbit(Vec3::ZERO, 3.5, 30.0, 20.0, 40.0).unwrap();
    let view = View::new(camera, 160, 120).unwrap();
    let settings = RenderSettings {
        lighting: Lighting {
            environment: true,
            ..Lighting::default()
        },
        ..RenderSettings::default()
    };
    let render = |threads: usize, rows: u32, mode: Mode| -> RgbImage {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                render_tree(
                    &tree,
                    &view,
                    mode,
                    &settings,
                    &mut SoftwareRasteriser { band_rows: rows },
                )
                .unwrap()
                .0
            })
    };
    for mode in [Mode::Patches, Mode::Splats, Mode::Points] {
        let one = render(1, 8, mode);
        assert_eq!(one, render(2, 8, mode), "{mode:?}");
        assert_eq!(one, render(2, 3, mode), "{mode:?}");
        assert!(one.pixels().any(|p| !is_background(p)));
    }
}

#[test]
fn user_errors_are_errors() {
    let tree = SurfaceTree::build(&sphere(200, 1.0), &BuildOptions::default()).unwrap();
    let camera = Camera::orbit(Vec3::ZERO, 3.5, 0.0, 0.0, 40.0).unwrap();
    let view = View::new(camera, 16, 16).unwrap();
    assert!(
        render_tree(
            &tree,
            &view,
            Mode::Mesh,
            &RenderSettings::default(),
            &mut SoftwareRasteriser::default()
        )
        .is_err()
    );
    assert!(
        SoftwareRasteriser { band_rows: 0 }
            .draw(&RenderFrame {
                view: &view,
                lighting: &Lighting::default(),
                primitives: &[],
            })
            .is_err()
    );
    assert!(
        PointCloud::new(vec![Point3::new(f64::NAN, 0.0, 0.0)]).is_err()
            || SurfaceTree::build(
                &PointCloud::new(vec![Point3::new(f64::NAN, 0.0, 0.0)]).unwrap(),
                &BuildOptions::default()
            )
            .is_err()
    );
}
