//! `pss normals IN -o OUT`: estimates a normal at every point by weighted PCA and orients
//! them consistently (Hoppe et al. 1992), for clouds that come without normals.

use std::path::PathBuf;
use std::time::Instant;

use pss_core::mean_spacing_with;
use pss_core::prelude::KdTreeIndex;
use pss_io::{Model, WriteOptions};
use pss_mls::normals::{DEFAULT_ORIENTATION_NEIGHBOURS, Orientation, estimate_normals};
use pss_mls::surface::SPACING_NEIGHBOURS;

use super::mls_params;
use super::output::{self, Precision};
use super::progress;
use super::surface_args::{DEFAULT_EPSILON, ScaleArgs, WeightKind, choose_scale};

/// Arguments of `pss normals`.
#[derive(clap::Args, Debug)]
pub struct NormalsArgs {
    /// The points to estimate normals for (any normals they have are replaced).
    pub input: PathBuf,
    /// Where to write the points with their normals; the format follows the extension.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Neighbours per point of the orientation graph: the normals are propagated along a
    /// minimum spanning tree of the k-nearest-neighbour graph, from the highest point of
    /// each connected part, whose normal is turned to +z.
    #[arg(long, default_value_t = DEFAULT_ORIENTATION_NEIGHBOURS, value_name = "K")]
    pub k: usize,
    // The scale of the Gaussian weight θ(d) = exp(−d²/h²) of the PCA, as the MLS commands
    // take it (it fits no surface, so their --weight, --degree and --domain do not apply).
    #[command(flatten)]
    pub scale: ScaleArgs,
    /// Worker threads (default: one per core). The output is the same at any count.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

/// `pss normals`.
pub fn run(args: &NormalsArgs, quiet: bool) -> Result<(), String> {
    if args.k == 0 {
        return Err("--k must be at least 1".into());
    }
    let input = progress::read::<f64>(&args.input, quiet).map_err(|e| e.to_string())?;
    let cloud = &input.model.points;
    let start = Instant::now();
    let estimated = mls_params::with_threads(args.threads, || {
        let index = KdTreeIndex::new(cloud.positions());
        let points = cloud.positions();
        let radius = choose_scale(
            &args.scale,
            WeightKind::Gaussian,
            DEFAULT_EPSILON,
            || Ok(mean_spacing_with(points, &index, SPACING_NEIGHBOURS)),
            points.len(),
            None,
            quiet,
        )?
        .radius;
        estimate_normals(
            cloud.positions(),
            &index,
            Some(radius),
            Orientation::Mst { k: args.k },
        )
        .map_err(|e| e.to_string())
    })?;
    let seconds = start.elapsed().as_secs_f64();
    let inherited = estimated.orientation.as_ref().map_or(0, |o| o.inherited);
    let first = estimated.first_undefined.as_ref().map(|e| e.to_string());
    mls_params::require_share(
        inherited,
        cloud.len(),
        "normal estimates",
        "those points took a neighbour's normal",
        first.as_deref(),
    )?;
    if !quiet {
        if let Some(o) = &estimated.orientation {
            eprintln!(
                "oriented over the {}-nearest graph: {} connected part(s), {} normals flipped",
                args.k, o.components, o.flipped
            );
        }
        if estimated.from_nearest > 0 {
            eprintln!(
                "{} isolated points were estimated from their {} nearest neighbours",
                estimated.from_nearest,
                pss_mls::normals::FALLBACK_NEIGHBOURS
            );
        }
    }
    let mut points = cloud.clone();
    points
        .set_normals(Some(estimated.normals))
        .map_err(|e| e.to_string())?;
    let model = Model {
        points,
        faces: input.model.faces.clone(),
    };
    output::write(
        &args.output,
        &model,
        Precision::of(&input.model),
        &WriteOptions::default(),
    )?;
    if !quiet {
        eprintln!(
            "estimated {} normals in {seconds:.2} s; wrote {}",
            model.points.len(),
            args.output.display()
        );
    }
    Ok(())
}
