//! `pss denoise IN -o OUT`: mesh denoising — guided normal filtering by default, the
//! thesis's bilateral filter (chapter 4), bilateral normal filtering, or a baseline — and the
//! point-cloud variant for files without faces. Also the demo's denoising stage.

use std::path::{Path, PathBuf};
use std::time::Instant;

use pss_core::PointCloud;
use pss_core::mesh::HalfEdgeMesh;
use pss_denoise::{
    BilateralDenoiser, BilateralNormals, BilateralParams, CloudDenoiser, CloudParams,
    GuidedNormals, MlsProjection, NoiseParams, NormalFilteringDenoiser, NormalFilteringParams,
    Smoother, Taubin, UniformLaplacian, VertexNormals, add_noise, metrics, pick_parameters,
};
use pss_io::{Model, WriteOptions};
use serde::Serialize;

use super::output;
use super::progress;

/// Which smoother `pss denoise` runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Guided normal filtering (Zhang et al. 2015), then Sun et al.'s vertex update and the
    /// thesis's volume restoration: the default (the best on the tuning set of
    /// BENCHMARKS.md), unless an option of the bilateral filter is given.
    Guided,
    /// Bilateral normal filtering (Zheng et al. 2011), with the same vertex update and
    /// volume restoration.
    BilateralNormals,
    /// The thesis's bilateral filter of section 4.2 (the default when one of its options,
    /// --sigma-c, --sigma-s, --pick, --adaptive, --normals-ring, --normal-sigma,
    /// --filtered-normals or --relax, is given).
    Bilateral,
    /// The uniform Laplacian baseline (λ = 0.5, boundary fixed).
    Laplacian,
    /// Taubin's λ|μ baseline (λ = 0.33, μ = −0.34, boundary fixed).
    Taubin,
    /// Projection onto the MLS surface of the vertices (chapter 2; default radius, degree 2,
    /// the thesis's solver): `--iterations` passes.
    Mls,
}

/// Arguments of `pss denoise`.
#[derive(clap::Args, Debug)]
pub struct DenoiseArgs {
    /// The noisy mesh (or point cloud) to read.
    pub input: PathBuf,
    /// Where to write the result; the format follows the extension.
    #[arg(short, long)]
    pub output: PathBuf,
    /// σ_c, the spatial scale (default: the mean edge length, or --radius with --pick).
    #[arg(long, allow_negative_numbers = true)]
    pub sigma_c: Option<f64>,
    /// σ_s, the offset scale (default: from the data, or from --pick/--radius).
    #[arg(long, allow_negative_numbers = true)]
    pub sigma_s: Option<f64>,
    /// Filtering passes (for the normal filters: normal-filtering steps; for the baselines:
    /// steps, or λ|μ pairs). Default: 10 for the normal filters, 3 for bilateral (10 at most
    /// with --adaptive). At most 1000.
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Pick σ_c and σ_s at this vertex (section 4.2.5): σ_c = --radius, σ_s = the deviation
    /// of the offsets within it.
    #[arg(long, requires = "radius")]
    pub pick: Option<usize>,
    /// The radius of the --pick neighbourhood.
    #[arg(long, allow_negative_numbers = true, requires = "pick")]
    pub radius: Option<f64>,
    /// Normals from the k-ring's faces (1 for the 1-ring; 2 or more for very noisy data).
    /// Default: 1 (with --adaptive too).
    #[arg(long)]
    pub normals_ring: Option<usize>,
    /// Take each vertex normal as the mode of its ring's face normals, found by mean shift
    /// with this angular scale in radians (BilateralParams::normals; --adaptive uses 0.5),
    /// instead of their area-weighted mean.
    #[arg(long, allow_negative_numbers = true)]
    pub normal_sigma: Option<f64>,
    /// Take the vertex normals from face normals first filtered by this many steps of
    /// bilateral normal filtering (VertexNormals::Filtered; helps at high noise).
    #[arg(long)]
    pub filtered_normals: Option<usize>,
    /// Also relax each interior vertex within its tangent plane towards its 1-ring's
    /// centroid after its move along the normal (on with --adaptive).
    #[arg(long)]
    pub relax: bool,
    /// The parameter rule for noisy meshes (BilateralParams::adaptive_from_mesh): mean-shift
    /// normals, tangential relaxation, sigma-s re-measured before every pass, and the passes
    /// stopping once one lowers the noise by less than 15% (--iterations is then the most
    /// passes; default 10).
    #[arg(long)]
    pub adaptive: bool,
    /// Do not restore the enclosed volume after each pass of a closed mesh.
    #[arg(long)]
    pub no_volume: bool,
    /// The smoother to run (default: guided, or bilateral when one of its options is
    /// given).
    #[arg(long, value_enum)]
    pub method: Option<Method>,
}

