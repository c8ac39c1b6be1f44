//! `pss demo`: the project's main job on the bundled data. Each issue that lands adds its
//! stage; today the stage is reading the default models and reporting on them.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::info::{self, Summary};

/// The bundled models the demo runs on, in `data/`.
const MODELS: [&str; 2] = ["bunny.ply", "fandisk.off"];

/// What the demo writes to `report.json`.
#[derive(Serialize)]
struct Report {
    models: Vec<Summary>,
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
        .find(|d| MODELS.iter().all(|m| d.join(m).is_file()))
        .ok_or_else(|| {
            "bundled models not found in ./data or the source tree; pass --data DIR".to_string()
        })
}

/// `pss demo`.
pub fn run(output: &Path, data: Option<&Path>, quiet: bool) -> Result<(), String> {
    let dir = data_dir(data)?;
    std::fs::create_dir_all(output)
        .map_err(|e| format!("{}: cannot create the output folder: {e}", output.display()))?;
    let mut models = Vec::new();
    for name in MODELS {
        let path = dir.join(name);
        if !quiet {
            eprintln!("== stage 1: read and describe {}", path.display());
        }
        let summary = info::summarise(&path, quiet)?;
        info::print_text(&summary);
        models.push(summary);
    }
    let report = Report { models };
    let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
    let path = output.join("report.json");
    std::fs::write(&path, text.as_bytes()).map_err(|e| e.to_string())?;
    if !quiet {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
