//! The held-out denoising benchmark of `BENCHMARKS.md` (issue 20): a tuning set, on which
//! constants may be chosen, and a measured set, which only judges them.
//!
//! ```text
//! cargo run --release -p pss-denoise --example heldout -- [OPTIONS] [METHOD...]
//!   --data DIR       the shared data (default ../shared/data from the repository root)
//!   --set SET        tuning, measured or all (default all)
//!   --sigmas LIST    noise along the normals, × the mean edge (default 0.1,0.3,0.5,0.7)
//!   --seeds LIST     noise seeds (default 1,2)
//!   --write DIR      write DIR/clean/MESH.off (and MESH.edge, its mean edge length) and
//!                    DIR/noisy/MESH-SIGMA-SEED.off, for the peers
//!   --peer NAME=DIR  also measure DIR/MESH-SIGMA-SEED.off as method NAME (repeatable)
//! METHOD: noisy, thesis, adaptive, laplacian[:it=N], taubin[:it=N],
//!         bnf[:sr=..,ss=..,n=..,v=..,r=..], gnf[:...]  (default: all with their defaults)
//! ```
//!
//! Prints one tab-separated row per mesh, noise, seed and method: set, kind, mesh, sigma,
//! seed, method, mean face-normal error (degrees), mean distance and Hausdorff distance to
//! the clean surface (% of its bounding-box diagonal), volume change (%), sharp-edge
//! dihedral error (degrees, edges above 30°), seconds. `benches/peers/denoise/tables.py`
//! turns the rows into the tables.

use std::path::{Path, PathBuf};
use std::time::Instant;

use pss_core::mesh::HalfEdgeMesh;
use pss_core::{Point3, PointCloud, Polygons};
use pss_denoise::{
    BilateralDenoiser, BilateralNormals, BilateralParams, GuidedNormals, NoiseParams,
    NormalFilteringDenoiser, NormalFilteringParams, Smoother, Taubin, UniformLaplacian, add_noise,
    metrics,
};

/// The kinds of mesh the split covers.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Kind {
    Cad,
    Smooth,
    Detail,
    Scan,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Cad => "CAD",
            Kind::Smooth => "smooth organic",
            Kind::Detail => "fine-detail organic",
            Kind::Scan => "raw scan",
        }
    }
}

/// Where a mesh of the benchmark comes from.
enum Source {
    File(&'static str),
    Cube,
    Cylinder,
    Torus,
    BumpySphere,
}

/// The split: (set, name, kind, source). Chosen before any figure was seen: each set has
/// CAD, smooth and fine-detail meshes, files and generated shapes; the raw scan is measured.
const MESHES: &[(&str, &str, Kind, Source)] = &[
    (
        "tuning",
        "fandisk",
        Kind::Cad,
        Source::File("cad/fandisk.off"),
    ),
    ("tuning", "cube", Kind::Cad, Source::Cube),
    (
        "tuning",
        "bunny_closed",
        Kind::Smooth,
        Source::File("bunny/bunny_closed.off"),
    ),
    ("tuning", "bumpy_sphere", Kind::Detail, Source::BumpySphere),
    (
        "measured",
        "rocker-arm",
        Kind::Cad,
        Source::File("meshes/rocker-arm.obj"),
    ),
    ("measured", "cylinder", Kind::Cad, Source::Cylinder),
    (
        "measured",
        "spot",
        Kind::Smooth,
        Source::File("meshes/spot.obj"),
    ),
    ("measured", "torus", Kind::Smooth, Source::Torus),
    (
        "measured",
        "alligator",
        Kind::Detail,
        Source::File("meshes/alligator.obj"),
    ),
    (
        "measured",
        "bun000",
        Kind::Scan,
        Source::File("bunny/bun000_meshed.ply"),
    ),
];

fn main() {
    if let Err(e) = run() {
        eprintln!("heldout: {e}");
        std::process::exit(1);
    }
}

struct Options {
    data: PathBuf,
    set: String,
    sigmas: Vec<f64>,
    seeds: Vec<u64>,
    write: Option<PathBuf>,
    peers: Vec<(String, PathBuf)>,
    methods: Vec<String>,
}

fn parse_list<T: std::str::FromStr>(s: &str) -> Result<Vec<T>, String> {
    s.split(',')
        .map(|x| {
            x.trim()
                .parse()
                .map_err(|_| format!("bad list entry {x:?}"))
        })
        .collect()
}

fn options() -> Result<Options, String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut o = Options {
        data: root.join("../shared/data"),
        set: "all".into(),
        sigmas: vec![0.1, 0.3, 0.5, 0.7],
        seeds: vec![1, 2],
        write: None,
        peers: Vec::new(),
        methods: Vec::new(),
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--data" => o.data = value()?.into(),
            "--set" => o.set = value()?,
            "--sigmas" => o.sigmas = parse_list(&value()?)?,
            "--seeds" => o.seeds = parse_list(&value()?)?,
            "--write" => o.write = Some(value()?.into()),
            "--peer" => {
                let v = value()?;
                let (name, dir) = v.split_once('=').ok_or("--peer NAME=DIR")?;
                o.peers.push((name.into(), dir.into()));
            }
            _ if a.starts_with("--") => return Err(format!("unknown option {a}")),
            _ => o.methods.push(a),
        }
    }
    if o.methods.is_empty() && o.peers.is_empty() && o.write.is_none() {
        o.methods = [
            "noisy",
            "thesis",
            "adaptive",
            "laplacian",
            "taubin",
            "bnf",
            "gnf",
        ]
        .map(String::from)
        .to_vec();
    }
    Ok(o)
}

