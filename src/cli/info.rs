//! `pss info FILE`: what a file holds, as text or JSON.

use std::path::Path;

use pss_core::mesh::{HalfEdgeMesh, diagnose};
use pss_io::Loaded;
use serde::Serialize;

use super::output::fixed;
use super::progress;

/// Everything `pss info` reports. Counts are plain integers in JSON.
#[derive(Serialize, Debug)]
pub struct Summary {
    pub path: String,
    pub format: String,
    pub encoding: String,
    pub bytes: u64,
    pub points: usize,
    pub dropped_non_finite: usize,
    pub attributes: Vec<String>,
    pub file_properties: Vec<String>,
    pub skipped_elements: Vec<String>,
    pub bounding_box: Option<BoxSummary>,
    /// Mean distance to the 6 nearest neighbours (CGAL's average spacing).
    pub mean_spacing: Option<f64>,
    pub mesh: Option<MeshSummary>,
}

/// The extent of the points.
#[derive(Serialize, Debug)]
pub struct BoxSummary {
    pub min: [f64; 3],
    pub max: [f64; 3],
    pub diagonal: f64,
}

/// Topology and geometry of the faces, when there are any.
#[derive(Serialize, Debug)]
pub struct MeshSummary {
    pub faces: usize,
    pub triangles: bool,
    pub manifold: bool,
    /// The first problems found, one line each, when the faces are not a manifold.
    pub problems: Vec<String>,
    pub problem_count: usize,
    pub isolated_vertices: usize,
    pub edges: Option<usize>,
    pub boundary_loops: Option<usize>,
    pub components: Option<usize>,
    pub euler_characteristic: Option<i64>,
    pub genus: Option<usize>,
    pub closed: Option<bool>,
    pub volume: Option<f64>,
    pub mean_edge_length: Option<f64>,
}

/// How many problems `pss info` lists by name.
const LISTED_PROBLEMS: usize = 5;

/// Reads `path` and summarises it.
pub fn summarise(path: &Path, quiet: bool) -> Result<Summary, String> {
    let loaded: Loaded<f64> = progress::read(path, quiet).map_err(|e| e.to_string())?;
    Ok(summarise_loaded(path, &loaded))
}

/// Summarises a model already read.
pub fn summarise_loaded(path: &Path, loaded: &Loaded<f64>) -> Summary {
    let cloud = &loaded.model.points;
    let faces = &loaded.model.faces;
    let info = &loaded.info;
    let bounding_box = cloud.bounding_box().map(|b| BoxSummary {
        min: [b.min.x, b.min.y, b.min.z],
        max: [b.max.x, b.max.y, b.max.z],
        diagonal: b.diagonal(),
    });
    let mesh = (!faces.is_empty()).then(|| summarise_mesh(loaded));
    Summary {
        path: path.display().to_string(),
        format: format!("{:?}", info.format),
        encoding: info.encoding.clone(),
        bytes: info.bytes,
        points: cloud.len(),
        dropped_non_finite: info.dropped_non_finite,
        attributes: cloud.attribute_names(),
        file_properties: info.vertex_properties.clone(),
        skipped_elements: info.skipped_elements.clone(),
        bounding_box,
        mean_spacing: cloud.mean_spacing(),
        mesh,
    }
}

