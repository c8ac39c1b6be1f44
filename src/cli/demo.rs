//! `pss demo`: the project's main job on the bundled data. Each issue that lands adds its
//! stage:
//!
//! 1. read and describe the bundled models (foundation);
//! 2. project the bunny onto its MLS surface, with normals and curvature (chapter 2.2);
//! 3. down-sample the bunny to 10,000 points, up-sample a sparse subset, and measure both
//!    against the input's surface (chapter 2.3–2.4);
//! 4. add noise to fandisk and remove it with the bilateral filter (chapter 4);
//! 5. encode the bunny as a progressive point set surface at three error bounds, decode
//!    it, and measure the decoded surface (chapter 3).
//!
//! Every stage prints what it did and adds its figures to `report.json` in the output
//! folder, beside the files it writes. Then each stage's result is drawn to a PNG there
//! (section 2.5, [`demo_pictures`]), and `index.html` shows the figures and the pictures
//! ([`demo_page`]).

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::info::{self, Summary};
use super::{demo_page, demo_pictures, denoise, downsample, ppss, project};

/// The bundled point model, in `data/`.
const BUNNY: &str = "bunny.ply";
/// The bundled CAD model, in `data/`.
const FANDISK: &str = "fandisk.off";

/// What the demo writes to `report.json`.
#[derive(Serialize)]
struct Report {
    models: Vec<Summary>,
    mls_projection: serde_json::Value,
    resampling: serde_json::Value,
    denoising: denoise::DemoStage,
    progressive: serde_json::Value,
    pictures: demo_pictures::Pictures,
}

/// Finds the bundled data: `--data`, else `./data`, else the source tree's `data/`.
fn data_dir(explicit: Option<&Path>) -> Result<PathBuf, String> {
    if let Some(d) = explicit {
        return Ok(d.to_path_buf());
    }
    let candidates = [
        PathBuf::from("data"),
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data"),
    ];
    candidates
        .into_iter()
        .find(|d| [BUNNY, FANDISK].iter().all(|m| d.join(m).is_file()))
        .ok_or_else(|| {
            "bundled models not found in ./data or the source tree; pass --data DIR".to_string()
        })
}

fn stage(quiet: bool, title: &str) {
    if !quiet {
        eprintln!("== {title}");
    }
}

/// `pss demo`.
pub fn run(output: &Path, data: Option<&Path>, quiet: bool) -> Result<(), String> {
    let dir = data_dir(data)?;
    std::fs::create_dir_all(output)
        .map_err(|e| format!("{}: cannot create the output folder: {e}", output.display()))?;
    let (bunny, fandisk) = (dir.join(BUNNY), dir.join(FANDISK));

    stage(quiet, "stage 1: read and describe the bundled models");
    let mut models = Vec::new();
    for path in [&bunny, &fandisk] {
        let summary = info::summarise(path, quiet)?;
        info::print_text(&summary);
        models.push(summary);
    }

    stage(quiet, "stage 2: MLS projection of the bunny (thesis 2.2)");
    let mls_projection = project::demo_stage(&bunny, output, quiet)?;
    println!("mls projection: {mls_projection}");

    stage(
        quiet,
        "stage 3: down- and up-sampling of the bunny (thesis 2.3-2.4)",
    );
    let resampling = downsample::demo_stage(&bunny, output, quiet)?;
    println!("resampling: {resampling}");

    stage(
        quiet,
        "stage 4: denoising a noisy fandisk (chapter 4; the default guided normal filter)",
    );
    let denoising = denoise::demo_stage(&fandisk, output, quiet)?;
    println!(
        "denoising: {}: normal error {:.2} deg -> {:.2} deg, volume change {}, {:.3} s",
        denoising.method,
        denoising.noisy_normal_error_deg,
        denoising.denoised_normal_error_deg,
        denoising
            .volume_change_percent
            .map_or("n/a".to_string(), |v| format!("{v:+.3}%")),
        denoising.seconds
    );

    stage(
        quiet,
        "stage 5: progressive point set surface of the bunny (chapter 3)",
    );
    let progressive = ppss::demo_stage(&bunny, output, quiet)?;

    stage(quiet, "pictures of each stage's result (thesis 2.5)");
    let pictures = demo_pictures::render(output, quiet)?;

    let report = Report {
        models,
        mls_projection,
        resampling,
        denoising,
        progressive,
        pictures,
    };
    let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
    let json = serde_json::to_value(&report).map_err(|e| e.to_string())?;
    let path = output.join("report.json");
    pss_io::write_file_atomically(&path, text.as_bytes()).map_err(|e| e.to_string())?;
    let page = demo_page::write(output, &json)?;
    if !quiet {
        eprintln!("wrote {} and {}", path.display(), page.display());
    }
    Ok(())
}