/// `key=value` pairs of a method spec.
fn spec(s: &str) -> (&str, Vec<(&str, f64)>) {
    let (name, rest) = s.split_once(':').unwrap_or((s, ""));
    let pairs = rest
        .split(',')
        .filter_map(|kv| kv.split_once('='))
        .filter_map(|(k, v)| v.parse().ok().map(|v| (k, v)))
        .collect();
    (name, pairs)
}

fn get(pairs: &[(&str, f64)], key: &str, default: f64) -> f64 {
    pairs
        .iter()
        .find(|(k, _)| *k == key)
        .map_or(default, |(_, v)| *v)
}

/// The smoother of a method spec, for `noisy` (the mesh it smooths).
fn smoother(method: &str, noisy: &HalfEdgeMesh<f64>) -> Result<Box<dyn Smoother<f64>>, String> {
    let (name, kv) = spec(method);
    let counts = |d: NormalFilteringParams| NormalFilteringParams {
        rounds: get(&kv, "r", d.rounds as f64) as usize,
        normal_iterations: get(&kv, "n", d.normal_iterations as f64) as usize,
        stop: Some(get(&kv, "stop", d.stop.unwrap_or(0.0))).filter(|r| *r > 0.0),
        vertex_iterations: get(&kv, "v", d.vertex_iterations as f64) as usize,
        preserve_volume: get(&kv, "vol", 1.0) != 0.0,
    };
    let e = |e: pss_denoise::DenoiseError| e.to_string();
    Ok(match name {
        "thesis" => {
            let mut p = BilateralParams::from_mesh(noisy).map_err(e)?;
            p.iterations = get(&kv, "it", p.iterations as f64) as usize;
            p.normal_rings = get(&kv, "nr", 1.0) as usize;
            if let Some(steps) = kv
                .iter()
                .find(|(k, _)| *k == "fs")
                .map(|(_, v)| *v as usize)
            {
                p.normals = pss_denoise::VertexNormals::Filtered { steps };
            }
            p.sigma_s *= get(&kv, "ks", 1.0);
            p.sigma_c *= get(&kv, "kc", 1.0);
            Box::new(BilateralDenoiser::new(p).map_err(e)?)
        }
        "adaptive" => Box::new(
            BilateralDenoiser::new(BilateralParams::adaptive_from_mesh(noisy).map_err(e)?)
                .map_err(e)?,
        ),
        "laplacian" => Box::new(UniformLaplacian::new(get(&kv, "it", 4.0) as usize)),
        "taubin" => Box::new(Taubin::new(get(&kv, "it", 60.0) as usize)),
        "bnf" => {
            let d = BilateralNormals::<f64>::default();
            Box::new(NormalFilteringDenoiser::new(
                BilateralNormals {
                    sigma_r: get(&kv, "sr", d.sigma_r),
                    spatial: get(&kv, "ss", d.spatial),
                    follow: Some(get(&kv, "k", d.follow.unwrap_or(0.0))).filter(|k| *k > 0.0),
                },
                counts(NormalFilteringParams::default()),
            ))
        }
        "gnf" => {
            let d = GuidedNormals::<f64>::default();
            Box::new(NormalFilteringDenoiser::new(
                GuidedNormals {
                    sigma_r: get(&kv, "sr", d.sigma_r),
                    spatial: get(&kv, "ss", d.spatial),
                    follow: Some(get(&kv, "k", d.follow.unwrap_or(0.0))).filter(|k| *k > 0.0),
                },
                counts(NormalFilteringParams::default()),
            ))
        }
        _ => return Err(format!("unknown method {method:?}")),
    })
}

