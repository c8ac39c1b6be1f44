//! `pss render IN -o OUT.png`: draws a point set (or a mesh) with the thesis's renderer
//! (section 2.5, crate pss-render) on the software back-end, from the default camera of
//! the input's bounding box or from `--camera`, optionally as a turntable. Also
//! [`picture`], for the demo's pictures.

use std::path::{Path, PathBuf};
use std::time::Instant;

use pss_core::PointCloud;
use pss_io::Model;
use pss_render::glam::Vec3;
use pss_render::{
    Backend, BuildOptions, Camera, Light, Lighting, Mode, RenderSettings, RgbImage,
    SoftwareRasteriser, Solver, SurfaceTree, TriangleMesh, View, render_mesh, render_tree,
    write_gif, write_png,
};

use super::mls_params::with_threads;
use super::progress;
use super::surface_args::{Domain, SurfaceArgs};

/// The modes of `pss render` (pss-render's [`Mode`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ModeArg {
    /// Polynomial patches, the thesis's renderer (2.5.2, Figure 2.11 d).
    Patches,
    /// Normal-oriented discs of each patch's extent (Figure 2.11 b).
    Splats,
    /// The points themselves (Figure 2.11 a).
    Points,
    /// The input's faces, Gouraud (or with --flat, flat) shaded (Figure 2.11 c).
    Mesh,
    /// Patches, each in its own colour (Figure 2.11 e, f).
    PatchIds,
    /// Patches coloured by MLS mean curvature: red convex, blue concave.
    Curvature,
    /// Patches coloured by the per-point scalar named by --scalar.
    Error,
}

impl ModeArg {
    pub(super) fn mode(self) -> Mode {
        match self {
            ModeArg::Patches => Mode::Patches,
            ModeArg::Splats => Mode::Splats,
            ModeArg::Points => Mode::Points,
            ModeArg::Mesh => Mode::Mesh,
            ModeArg::PatchIds => Mode::PatchIds,
            ModeArg::Curvature => Mode::Curvature,
            ModeArg::Error => Mode::Error,
        }
    }
}

/// Arguments of `pss render`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// The points or mesh to draw (any format `pss info` reads).
    pub input: PathBuf,
    /// The image to write: a PNG; with --turntable, a .gif animation or numbered PNGs
    /// (NAME_000.png, NAME_001.png, ...).
    #[arg(short, long)]
    pub output: PathBuf,
    /// What to draw.
    #[arg(long, value_enum, default_value_t = ModeArg::Patches)]
    pub mode: ModeArg,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "512x512", value_parser = parse_size)]
    pub size: (u32, u32),
    /// AZIMUTH,ELEVATION[,DISTANCE]: degrees about the y axis (0 looks from +z) and above
    /// the x-z plane, and the distance as a multiple of the default, at which the bounding
    /// sphere of the input's bounding box just fills the 30° field. Default: 0,15,1.
    #[arg(long, value_parser = parse_camera, allow_hyphen_values = true)]
    pub camera: Option<(f32, f32, f32)>,
    /// Write N frames turning once about the y axis, starting at the camera's azimuth.
    #[arg(long, value_name = "N")]
    pub turntable: Option<u32>,
    /// For --mode error: the per-point scalar to colour by (a vertex property of the input).
    #[arg(long, value_name = "NAME")]
    pub scalar: Option<String>,
    /// Reflect a procedural environment (thesis Figure 2.12) to show normal continuity.
    #[arg(long)]
    pub environment: bool,
    /// A directional light from X,Y,Z (world coordinates) instead of the headlight.
    #[arg(long, value_parser = parse_vector, allow_hyphen_values = true)]
    pub light: Option<(f32, f32, f32)>,
    /// Flat shading for --mode mesh.
    #[arg(long)]
    pub flat: bool,
    /// Side of a point in --mode points, in pixels.
    #[arg(long, default_value_t = 2.0)]
    pub point_size: f32,
    /// Worker threads (default: one per core). The image is the same at any count.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Who draws: the software rasteriser, or wgpu (a GPU, or Mesa's lavapipe; needs a pss
    /// built with `--features gpu`).
    #[arg(long, value_enum, default_value_t = BackendArg::Software)]
    pub backend: BackendArg,
    // The surface of the patches (the Gaussian weight; the thesis's or the fixed plane).
    #[command(flatten)]
    pub surface: SurfaceArgs,
}