impl DenoiseArgs {
    /// True when an option of the thesis's bilateral filter is given.
    fn bilateral_options(&self) -> bool {
        self.sigma_c.is_some()
            || self.sigma_s.is_some()
            || self.pick.is_some()
            || self.adaptive
            || self.normals_ring.is_some()
            || self.normal_sigma.is_some()
            || self.filtered_normals.is_some()
            || self.relax
    }

    /// The method to run: `--method`, or the default.
    pub fn method(&self) -> Method {
        self.method.unwrap_or(if self.bilateral_options() {
            Method::Bilateral
        } else {
            Method::Guided
        })
    }
}

/// Builds the half-edge mesh of a model, through pss-core's documented repair step when the
/// faces are not manifold (saying so unless quiet).
pub(crate) fn mesh_of(model: &Model<f64>, quiet: bool) -> Result<HalfEdgeMesh<f64>, String> {
    let positions = model.points.positions().to_vec();
    match HalfEdgeMesh::from_polygons(positions.clone(), &model.faces) {
        Ok(mesh) => Ok(mesh),
        Err(problem) => {
            let (mesh, report) = HalfEdgeMesh::from_polygons_repaired(positions, &model.faces)
                .map_err(|e| format!("the faces cannot form a mesh: {e}"))?;
            if !quiet {
                eprintln!(
                    "note: {problem}; repaired: {} faces dropped, {} flipped, {} detached, {} vertices split",
                    report.dropped_faces.len(),
                    report.flipped_faces.len(),
                    report.detached_faces.len(),
                    report.split_vertices.len()
                );
            }
            Ok(mesh)
        }
    }
}

/// The model of a mesh: its positions, vertex normals and triangles.
pub(crate) fn model_of(mesh: &HalfEdgeMesh<f64>) -> Result<Model<f64>, String> {
    let mut points = PointCloud::new(mesh.positions().to_vec()).map_err(|e| e.to_string())?;
    points
        .set_normals(Some(mesh.vertex_normals()))
        .map_err(|e| e.to_string())?;
    let triangles: Vec<[u32; 3]> = mesh
        .faces()
        .map(|f| mesh.face_vertices(f).map(|v| v.0))
        .collect();
    Ok(Model {
        points,
        faces: pss_core::Polygons::from_triangles(&triangles),
    })
}