fn run() -> Result<(), String> {
    let o = options()?;
    println!(
        "set\tkind\tmesh\tsigma\tseed\tmethod\tnormal_deg\tmean_dist_pct\thausdorff_pct\tvolume_pct\tsharp_deg\tseconds"
    );
    for (set, name, kind, source) in MESHES {
        if o.set != "all" && o.set != *set {
            continue;
        }
        let clean = load(&o.data, source)?;
        let faces = faces_of(&clean);
        let diag = metrics::diagonal(clean.positions());
        if let Some(dir) = &o.write {
            std::fs::create_dir_all(dir.join("clean")).map_err(|e| e.to_string())?;
            std::fs::create_dir_all(dir.join("noisy")).map_err(|e| e.to_string())?;
            save(&dir.join(format!("clean/{name}.off")), &clean)?;
            std::fs::write(
                dir.join(format!("clean/{name}.edge")),
                format!("{:e}\n", clean.mean_edge_length()),
            )
            .map_err(|e| e.to_string())?;
        }
        for &sigma in &o.sigmas {
            for &seed in &o.seeds {
                let noisy_positions = add_noise(
                    clean.positions(),
                    &clean.vertex_normals(),
                    clean.mean_edge_length(),
                    &NoiseParams {
                        sigma,
                        seed,
                        ..NoiseParams::default()
                    },
                )
                .map_err(|e| e.to_string())?;
                let mut noisy = clean.clone();
                noisy
                    .set_positions(noisy_positions)
                    .map_err(|e| e.to_string())?;
                let stem = format!("{name}-{sigma}-{seed}");
                if let Some(dir) = &o.write {
                    save(&dir.join(format!("noisy/{stem}.off")), &noisy)?;
                }
                let mut results: Vec<(String, Vec<Point3<f64>>, String)> = Vec::new();
                for method in &o.methods {
                    if method == "noisy" {
                        results.push((method.clone(), noisy.positions().to_vec(), "-".into()));
                        continue;
                    }
                    let s = smoother(method, &noisy)?;
                    let start = Instant::now();
                    let out = s
                        .smooth(&noisy)
                        .map_err(|e| format!("{method} on {stem}: {e}"))?;
                    let t = format!("{:.4}", start.elapsed().as_secs_f64());
                    results.push((method.clone(), out, t));
                }
                for (peer, dir) in &o.peers {
                    let path = dir.join(format!("{stem}.off"));
                    let Ok(loaded) = pss_io::read::<f64>(&path) else {
                        eprintln!("heldout: {peer}: no {}", path.display());
                        continue;
                    };
                    let p = loaded.model.points.positions().to_vec();
                    if p.len() != clean.vertex_count() {
                        eprintln!(
                            "heldout: {peer}: {} has another vertex count",
                            path.display()
                        );
                        continue;
                    }
                    let t = std::fs::read_to_string(dir.join(format!("{stem}.time")))
                        .map(|s| s.trim().to_string())
                        .unwrap_or_else(|_| "-".into());
                    results.push((peer.clone(), p, t));
                }
                for (method, p, t) in results {
                    let m = metrics::compare((&p, &faces), (clean.positions(), &faces))
                        .map_err(|e| format!("{method} on {stem}: {e}"))?;
                    let pct = |x: f64| 100.0 * x / diag;
                    println!(
                        "{set}\t{}\t{name}\t{sigma}\t{seed}\t{method}\t{:.3}\t{:.4}\t{:.4}\t{}\t{}\t{t}",
                        kind.name(),
                        m.normal_error_deg.unwrap_or(f64::NAN),
                        pct(m.distance.mean),
                        pct(m.hausdorff),
                        m.volume_change_percent
                            .map_or("n/a".into(), |v| format!("{v:.3}")),
                        m.sharp_edges
                            .map_or("n/a".into(), |s| format!("{:.3}", s.mean_deg)),
                    );
                }
            }
        }
    }
    Ok(())
}