/// The back-ends of `pss render`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendArg {
    /// The multi-threaded software rasteriser: deterministic, on any machine.
    Software,
    /// wgpu: Vulkan, Metal or DX12 (feature `gpu`).
    Gpu,
}

/// The back-end that `choice` names.
fn backend(choice: BackendArg, quiet: bool) -> Result<Box<dyn Backend + Send>, String> {
    match choice {
        BackendArg::Software => Ok(Box::new(SoftwareRasteriser::default())),
        #[cfg(feature = "gpu")]
        BackendArg::Gpu => {
            let gpu = pss_render::gpu::GpuRasteriser::new(pss_render::gpu::AdapterChoice::Any)
                .map_err(|e| e.to_string())?;
            if !quiet {
                eprintln!("drawing on {}", gpu.adapter_name());
            }
            Ok(Box::new(gpu))
        }
        #[cfg(not(feature = "gpu"))]
        BackendArg::Gpu => {
            let _ = quiet;
            Err(
                "--backend gpu: this pss was built without the `gpu` feature \
                 (cargo install --path . --features gpu)"
                    .into(),
            )
        }
    }
}

pub(super) fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("size {s:?} is not WIDTHxHEIGHT"))?;
    let side = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|n| (1..=16384).contains(n))
            .ok_or_else(|| format!("size {s:?}: each side must be 1 to 16384 pixels"))
    };
    Ok((side(w)?, side(h)?))
}

fn numbers(s: &str, what: &str) -> Result<Vec<f32>, String> {
    s.split(',')
        .map(|v| {
            v.trim()
                .parse::<f32>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("{what} {s:?}: {v:?} is not a finite number"))
        })
        .collect()
}

fn parse_camera(s: &str) -> Result<(f32, f32, f32), String> {
    match numbers(s, "camera")?[..] {
        [a, e] => Ok((a, e, 1.0)),
        [a, e, d] => Ok((a, e, d)),
        _ => Err(format!("camera {s:?} is not AZIMUTH,ELEVATION[,DISTANCE]")),
    }
}

fn parse_vector(s: &str) -> Result<(f32, f32, f32), String> {
    match numbers(s, "light")?[..] {
        [x, y, z] if x != 0.0 || y != 0.0 || z != 0.0 => Ok((x, y, z)),
        _ => Err(format!("light {s:?} is not a non-zero X,Y,Z")),
    }
}

/// What is drawn: the tree of the points, or the mesh.
pub(super) enum Drawable {
    Tree(Box<SurfaceTree>),
    Mesh(TriangleMesh),
}

/// The model's drawable for `mode`: the mesh of its faces, or the sphere tree of its
/// points' MLS surface (`surface`, refused where [`SurfaceArgs::check_renderer`] says),
/// coloured in --mode error by its scalar `scalar`.
pub(super) fn drawable(
    model: &Model<f64>,
    mode: Mode,
    surface: &SurfaceArgs,
    scalar: Option<&str>,
    quiet: bool,
) -> Result<Drawable, String> {
    if mode == Mode::Mesh {
        if model.faces.is_empty() {
            return Err("--mode mesh needs faces, and the input has none".into());
        }
        return TriangleMesh::new(model.points.positions(), &model.faces)
            .map(Drawable::Mesh)
            .map_err(|e| e.to_string());
    }
    let scalar = match (mode, scalar) {
        (Mode::Error, None) => {
            return Err(format!(
                "--mode error needs --scalar NAME; the input has: {}",
                scalar_names(&model.points)
            ));
        }
        (_, Some(name)) => Some(
            model
                .points
                .scalar(name)
                .ok_or_else(|| {
                    format!(
                        "the input has no scalar {name:?}; it has: {}",
                        scalar_names(&model.points)
                    )
                })?
                .to_vec(),
        ),
        (_, None) => None,
    };
    surface.check_renderer()?;
    let solver = match surface.domain {
        Domain::Thesis => Solver::Thesis,
        Domain::Fixed => Solver::Fixed,
        Domain::Pca => return Err("--domain pca: the renderer has no PCA plane".into()),
    };
    let start = Instant::now();
    let options = BuildOptions {
        h: Some(surface.scale_of(model.points.positions(), None, quiet)?.h),
        degree: surface.degree.into(),
        solver,
        scalar,
        ..BuildOptions::default()
    };
    let tree = SurfaceTree::build(&model.points, &options).map_err(|e| e.to_string())?;
    if !quiet {
        eprintln!(
            "built the sphere tree of {} patches in {:.2} s (h = {:.6}; {} projections failed)",
            tree.leaves.len(),
            start.elapsed().as_secs_f64(),
            tree.h,
            tree.failed
        );
    }
    Ok(Drawable::Tree(Box::new(tree)))
}

