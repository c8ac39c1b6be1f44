//! The level-of-detail cut at work: time per frame against the points a frame draws, as the
//! camera moves away from the model, on the software back-end and (built with
//! `--features gpu`) on wgpu (issue 16's performance figures).
//!
//! ```text
//! cargo run --release -p pss-render --example lod -- INPUT [SIZE] [BACKEND] [CSV]
//! cargo run --release -p pss-render --features gpu --example lod -- torus:4000000 512 gpu
//! ```
//!
//! INPUT is any file pss-io reads (a `.conf` scan set included) or `torus:N`, N points of a
//! bumpy torus (major radius 1, minor 0.35, a relief of 2% of the minor radius; a
//! deterministic golden-angle lattice). SIZE defaults to 512, BACKEND to `software` (a
//! comma-separated list, such as `software,gpu`, measures each on the one tree). For
//! each camera distance (multiples of the default view's, [`Camera::fit_box`]) it draws the
//! patches mode once untimed, so the pyramid levels are cached, then three frames timed,
//! and prints one row: distance, leaves drawn, sub-pixel nodes drawn as points (the cut),
//! patch triangles, and milliseconds a frame, split into the traversal and the draw. On
//! wgpu, the geometry column is how much of the draw is the CPU building the vertex and
//! index arrays (timed on a second build of them, which the frame time leaves out). CSV, if
//! given, receives the rows.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use pss_core::{Point3, PointCloud};
use pss_render::{
    Backend, BuildOptions, Camera, Mode, RenderFrame, RenderSettings, SoftwareRasteriser,
    SurfaceTree, TraversalOptions, View, traverse,
};

/// N points of the bumpy torus.
fn torus(n: usize) -> PointCloud<f64> {
    let (major, minor) = (1.0f64, 0.35f64);
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let points = (0..n)
        .map(|i| {
            // u around the ring in order, v round the tube by the golden angle: an even
            // lattice on the (u, v) square, denser on the inside where the torus is smaller
            // (about 2.2× at these radii).
            let u = std::f64::consts::TAU * (i as f64 + 0.5) / n as f64;
            let v = golden * i as f64;
            let bump = 0.02 * minor * (7.0 * u).sin() * (5.0 * v).cos();
            let r = minor + bump;
            Point3::new(
                (major + r * v.cos()) * u.cos(),
                r * v.sin(),
                (major + r * v.cos()) * u.sin(),
            )
        })
        .collect();
    PointCloud::new(points).expect("a torus has points")
}

fn backend(name: &str) -> Result<Box<dyn Backend>, Box<dyn std::error::Error>> {
    match name {
        "software" => Ok(Box::new(SoftwareRasteriser::default())),
        #[cfg(feature = "gpu")]
        "gpu" => {
            let gpu = pss_render::gpu::GpuRasteriser::new(pss_render::gpu::AdapterChoice::Any)?;
            println!("wgpu on {}", gpu.adapter_name());
            Ok(Box::new(gpu))
        }
        other => Err(format!("back-end {other:?}: software, or gpu with --features gpu").into()),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let input = args
        .next()
        .ok_or("usage: lod INPUT [SIZE] [BACKEND] [CSV]")?;
    let size: u32 = args.next().map_or(Ok(512), |s| s.parse())?;
    let backend_names = args.next().unwrap_or_else(|| "software".into());
    let csv = args.next().map(PathBuf::from);
    let cloud = match input.strip_prefix("torus:") {
        Some(n) => torus(n.parse()?),
        None => {
            pss_io::read::<f64>(std::path::Path::new(&input))?
                .model
                .points
        }
    };
    let start = Instant::now();
    let tree = SurfaceTree::build(&cloud, &BuildOptions::default())?;
    println!(
        "{input}: {} points, {} leaves; build {:.1} s, tree {:.1} MB; {size}x{size}, {} threads",
        cloud.len(),
        tree.leaves.len(),
        start.elapsed().as_secs_f64(),
        tree.heap_bytes() as f64 / 1e6,
        rayon::current_num_threads()
    );
    drop(cloud);
    let (min, max) = tree.bounds;
    let settings = RenderSettings::default();
    let options = TraversalOptions {
        mode: Mode::Patches,
        base_color: settings.lighting.base_color,
        point_size: settings.point_size,
        backface_culling: true,
    };
    let mut rows = vec![
        "backend,distance,leaves,subpixel,triangles,traverse_ms,draw_ms,frame_ms,geometry_ms"
            .to_string(),
    ];
    for backend_name in backend_names.split(',') {
        let mut backend = backend(backend_name)?;
        println!(
            "distance  leaves drawn  sub-pixel points  patch triangles  traverse ms  draw ms  frame ms"
        );
        for distance in [0.5f32, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0, 8.0, 16.0, 32.0] {
            let view = View::new(Camera::fit_box(min, max, 30.0, 20.0, distance)?, size, size)?;
            let draw = |backend: &mut dyn Backend| -> Result<_, Box<dyn std::error::Error>> {
                let t = Instant::now();
                let (primitives, stats) = traverse(&tree, &view, &options);
                let traversed = t.elapsed().as_secs_f64();
                let frame = RenderFrame {
                    view: &view,
                    lighting: &settings.lighting,
                    primitives: &primitives,
                };
                // On wgpu, the CPU's share of the draw: the vertex and index arrays.
                let g = Instant::now();
                if backend_name == "gpu" {
                    #[cfg(feature = "gpu")]
                    std::hint::black_box(pss_render::gpu::geometry::build(&frame));
                }
                let geometry = g.elapsed().as_secs_f64();
                backend.draw(&frame)?;
                Ok((
                    stats,
                    traversed,
                    t.elapsed().as_secs_f64() - geometry,
                    geometry,
                ))
            };
            draw(backend.as_mut())?;
            let (mut traverse_s, mut frame_s, mut geometry_s) = (0.0, 0.0, 0.0);
            let mut stats = Default::default();
            const TIMED: usize = 3;
            for _ in 0..TIMED {
                let (s, t, f, g) = draw(backend.as_mut())?;
                (stats, traverse_s, frame_s, geometry_s) =
                    (s, traverse_s + t, frame_s + f, geometry_s + g);
            }
            let stats: pss_render::Stats = stats;
            let ms = |s: f64| 1e3 * s / TIMED as f64;
            println!(
                "{distance:>8}  {:>12}  {:>16}  {:>15}  {:>11.1}  {:>7.1}  {:>8.1}  {:>21.1}",
                stats.leaves_drawn,
                stats.subpixel,
                stats.patch_triangles,
                ms(traverse_s),
                ms(frame_s - traverse_s),
                ms(frame_s),
                ms(geometry_s)
            );
            rows.push(format!(
                "{backend_name},{distance},{},{},{},{:.2},{:.2},{:.2},{:.2}",
                stats.leaves_drawn,
                stats.subpixel,
                stats.patch_triangles,
                ms(traverse_s),
                ms(frame_s - traverse_s),
                ms(frame_s),
                ms(geometry_s)
            ));
        }
    }
    if let Some(path) = csv {
        let mut f = std::fs::File::create(&path)?;
        writeln!(f, "{}", rows.join("\n"))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
