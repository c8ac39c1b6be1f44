//! `pss compare DENOISED GROUND_TRUTH`: the quality metrics of chapter 4's benchmarks —
//! face-normal error, vertex-to-surface distance, volume change — and the feature metrics
//! beside them: the Hausdorff distance and the dihedral-angle error on sharp edges.

use std::path::PathBuf;

use pss_denoise::metrics;
use serde::Serialize;

use super::output::{fixed, sci};
use super::progress;

/// Arguments of `pss compare`.
#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    /// The denoised (or noisy) mesh.
    pub denoised: PathBuf,
    /// The ground-truth mesh.
    pub ground_truth: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// What `pss compare` prints.
#[derive(Serialize, Debug)]
struct Report {
    /// Mean angle between face normals, degrees (same connectivity only).
    normal_error_deg: Option<f64>,
    /// Mean vertex-to-surface distance.
    mean_distance: f64,
    /// RMS vertex-to-surface distance.
    rms_distance: f64,
    /// Largest vertex-to-surface distance.
    max_distance: f64,
    /// The ground truth's bounding-box diagonal.
    truth_diagonal: f64,
    /// Enclosed volume change from the ground truth, percent (closed meshes only).
    volume_change_percent: Option<f64>,
    /// The symmetric Hausdorff distance between the two surfaces (from the vertices of
    /// each to the other's triangles).
    hausdorff: f64,
    /// The mean dihedral-angle error on the ground truth's sharp edges (dihedral angle over
    /// 30°), degrees (same connectivity and at least one sharp edge only).
    sharp_edge_error_deg: Option<f64>,
    /// The number of those sharp edges.
    sharp_edges: Option<usize>,
}

/// `pss compare`.
pub fn run(args: &CompareArgs, quiet: bool) -> Result<(), String> {
    let ours = progress::read::<f64>(&args.denoised, quiet).map_err(|e| e.to_string())?;
    let truth = progress::read::<f64>(&args.ground_truth, quiet).map_err(|e| e.to_string())?;
    if truth.model.faces.is_empty() {
        return Err(format!(
            "{}: the ground truth has no faces: compare measures against a mesh (the denoised file may be a point set)",
            args.ground_truth.display()
        ));
    }
    let m = metrics::compare(
        (ours.model.points.positions(), &ours.model.faces),
        (truth.model.points.positions(), &truth.model.faces),
    )
    .map_err(|e| e.to_string())?;
    let report = Report {
        normal_error_deg: m.normal_error_deg,
        mean_distance: m.distance.mean,
        rms_distance: m.distance.rms,
        max_distance: m.distance.max,
        truth_diagonal: m.truth_diagonal,
        volume_change_percent: m.volume_change_percent,
        hausdorff: m.hausdorff,
        sharp_edge_error_deg: m.sharp_edges.map(|e| e.mean_deg),
        sharp_edges: m.sharp_edges.map(|e| e.edges),
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    match report.normal_error_deg {
        Some(e) => println!("normal error:   {} degrees (mean over faces)", fixed(e, 4)),
        None => println!("normal error:   n/a (the meshes do not share their faces)"),
    }
    let rel = |d: f64| 100.0 * d / report.truth_diagonal.max(f64::MIN_POSITIVE);
    println!(
        "distance:       mean {} ({}% of the diagonal), rms {}, max {} ({}%)",
        sci(report.mean_distance, 6),
        fixed(rel(report.mean_distance), 4),
        sci(report.rms_distance, 6),
        sci(report.max_distance, 6),
        fixed(rel(report.max_distance), 4)
    );
    println!(
        "hausdorff:      {} ({}% of the diagonal)",
        sci(report.hausdorff, 6),
        fixed(rel(report.hausdorff), 4)
    );
    match (report.sharp_edge_error_deg, report.sharp_edges) {
        (Some(e), Some(n)) => println!(
            "sharp edges:    {} degrees of dihedral-angle error (mean over the {n} edges above {}°)",
            fixed(e, 4),
            metrics::SHARP_EDGE_DEG
        ),
        _ => println!(
            "sharp edges:    n/a (the meshes do not share their faces, or the ground truth has no edge above {}°)",
            metrics::SHARP_EDGE_DEG
        ),
    }
    match report.volume_change_percent {
        Some(v) if fixed(v, 4) == "0" || fixed(v, 4) == "0.0000" => {
            println!("volume change:  0%")
        }
        Some(v) => println!("volume change:  {v:+.4}%"),
        None => println!(
            "volume change:  n/a (a mesh is not closed, or the ground truth encloses no volume)"
        ),
    }
    Ok(())
}
