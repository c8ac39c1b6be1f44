//! Frames per second of the software back-end, with the hierarchy built beforehand
//! (issue 16's performance figures), and the hierarchy's build time and memory.
//!
//! ```text
//! cargo run --release -p pss-render --example frame_rate -- [INPUT] [SIZE] [FRAMES] [MODE]
//! ```
//!
//! INPUT defaults to the workspace's `data/bunny.ply` (any file pss-io reads, a `.conf`
//! scan set included), SIZE to 512, FRAMES to 36, MODE to `patches`. The camera turns
//! 1° about the model per frame from the default view (so the grid pyramid keeps its
//! levels, as in an interactive session); the first frame, which evaluates the pyramid
//! levels, is timed apart.

use std::path::{Path, PathBuf};
use std::time::Instant;

use pss_render::{
    BuildOptions, Camera, Mode, RenderSettings, SoftwareRasteriser, SurfaceTree, View, render_tree,
};

/// The CPU time this process has used, user and system, in seconds, from Linux's
/// `/proc/self/stat` (at 100 ticks a second); `None` elsewhere. The machine is shared, so
/// the CPU time a frame takes is the steadier figure, and wall time the one a user sees.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name, which is in parentheses: utime and stime are the 12th
    // and 13th of them.
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut args = std::env::args().skip(1);
    let input = args
        .next()
        .map_or_else(|| root.join("data/bunny.ply"), PathBuf::from);
    let size: u32 = args.next().map_or(Ok(512), |s| s.parse())?;
    let frames: usize = args.next().map_or(Ok(36), |s| s.parse())?;
    let mode_name = args.next().unwrap_or_else(|| "patches".into());
    let mode = Mode::ALL
        .into_iter()
        .find(|m| m.name() == mode_name)
        .ok_or("unknown mode")?;
    let cloud = pss_io::read::<f64>(&input)?.model.points;
    let start = Instant::now();
    let tree = SurfaceTree::build(&cloud, &BuildOptions::default())?;
    let build = start.elapsed().as_secs_f64();
    let built_bytes = tree.heap_bytes();
    println!(
        "input {} points, {} leaves, {} nodes, depth {}; build {:.2} s; tree {:.1} MB ({} B/point)",
        cloud.len(),
        tree.leaves.len(),
        tree.nodes.len(),
        tree.depth(),
        build,
        built_bytes as f64 / 1e6,
        built_bytes / tree.leaves.len(),
    );
    let (min, max) = tree.bounds;
    let settings = RenderSettings::default();
    let mut backend = SoftwareRasteriser::default();
    let view = |k: usize| -> Result<View, pss_render::RenderError> {
        View::new(Camera::fit_box(min, max, k as f32, 10.0, 1.0)?, size, size)
    };
    let t = Instant::now();
    let (_, first) = render_tree(&tree, &view(0)?, mode, &settings, &mut backend)?;
    let first_s = t.elapsed().as_secs_f64();
    // A second pass over the frames evaluates the levels a turn of FRAMES degrees needs,
    // so that the timed pass measures the steady state.
    for k in 0..frames {
        render_tree(&tree, &view(k)?, mode, &settings, &mut backend)?;
    }
    let cpu = cpu_seconds();
    let t = Instant::now();
    let mut triangles = 0;
    let mut leaves = 0;
    for k in 0..frames {
        let (_, stats) = render_tree(&tree, &view(k)?, mode, &settings, &mut backend)?;
        triangles += stats.patch_triangles;
        leaves += stats.leaves_drawn;
    }
    let seconds = t.elapsed().as_secs_f64();
    let cpu_ms = cpu.zip(cpu_seconds()).map_or("n/a".to_string(), |(a, b)| {
        format!("{:.0}", 1e3 * (b - a) / frames as f64)
    });
    println!(
        "{mode_name} at {size}x{size}, {} threads: first frame {:.3} s ({} leaves drawn, {} culled back-facing); {frames} frames {:.3} s = {:.2} fps, {:.0} ms/frame ({cpu_ms} CPU ms/frame), {} leaves and {} patch triangles a frame; tree with pyramids {:.1} MB",
        rayon::current_num_threads(),
        first_s,
        first.leaves_drawn,
        first.backface_culled,
        seconds,
        frames as f64 / seconds,
        1e3 * seconds / frames as f64,
        leaves / frames,
        triangles / frames,
        tree.heap_bytes() as f64 / 1e6,
    );
    Ok(())
}
