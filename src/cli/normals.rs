//! `pss normals IN -o OUT`: estimates a normal at every point by weighted PCA and orients
//! them consistently (Hoppe et al. 1992), for clouds that come without normals.

use std::path::PathBuf;
use std::time::Instant;

use pss_core::prelude::KdTreeIndex;
use pss_io::{Model, WriteOptions};
use pss_mls::normals::{DEFAULT_ORIENTATION_NEIGHBOURS, Orientation, estimate_normals};
use pss_mls::{Gaussian, Weight};

use super::mls_params::{self, WeightKind};
use super::output::{self, Precision};
use super::progress;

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
    /// The h of the Gaussian weight θ(d) = exp(−d²/h²) of the PCA; points farther than
    /// 2.63·h are neglected. Default: from the data, a neglect radius of 3.6 × the mean
    /// spacing (about 40 neighbours); printed unless --quiet.
    #[arg(long, allow_negative_numbers = true, value_name = "H")]
    pub h: Option<f64>,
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
        let h = mls_params::resolve_h(
            args.h,
            WeightKind::Gaussian,
            cloud.positions(),
            &index,
            quiet,
        )?;
        let radius = Gaussian::new(h).map_err(|e| e.to_string())?.radius();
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