fn scalar_names(points: &PointCloud<f64>) -> String {
    let names: Vec<&str> = points.scalars().iter().map(|s| s.name.as_str()).collect();
    if names.is_empty() {
        "no scalars".into()
    } else {
        names.join(", ")
    }
}

/// Renders one frame of the drawable on `backend`.
fn frame(
    drawable: &Drawable,
    view: &View,
    mode: Mode,
    settings: &RenderSettings,
    backend: &mut dyn Backend,
) -> Result<RgbImage, String> {
    match drawable {
        Drawable::Tree(tree) => render_tree(tree, view, mode, settings, backend).map(|(i, _)| i),
        Drawable::Mesh(mesh) => render_mesh(mesh, view, settings, backend),
    }
    .map_err(|e| e.to_string())
}

/// The path of turntable frame `k` of `n` for `output`: NAME_007.png.
fn frame_path(output: &Path, k: u32, n: u32) -> PathBuf {
    let stem = output
        .file_stem()
        .map_or_else(|| "frame".into(), |s| s.to_string_lossy().into_owned());
    let digits = (n.max(2) - 1).to_string().len().max(3);
    output.with_file_name(format!("{stem}_{k:0digits$}.png"))
}

/// `pss render`.
pub fn run(args: &RenderArgs, quiet: bool) -> Result<(), String> {
    if !(args.point_size >= 1.0 && args.point_size <= 64.0) {
        return Err(format!(
            "--point-size must be 1 to 64 pixels, not {}",
            args.point_size
        ));
    }
    if args.turntable == Some(0) {
        return Err("--turntable needs at least 1 frame".into());
    }
    args.surface.check_renderer()?;
    check_output(&args.output, args.turntable.is_some())?;
    let loaded = progress::read::<f64>(&args.input, quiet).map_err(|e| e.to_string())?;
    let mut model = loaded.model;
    centre(&mut model.points)?;
    let (min, max) = frame_of(&model.points)
        .ok_or_else(|| format!("{}: no points to render", args.input.display()))?;
    let mode = args.mode.mode();
    let (azimuth, elevation, distance) = args.camera.unwrap_or((0.0, 15.0, 1.0));
    let settings = RenderSettings {
        lighting: Lighting {
            light: args.light.map_or(Light::Headlight, |(x, y, z)| {
                Light::Directional(Vec3::new(x, y, z))
            }),
            environment: args.environment,
            ..Lighting::default()
        },
        point_size: args.point_size,
        flat_mesh: args.flat,
        ..RenderSettings::default()
    };
    let (width, height) = args.size;
    let view_at = |azimuth: f32| -> Result<View, String> {
        let camera = Camera::fit_box(min, max, azimuth, elevation, distance)
            .map_err(|e| format!("--camera: {e}"))?;
        View::new(camera, width, height).map_err(|e| e.to_string())
    };
    // A bad camera or a missing back-end is said before the tree is built.
    view_at(azimuth)?;
    let mut backend = backend(args.backend, quiet)?;
    with_threads(args.threads, || {
        let drawable = drawable(&model, mode, &args.surface, args.scalar.as_deref(), quiet)?;
        let start = Instant::now();
        let Some(n) = args.turntable else {
            let image = frame(
                &drawable,
                &view_at(azimuth)?,
                mode,
                &settings,
                backend.as_mut(),
            )?;
            write_png(&image, &args.output).map_err(|e| e.to_string())?;
            if !quiet {
                eprintln!(
                    "rendered {} ({width}x{height}, {}) in {:.2} s; wrote {}",
                    args.input.display(),
                    mode.name(),
                    start.elapsed().as_secs_f64(),
                    args.output.display()
                );
            }
            return Ok(());
        };
        let gif = args
            .output
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("gif"));
        let mut frames = Vec::new();
        for k in 0..n {
            let image = frame(
                &drawable,
                &view_at(azimuth + 360.0 * k as f32 / n as f32)?,
                mode,
                &settings,
                backend.as_mut(),
            )?;
            if gif {
                frames.push(image);
            } else {
                write_png(&image, &frame_path(&args.output, k, n)).map_err(|e| e.to_string())?;
            }
        }
        if gif {
            write_gif(&frames, &args.output, 80).map_err(|e| e.to_string())?;
        }
        if !quiet {
            let what = if gif {
                args.output.display().to_string()
            } else {
                format!(
                    "{} to {}",
                    frame_path(&args.output, 0, n).display(),
                    frame_path(&args.output, n - 1, n).display()
                )
            };
            eprintln!(
                "rendered {n} turntable frames ({width}x{height}, {}) in {:.2} s; wrote {what}",
                mode.name(),
                start.elapsed().as_secs_f64()
            );
        }
        Ok(())
    })
}

