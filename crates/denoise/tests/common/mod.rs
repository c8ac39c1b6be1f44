//! Meshes and helpers shared by the integration tests.
#![allow(dead_code)] // each test file uses a different subset

use std::path::PathBuf;

use pss_core::mesh::HalfEdgeMesh;
use pss_core::{Point3, Polygons, Real, Vector3};
use pss_denoise::{NoiseDirection, NoiseParams, add_noise};

/// An `n × n` grid of vertices with spacing 1 on the plane z = 0, each square split along
/// alternating diagonals; open, with a square border.
pub fn grid<S: Real>(n: usize) -> HalfEdgeMesh<S> {
    let mut p = Vec::new();
    for j in 0..n {
        for i in 0..n {
            p.push(Point3::new(S::of_usize(i), S::of_usize(j), S::zero()));
        }
    }
    let id = |i: usize, j: usize| (j * n + i) as u32;
    let mut t = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                t.push([a, b, c]);
                t.push([a, c, d]);
            } else {
                t.push([a, b, d]);
                t.push([b, c, d]);
            }
        }
    }
    HalfEdgeMesh::from_triangles(p, &t).expect("a grid is manifold")
}

/// The icosphere of radius 1 after `levels` 4-to-1 subdivisions (level 4: 2562 vertices).
pub fn sphere<S: Real>(levels: usize) -> HalfEdgeMesh<S> {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut p: Vec<Vector3<f64>> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|c| Vector3::from(*c).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(f.len() * 4);
        let mut midpoint = |a: u32, b: u32, p: &mut Vec<Vector3<f64>>| -> u32 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                p.push(((p[a as usize] + p[b as usize]) / 2.0).normalize());
                (p.len() - 1) as u32
            })
        };
        for [a, b, c] in f {
            let ab = midpoint(a, b, &mut p);
            let bc = midpoint(b, c, &mut p);
            let ca = midpoint(c, a, &mut p);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    let p = p.iter().map(|v| Point3::from(v.map(S::of_f64))).collect();
    HalfEdgeMesh::from_triangles(p, &f).expect("an icosphere is manifold")
}

/// The faces of `mesh` as polygons (its triangles, in face order).
pub fn faces<S: Real>(mesh: &HalfEdgeMesh<S>) -> Polygons {
    let t: Vec<[u32; 3]> = mesh
        .faces()
        .map(|f| mesh.face_vertices(f).map(|v| v.0))
        .collect();
    Polygons::from_triangles(&t)
}

/// `mesh` with its positions replaced.
pub fn with_positions<S: Real>(mesh: &HalfEdgeMesh<S>, p: Vec<Point3<S>>) -> HalfEdgeMesh<S> {
    let mut m = mesh.clone();
    m.set_positions(p).expect("one position per vertex");
    m
}

/// `mesh` with the protocol's noise: σ = `sigma` × mean edge, along the normals.
pub fn noisy<S: Real>(mesh: &HalfEdgeMesh<S>, sigma: f64, seed: u64) -> HalfEdgeMesh<S> {
    let params = NoiseParams {
        sigma,
        direction: NoiseDirection::Normal,
        seed,
    };
    let p = add_noise(
        mesh.positions(),
        &mesh.vertex_normals(),
        mesh.mean_edge_length(),
        &params,
    )
    .expect("valid noise parameters");
    with_positions(mesh, p)
}

/// The path of a file in the shared data folder, or `None` (with a printed reason) when it is
/// absent.
pub fn shared(relative: &str) -> Option<PathBuf> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(relative);
    if path.is_file() {
        Some(path)
    } else {
        skip_absent(&path);
        None
    }
}

/// The mesh in a shared data file, or `None` when the file is absent.
pub fn load<S: Real>(relative: &str) -> Option<HalfEdgeMesh<S>> {
    let path = shared(relative)?;
    let loaded = pss_io::read::<S>(&path).expect("the shared models are readable");
    let points = loaded.model.points.positions().to_vec();
    Some(HalfEdgeMesh::from_polygons(points, &loaded.model.faces).expect("manifold model"))
}

/// Says that a test is skipped because the shared data file (or folder) `path` is absent:
/// on the terminal, past the test harness's capture (so a run that skipped says so where
/// it is seen), and as a failure when `PSS_REQUIRE_DATA=1` (CI sets it, so that a missing
/// `../shared/data` cannot pass unseen).
pub fn skip_absent(path: &std::path::Path) {
    if std::env::var("PSS_REQUIRE_DATA").is_ok_and(|v| v == "1") {
        panic!(
            "{} is absent, and PSS_REQUIRE_DATA=1 requires the shared data",
            path.display()
        );
    }
    use std::io::Write;
    // Written to the process's stderr directly: `eprintln!` would be captured and shown
    // only for failing tests.
    let _ = writeln!(
        std::io::stderr().lock(),
        "SKIPPED (shared data absent; PSS_REQUIRE_DATA=1 makes this a failure): {}",
        path.display()
    );
}