/// The bilateral parameters from the command line, the picked vertex, or the mesh.
fn bilateral_params(
    args: &DenoiseArgs,
    mesh: &HalfEdgeMesh<f64>,
    quiet: bool,
) -> Result<BilateralParams<f64>, String> {
    let mut params = match (args.pick, args.radius) {
        (Some(vertex), Some(radius)) => {
            let picked = pick_parameters(mesh, vertex, radius).map_err(|e| e.to_string())?;
            if !quiet {
                eprintln!(
                    "picked at vertex {vertex}, radius {radius}: sigma-c = {:.6}, sigma-s = {:.6} ({} neighbours)",
                    picked.sigma_c, picked.sigma_s, picked.neighbours
                );
            }
            BilateralParams::new(picked.sigma_c, picked.sigma_s)
        }
        _ if args.sigma_c.is_some() && args.sigma_s.is_some() => BilateralParams::new(0.0, 0.0),
        _ => {
            let d = BilateralParams::from_mesh(mesh).map_err(|e| e.to_string())?;
            if !quiet {
                eprintln!(
                    "defaults: sigma-c = {:.6} (mean edge length), sigma-s = {:.6} (median deviation of the offsets within 2 sigma-c)",
                    d.sigma_c, d.sigma_s
                );
            }
            d
        }
    };
    if let Some(c) = args.sigma_c {
        params.sigma_c = c;
    }
    if let Some(s) = args.sigma_s {
        params.sigma_s = s;
    }
    if args.adaptive {
        params = params.with_noise_rule();
        if !quiet {
            eprintln!(
                "adaptive: mean-shift normals (sigma-n = {}), tangential relaxation, sigma-s re-measured before each pass, at most {} passes",
                pss_denoise::bilateral::MEAN_SHIFT_SIGMA,
                params.iterations
            );
        }
    }
    if let Some(sigma) = args.normal_sigma {
        params.normals = VertexNormals::MeanShift { sigma };
    }
    if let Some(steps) = args.filtered_normals {
        if args.normal_sigma.is_some() {
            return Err("--filtered-normals and --normal-sigma are two ways to take the vertex normals: give one".into());
        }
        if steps > MAX_ITERATIONS {
            return Err(format!(
                "--filtered-normals {steps}: at most {MAX_ITERATIONS}"
            ));
        }
        params.normals = VertexNormals::Filtered { steps };
    }
    if args.relax {
        params.tangential_relaxation = true;
    }
    if let Some(it) = args.iterations {
        params.iterations = it;
    }
    if let Some(k) = args.normals_ring {
        params.normal_rings = k;
    }
    params.preserve_volume = !args.no_volume;
    Ok(params)
}

/// The most passes `--iterations` may ask for: far beyond any useful smoothing (the noise
/// rule stops by itself within 10), and low enough that a mistyped count fails at once
/// rather than running for hours.
pub const MAX_ITERATIONS: usize = 1000;