fn faces_of(mesh: &HalfEdgeMesh<f64>) -> Polygons {
    let t: Vec<[u32; 3]> = mesh
        .faces()
        .map(|f| mesh.face_vertices(f).map(|v| v.0))
        .collect();
    Polygons::from_triangles(&t)
}

fn save(path: &Path, mesh: &HalfEdgeMesh<f64>) -> Result<(), String> {
    let model = pss_io::Model {
        points: PointCloud::new(mesh.positions().to_vec()).map_err(|e| e.to_string())?,
        faces: faces_of(mesh),
    };
    pss_io::write(path, &model, &pss_io::WriteOptions::default()).map_err(|e| e.to_string())
}

fn load(data: &Path, source: &Source) -> Result<HalfEdgeMesh<f64>, String> {
    let (positions, triangles) = match source {
        Source::File(file) => {
            let path = data.join(file);
            let loaded =
                pss_io::read::<f64>(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            let positions = loaded.model.points.positions().to_vec();
            return match HalfEdgeMesh::from_polygons(positions.clone(), &loaded.model.faces) {
                Ok(mesh) => Ok(mesh),
                Err(_) => HalfEdgeMesh::from_polygons_repaired(positions, &loaded.model.faces)
                    .map(|(mesh, _)| mesh)
                    .map_err(|e| format!("{}: {e}", path.display())),
            };
        }
        Source::Cube => cube(16),
        Source::Cylinder => cylinder(64, 20, 10),
        Source::Torus => torus(96, 40),
        Source::BumpySphere => bumpy_sphere(5),
    };
    HalfEdgeMesh::from_triangles(positions, &triangles).map_err(|e| e.to_string())
}

type Shape = (Vec<Point3<f64>>, Vec<[u32; 3]>);

/// A closed cube of side 2, `n × n` quads per side (a CAD part: flat sides, 90° creases
/// and corners).
fn cube(n: usize) -> Shape {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let mut index = std::collections::HashMap::new();
    let n = n as i64;
    let mut vertex = |p: [i64; 3], positions: &mut Vec<Point3<f64>>| -> u32 {
        *index.entry(p).or_insert_with(|| {
            let s = |c: i64| 2.0 * c as f64 / n as f64 - 1.0;
            positions.push(Point3::new(s(p[0]), s(p[1]), s(p[2])));
            (positions.len() - 1) as u32
        })
    };
    for axis in 0..3 {
        for side in [0, n] {
            for i in 0..n {
                for j in 0..n {
                    let corner = |di: i64, dj: i64| {
                        let mut p = [0; 3];
                        p[axis] = side;
                        p[(axis + 1) % 3] = i + di;
                        p[(axis + 2) % 3] = j + dj;
                        p
                    };
                    let mut q = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)]
                        .map(|c| vertex(c, &mut positions));
                    if side == 0 {
                        q.reverse();
                    }
                    // Alternate the diagonal, so the triangulation has no preferred direction.
                    if (i + j) % 2 == 0 {
                        triangles.push([q[0], q[1], q[2]]);
                        triangles.push([q[0], q[2], q[3]]);
                    } else {
                        triangles.push([q[0], q[1], q[3]]);
                        triangles.push([q[1], q[2], q[3]]);
                    }
                }
            }
        }
    }
    (positions, triangles)
}