fn summarise_mesh(loaded: &Loaded<f64>) -> MeshSummary {
    let cloud = &loaded.model.points;
    let faces = &loaded.model.faces;
    let report = diagnose(cloud.len(), faces);
    let problems: Vec<String> = report.problems.iter().map(|p| p.to_string()).collect();
    let mut summary = MeshSummary {
        faces: faces.len(),
        triangles: faces.all_triangles(),
        manifold: problems.is_empty(),
        problem_count: problems.len(),
        problems: problems.into_iter().take(LISTED_PROBLEMS).collect(),
        isolated_vertices: report.isolated_vertices,
        edges: None,
        boundary_loops: None,
        components: None,
        euler_characteristic: None,
        genus: None,
        closed: None,
        volume: None,
        mean_edge_length: None,
    };
    if let Ok(mesh) = HalfEdgeMesh::from_polygons(cloud.positions().to_vec(), faces) {
        let closed = mesh.is_closed();
        // The polygons' own edges: the half-edge mesh triangulates quads and larger
        // polygons, and its diagonals are no edges of the file. (The Euler characteristic
        // is the same either way: each diagonal adds an edge and a face.)
        let mut edges = std::collections::HashSet::with_capacity(faces.corner_count());
        for f in faces.iter() {
            for i in 0..f.len() {
                let (a, b) = (f[i], f[(i + 1) % f.len()]);
                edges.insert((a.min(b), a.max(b)));
            }
        }
        summary.edges = Some(edges.len());
        summary.boundary_loops = Some(mesh.boundary_loops().len());
        summary.components = Some(mesh.connected_components().count);
        summary.euler_characteristic = Some(mesh.euler_characteristic());
        summary.genus = mesh.genus();
        summary.closed = Some(closed);
        summary.volume = closed.then(|| mesh.signed_volume());
        summary.mean_edge_length = Some(mesh.mean_edge_length());
    }
    summary
}

/// Prints the summary as text, one fact a line.
pub fn print_text(s: &Summary) {
    println!("{}", s.path);
    println!(
        "  format        {} ({}), {} bytes",
        s.format, s.encoding, s.bytes
    );
    println!(
        "  points        {} ({} non-finite dropped)",
        s.points, s.dropped_non_finite
    );
    if !s.attributes.is_empty() {
        println!("  attributes    {}", s.attributes.join(", "));
    }
    if !s.skipped_elements.is_empty() {
        println!("  skipped       {}", s.skipped_elements.join(", "));
    }
    if let Some(b) = &s.bounding_box {
        println!(
            "  bounding box  [{}, {}, {}] .. [{}, {}, {}]",
            fixed(b.min[0], 6),
            fixed(b.min[1], 6),
            fixed(b.min[2], 6),
            fixed(b.max[0], 6),
            fixed(b.max[1], 6),
            fixed(b.max[2], 6)
        );
        println!("  diagonal      {}", fixed(b.diagonal, 6));
    }
    if let Some(h) = s.mean_spacing {
        println!(
            "  mean spacing  {} (mean distance to 6 nearest neighbours)",
            fixed(h, 6)
        );
    }
    if let Some(m) = &s.mesh {
        let kind = if m.triangles { "triangles" } else { "polygons" };
        println!("  faces         {} {kind}", m.faces);
        if m.manifold {
            println!("  manifold      yes");
        } else {
            println!("  manifold      no: {} problems, first:", m.problem_count);
            for p in &m.problems {
                println!("                  {p}");
            }
        }
        if m.isolated_vertices > 0 {
            println!(
                "  isolated      {} vertices in no face",
                m.isolated_vertices
            );
        }
        if let (Some(e), Some(b), Some(c), Some(chi)) = (
            m.edges,
            m.boundary_loops,
            m.components,
            m.euler_characteristic,
        ) {
            println!("  edges         {e}");
            println!("  components    {c}");
            println!("  boundary      {b} loops");
            println!("  euler         {chi}");
        }
        if let Some(g) = m.genus {
            println!("  genus         {g}");
        }
        if let Some(v) = m.volume {
            println!("  volume        {} (closed)", fixed(v, 6));
        }
        if let Some(l) = m.mean_edge_length {
            println!("  mean edge     {}", fixed(l, 6));
        }
    }
}

/// `pss info`.
pub fn run(path: &Path, json: bool, quiet: bool) -> Result<(), String> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ppss"))
    {
        return super::ppss::info(path, json);
    }
    let summary = summarise(path, quiet)?;
    if json {
        let text = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
        println!("{text}");
    } else {
        print_text(&summary);
    }
    Ok(())
}