/// `pss denoise`.
pub fn run(args: &DenoiseArgs, quiet: bool) -> Result<(), String> {
    if let Some(n) = args.iterations
        && n > MAX_ITERATIONS
    {
        return Err(format!(
            "--iterations {n}: at most {MAX_ITERATIONS} (each pass smooths further; a few passes are the usual, {} by default)",
            pss_denoise::bilateral::DEFAULT_ITERATIONS
        ));
    }
    // Before any work: options of one filter given to another.
    let method = args.method();
    if args.bilateral_options() && method != Method::Bilateral {
        return Err(format!(
            "--sigma-c, --sigma-s, --pick, --adaptive, --normals-ring, --normal-sigma, --filtered-normals and --relax are options of --method bilateral, not of {}",
            clap::ValueEnum::to_possible_value(&method)
                .map_or(String::new(), |v| v.get_name().to_string())
        ));
    }
    let loaded = progress::read::<f64>(&args.input, quiet).map_err(|e| e.to_string())?;
    let model = loaded.model;
    if model.faces.is_empty() {
        return run_cloud(args, model, quiet);
    }
    let mesh = mesh_of(&model, quiet)?;
    let iterations = args
        .iterations
        .unwrap_or(pss_denoise::bilateral::DEFAULT_ITERATIONS);
    let counts = NormalFilteringParams {
        normal_iterations: args
            .iterations
            .unwrap_or(pss_denoise::normal_filter::DEFAULT_NORMAL_ITERATIONS),
        preserve_volume: !args.no_volume,
        ..NormalFilteringParams::default()
    };
    if !quiet
        && !args.no_volume
        && matches!(method, Method::Guided | Method::BilateralNormals)
        && !mesh.is_closed()
    {
        eprintln!("note: the mesh has a boundary, so there is no volume to preserve");
    }
    let mut bilateral = None;
    let smoother: Box<dyn Smoother<f64>> = match method {
        Method::Guided => Box::new(NormalFilteringDenoiser::new(
            GuidedNormals::default(),
            counts,
        )),
        Method::BilateralNormals => Box::new(NormalFilteringDenoiser::new(
            BilateralNormals::default(),
            counts,
        )),
        Method::Bilateral => {
            let denoiser = BilateralDenoiser::new(bilateral_params(args, &mesh, quiet)?)
                .map_err(|e| e.to_string())?;
            if !quiet && !args.no_volume && !denoiser.preserves_volume_of(&mesh) {
                eprintln!("note: the mesh has a boundary, so there is no volume to preserve");
            }
            bilateral = Some(denoiser);
            Box::new(denoiser)
        }
        Method::Laplacian => Box::new(UniformLaplacian::new(iterations)),
        Method::Taubin => Box::new(Taubin::new(iterations)),
        Method::Mls => Box::new(MlsProjection {
            iterations,
            ..MlsProjection::default()
        }),
    };
    let start = Instant::now();
    let (positions, ran) = match &bilateral {
        Some(denoiser) => {
            let (p, passes) = denoiser
                .smooth_reporting(&mesh)
                .map_err(|e| e.to_string())?;
            if !quiet && denoiser.params().adaptive {
                let sigmas: Vec<String> =
                    passes.sigma_s.iter().map(|s| format!("{s:.6}")).collect();
                eprintln!(
                    "adaptive: {} passes, sigma-s {}",
                    passes.count(),
                    sigmas.join(", ")
                );
            }
            (p, passes.count())
        }
        None if method == Method::Mls => {
            let mls = MlsProjection {
                iterations,
                ..MlsProjection::default()
            };
            let (p, failed) = mls.smooth_counting(&mesh).map_err(|e| e.to_string())?;
            // The rule of every command that projects, over all the passes' projections.
            if iterations > 0 {
                super::mls_params::require_share(
                    failed,
                    mesh.vertex_count() * iterations,
                    "vertex projections",
                    "those vertices kept their position in that pass",
                    None,
                )?;
            }
            (p, iterations)
        }
        None => (
            smoother.smooth(&mesh).map_err(|e| e.to_string())?,
            match method {
                Method::Guided | Method::BilateralNormals => counts.normal_iterations,
                _ => iterations,
            },
        ),
    };
    let seconds = start.elapsed().as_secs_f64();
    let before = mesh.is_closed().then(|| mesh.signed_volume());
    let mut out = mesh;
    out.set_positions(positions).map_err(|e| e.to_string())?;
    if !quiet {
        eprintln!(
            "{}: {} vertices in {seconds:.3} s ({:.2} M vertex-iterations/s)",
            smoother.name(),
            out.vertex_count(),
            (out.vertex_count() * ran) as f64 / seconds.max(1e-9) / 1e6
        );
        if let Some(v0) = before {
            if let Ok(change) = metrics::volume_change_percent(v0, out.signed_volume()) {
                eprintln!("volume change: {change:+.4}%");
            }
        }
    }
    output::save(&args.output, &model_of(&out)?, &WriteOptions::default())
        .map_err(|e| e.to_string())
}

/// `pss denoise` on a file without faces: the point-cloud variant.
fn run_cloud(args: &DenoiseArgs, model: Model<f64>, quiet: bool) -> Result<(), String> {
    if !matches!(args.method, None | Some(Method::Bilateral)) || args.pick.is_some() {
        return Err(
            "a point cloud (no faces) supports only the bilateral method, without --pick".into(),
        );
    }
    let mut params = CloudParams::from_cloud(&model.points).map_err(|e| e.to_string())?;
    if !quiet && (args.sigma_c.is_none() || args.sigma_s.is_none()) {
        eprintln!(
            "point cloud defaults: sigma-c = {:.6} (mean spacing), sigma-s = {:.6} (median deviation of the offsets within sigma-c)",
            params.sigma_c, params.sigma_s
        );
    }
    params.sigma_c = args.sigma_c.unwrap_or(params.sigma_c);
    params.sigma_s = args.sigma_s.unwrap_or(params.sigma_s);
    params.iterations = args
        .iterations
        .unwrap_or(pss_denoise::bilateral::DEFAULT_ITERATIONS);
    let positions = CloudDenoiser::new(params)
        .and_then(|d| d.denoise(&model.points))
        .map_err(|e| e.to_string())?;
    let mut points = model.points;
    points.set_positions(positions).map_err(|e| e.to_string())?;
    points.set_normals(None).map_err(|e| e.to_string())?;
    let out = Model {
        points,
        faces: model.faces,
    };
    output::save(&args.output, &out, &WriteOptions::default()).map_err(|e| e.to_string())
}