/// Checks, before any work, that the image (or the turntable's frames) can be written at
/// `output`: a `.png` (or, with `--turntable`, a `.gif` or `.png` name for the frames),
/// not a folder, in a folder that exists and where a file can be created.
fn check_output(output: &Path, turntable: bool) -> Result<(), String> {
    let ext = output
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("png") => {}
        Some("gif") if turntable => {}
        Some("gif") => {
            return Err(format!(
                "{}: a GIF is written for --turntable only; name a .png for one image",
                output.display()
            ));
        }
        _ => {
            return Err(format!(
                "{}: cannot tell the image format from the file's extension (png, or gif with --turntable)",
                output.display()
            ));
        }
    }
    // The frames of a PNG turntable go beside `output`, in its folder: the same check.
    pss_io::check_folder(output).map_err(|e| e.to_string())
}

/// Moves `points` so that the centre of their bounding box is the origin. The renderer
/// works in f32 (glam), whose spacing at survey coordinates (1e7) is a whole unit: drawn
/// where they lie, far models come out as a few blurred dots. Since the default camera is
/// fitted to the bounding box, and the light follows the camera or a direction, the moved
/// model draws the same image.
pub(crate) fn centre(points: &mut PointCloud<f64>) -> Result<(), String> {
    let Some(b) = points.bounding_box() else {
        return Ok(());
    };
    let c = b.min + (b.max - b.min) * 0.5;
    let moved: Vec<_> = points.positions().iter().map(|p| p - c.coords).collect();
    points.set_positions(moved).map_err(|e| e.to_string())
}

/// The box `(min, max)` of `points`, whose default camera ([`Camera::fit_box`]) frames
/// them; `None` for no points.
pub fn frame_of(points: &PointCloud<f64>) -> Option<(Vec3, Vec3)> {
    let bounds = points.bounding_box()?;
    let f = |p: &pss_core::Point3<f64>| Vec3::new(p.x as f32, p.y as f32, p.z as f32);
    Some((f(&bounds.min), f(&bounds.max)))
}

/// Draws `model` as `pss render --mode MODE --size WxH` does with its other defaults (the
/// software back-end of section 2.5, the headlight, h from the data, degree 2), but from
/// the default camera of the box `frame` (from [`frame_of`]), so that several models (a
/// model before and after a stage, or the levels of a progressive set) are seen from the
/// same camera. For the demo's pictures.
pub fn picture(
    model: &Model<f64>,
    mode: ModeArg,
    (width, height): (u32, u32),
    (min, max): (Vec3, Vec3),
) -> Result<RgbImage, String> {
    let camera = Camera::fit_box(min, max, 0.0, 15.0, 1.0).map_err(|e| e.to_string())?;
    let view = View::new(camera, width, height).map_err(|e| e.to_string())?;
    let drawable = drawable(model, mode.mode(), &SurfaceArgs::default(), None, true)?;
    frame(
        &drawable,
        &view,
        mode.mode(),
        &RenderSettings::default(),
        &mut SoftwareRasteriser::default(),
    )
}