/// A closed cylinder of radius 1 and height 2: `m` segments around, `layers` bands up the
/// side, and flat caps of `rings` concentric rings (a CAD part: a curved side, flat caps,
/// 90° rims).
fn cylinder(m: usize, layers: usize, rings: usize) -> Shape {
    use std::f64::consts::TAU;
    let mut p = Vec::new();
    let mut t = Vec::new();
    let at = |r: f64, k: usize, z: f64| {
        let a = TAU * k as f64 / m as f64;
        Point3::new(r * a.cos(), r * a.sin(), z)
    };
    // The side: layers + 1 circles of radius 1.
    for l in 0..=layers {
        for k in 0..m {
            p.push(at(1.0, k, -1.0 + 2.0 * l as f64 / layers as f64));
        }
    }
    let side = |l: usize, k: usize| (l * m + k % m) as u32;
    for l in 0..layers {
        for k in 0..m {
            let (a, b, c, d) = (
                side(l, k),
                side(l, k + 1),
                side(l + 1, k + 1),
                side(l + 1, k),
            );
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    // The caps: rings of radius j / rings inside the rim, and a centre.
    for (z, rim_layer, up) in [(-1.0, 0, false), (1.0, layers, true)] {
        let first = p.len();
        for j in (1..rings).rev() {
            for k in 0..m {
                p.push(at(j as f64 / rings as f64, k, z));
            }
        }
        let centre = p.len() as u32;
        p.push(Point3::new(0.0, 0.0, z));
        // Ring 0 is the rim (on the side), ring j ≥ 1 the j-th inner one.
        let ring = |j: usize, k: usize| -> u32 {
            if j == 0 {
                side(rim_layer, k)
            } else {
                (first + (j - 1) * m + k % m) as u32
            }
        };
        let mut push = |tri: [u32; 3]| {
            t.push(if up { tri } else { [tri[0], tri[2], tri[1]] });
        };
        for j in 0..rings - 1 {
            for k in 0..m {
                let (a, b, c, d) = (
                    ring(j, k),
                    ring(j, k + 1),
                    ring(j + 1, k + 1),
                    ring(j + 1, k),
                );
                push([a, b, c]);
                push([a, c, d]);
            }
        }
        for k in 0..m {
            push([ring(rings - 1, k), ring(rings - 1, k + 1), centre]);
        }
    }
    (p, t)
}

/// A torus of radii 1 and 0.4, `m × n` quads (smooth, of varying curvature, genus 1).
fn torus(m: usize, n: usize) -> Shape {
    use std::f64::consts::TAU;
    let mut p = Vec::new();
    let mut t = Vec::new();
    for i in 0..m {
        for j in 0..n {
            let (u, v) = (TAU * i as f64 / m as f64, TAU * j as f64 / n as f64);
            let r = 1.0 + 0.4 * v.cos();
            p.push(Point3::new(r * u.cos(), r * u.sin(), 0.4 * v.sin()));
        }
    }
    let id = |i: usize, j: usize| ((i % m) * n + j % n) as u32;
    for i in 0..m {
        for j in 0..n {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (p, t)
}

/// An icosphere subdivided `levels` times, displaced along the radius by
/// `0.03 sin(20x) sin(20y) sin(20z)`: bumps of about nine edges' wavelength at 5 levels, a
/// fine detail of the height of the protocol's larger noise.
fn bumpy_sphere(levels: usize) -> Shape {
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let mut p: Vec<Point3<f64>> = [
        [-1.0, g, 0.0],
        [1.0, g, 0.0],
        [-1.0, -g, 0.0],
        [1.0, -g, 0.0],
        [0.0, -1.0, g],
        [0.0, 1.0, g],
        [0.0, -1.0, -g],
        [0.0, 1.0, -g],
        [g, 0.0, -1.0],
        [g, 0.0, 1.0],
        [-g, 0.0, -1.0],
        [-g, 0.0, 1.0],
    ]
    .map(|[x, y, z]| Point3::from(nalgebra_unit(x, y, z)))
    .to_vec();
    let mut t: Vec<[u32; 3]> = vec![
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
        let mut next = Vec::with_capacity(4 * t.len());
        for [a, b, c] in t {
            let mut m = |u: u32, v: u32| -> u32 {
                *mid.entry((u.min(v), u.max(v))).or_insert_with(|| {
                    let q = (p[u as usize].coords + p[v as usize].coords) / 2.0;
                    p.push(Point3::from(q.normalize()));
                    (p.len() - 1) as u32
                })
            };
            let (ab, bc, ca) = (m(a, b), m(b, c), m(c, a));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        t = next;
    }
    for q in &mut p {
        let bump = 0.03 * (20.0 * q.x).sin() * (20.0 * q.y).sin() * (20.0 * q.z).sin();
        *q = Point3::from(q.coords * (1.0 + bump));
    }
    (p, t)
}

fn nalgebra_unit(x: f64, y: f64, z: f64) -> pss_core::Vector3<f64> {
    pss_core::Vector3::new(x, y, z).normalize()
}