/// What the demo's denoising stage reports.
#[derive(Serialize, Debug)]
pub struct DemoStage {
    /// The clean model.
    pub model: String,
    /// Noise σ as a fraction of the mean edge, and its seed.
    pub noise_sigma: f64,
    /// The seed.
    pub seed: u64,
    /// The filter, as [`Smoother::name`] gives it.
    pub method: String,
    /// Mean face-normal error of the noisy mesh, degrees.
    pub noisy_normal_error_deg: f64,
    /// Mean face-normal error after denoising, degrees.
    pub denoised_normal_error_deg: f64,
    /// Mean vertex-to-surface distance after denoising, over the clean model's diagonal.
    pub denoised_mean_distance_rel: f64,
    /// Volume change against the clean model, percent (closed models only).
    pub volume_change_percent: Option<f64>,
    /// Seconds spent denoising.
    pub seconds: f64,
}

/// The demo's denoising stage: adds the protocol's noise (0.4 × mean edge along the
/// normals, seed 1) to the mesh in `input`, denoises it with `pss denoise`'s default (guided
/// normal filtering with its defaults), writes
/// `noisy.ply` and `denoised.ply` into `output_dir`, and measures both against the input.
pub fn demo_stage(input: &Path, output_dir: &Path, quiet: bool) -> Result<DemoStage, String> {
    let loaded = progress::read::<f64>(input, quiet).map_err(|e| e.to_string())?;
    let clean = mesh_of(&loaded.model, quiet)?;
    let noise = NoiseParams {
        sigma: 0.4,
        seed: 1,
        ..NoiseParams::default()
    };
    let noisy_positions = add_noise(
        clean.positions(),
        &clean.vertex_normals(),
        clean.mean_edge_length(),
        &noise,
    )
    .map_err(|e| e.to_string())?;
    let mut noisy = clean.clone();
    noisy
        .set_positions(noisy_positions)
        .map_err(|e| e.to_string())?;
    let denoiser =
        NormalFilteringDenoiser::new(GuidedNormals::default(), NormalFilteringParams::default());
    let start = Instant::now();
    let denoised = denoiser.smooth(&noisy).map_err(|e| e.to_string())?;
    let seconds = start.elapsed().as_secs_f64();
    let mut out = clean.clone();
    out.set_positions(denoised).map_err(|e| e.to_string())?;
    let clean_model = model_of(&clean)?;
    let truth = (clean.positions(), &clean_model.faces);
    let before = metrics::compare((noisy.positions(), &clean_model.faces), truth)
        .map_err(|e| e.to_string())?;
    let after = metrics::compare((out.positions(), &clean_model.faces), truth)
        .map_err(|e| e.to_string())?;
    for (name, mesh) in [("noisy.ply", &noisy), ("denoised.ply", &out)] {
        output::save(
            &output_dir.join(name),
            &model_of(mesh)?,
            &WriteOptions::default(),
        )
        .map_err(|e| e.to_string())?;
    }
    Ok(DemoStage {
        model: input.display().to_string(),
        noise_sigma: noise.sigma,
        seed: noise.seed,
        method: denoiser.name(),
        noisy_normal_error_deg: before.normal_error_deg.unwrap_or(f64::NAN),
        denoised_normal_error_deg: after.normal_error_deg.unwrap_or(f64::NAN),
        denoised_mean_distance_rel: after.distance.mean / after.truth_diagonal,
        volume_change_percent: after.volume_change_percent,
        seconds,
    })
}
