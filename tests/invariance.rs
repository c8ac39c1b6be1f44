//! Every command's output is invariant under a rigid motion of its input (issue 22): the
//! input is moved by a translation of up to 1e7 per axis (survey coordinates: UTM, ECEF),
//! by a rotation, and by both, each command is run on the moved input with the `pss`
//! binary, and its output, moved back, is compared with the output on the unmoved input.
//!
//! `project` and `denoise` have their own tests of this (the libraries'
//! `far_from_origin.rs`, and tests/adversarial.rs); this file covers the rest: normals,
//! curvature, downsample, upsample, distance, noise, compare, convert, info, ppss encode
//! and decode, and render (where the camera is fitted to the bounds, the image is the same
//! under a translation).
//!
//! The tolerances. The moved input is written in shortest round-trip decimals, so each
//! coordinate at |t| ≈ 1e7 carries up to half an ulp of 1e7, [`ULP_T`] / 2 ≈ 9.3e-10, of
//! rounding that the unmoved input has not, and moving the output back adds as much again.
//! A command that sums about a local origin turns that into an output error of a few such
//! ulps times the conditioning of its computation; one that sums about the world's origin
//! loses everything (an f64 sum of squares at 1e7 keeps 1e-2 of a unit-sized model). Each
//! bound below names the figure it comes from.

mod common;
#[path = "support/psnr.rs"]
mod psnr;
use psnr::psnr;

use std::path::{Path, PathBuf};

use common::{bundled, succeed};

/// The ulp of 1e7 in f64: 2^-29 ≈ 1.86e-9.
const ULP_T: f64 = 1.862645149230957e-9;

type V = [f64; 3];

/// A rigid motion x ↦ R x + t.
#[derive(Clone, Copy, Debug)]
struct Motion {
    name: &'static str,
    r: [[f64; 3]; 3],
    t: V,
}

const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
/// Survey-sized: up to 1e7 on an axis, different on each.
const FAR: V = [4.3e6, -5.5e6, 1e7];

/// The rotation by `angle` about `axis` (Rodrigues).
fn rotation(axis: V, angle: f64) -> [[f64; 3]; 3] {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let [x, y, z] = [axis[0] / n, axis[1] / n, axis[2] / n];
    let (s, c) = angle.sin_cos();
    let k = 1.0 - c;
    [
        [c + x * x * k, x * y * k - z * s, x * z * k + y * s],
        [y * x * k + z * s, c + y * y * k, y * z * k - x * s],
        [z * x * k - y * s, z * y * k + x * s, c + z * z * k],
    ]
}

impl Motion {
    fn translation() -> Self {
        Motion {
            name: "translated by (4.3e6, -5.5e6, 1e7)",
            r: IDENTITY,
            t: FAR,
        }
    }
    fn rotation() -> Self {
        Motion {
            name: "rotated by 0.7 rad about (1, 2, 3)",
            r: rotation([1.0, 2.0, 3.0], 0.7),
            t: [0.0; 3],
        }
    }
    fn both() -> Self {
        Motion {
            name: "rotated and translated",
            r: rotation([-2.0, 1.0, 0.5], 2.1),
            t: FAR,
        }
    }
    /// The three motions of every test.
    fn all() -> [Motion; 3] {
        [Self::translation(), Self::rotation(), Self::both()]
    }
    /// The motion by `r` alone (the identity, for the unmoved input).
    fn rotation_by(r: [[f64; 3]; 3]) -> Self {
        Motion {
            name: "unmoved",
            r,
            t: [0.0; 3],
        }
    }
    fn rotates(&self) -> bool {
        self.r != IDENTITY
    }
    fn vector(&self, v: V) -> V {
        let r = &self.r;
        [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
    }
    fn point(&self, p: V) -> V {
        let v = self.vector(p);
        [v[0] + self.t[0], v[1] + self.t[1], v[2] + self.t[2]]
    }
    /// Rᵀ v.
    fn vector_back(&self, v: V) -> V {
        let r = &self.r;
        [0, 1, 2].map(|i| r[0][i] * v[0] + r[1][i] * v[1] + r[2][i] * v[2])
    }
    /// Rᵀ (q − t).
    fn point_back(&self, q: V) -> V {
        self.vector_back([q[0] - self.t[0], q[1] - self.t[1], q[2] - self.t[2]])
    }
}

fn sub(a: V, b: V) -> V {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: V, b: V) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: V) -> f64 {
    dot(a, a).sqrt()
}
fn dist(a: V, b: V) -> f64 {
    norm(sub(a, b))
}
fn cross(a: V, b: V) -> V {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
/// The angle between two vectors, accurate near 0 (atan2 of sine and cosine, where acos of
/// the cosine would resolve no better than 2e-8).
fn angle(a: V, b: V) -> f64 {
    norm(cross(a, b)).atan2(dot(a, b))
}

/// A closed, bumpy, unit-sized surface (an ellipsoid with waves), sampled at `n` points of
/// a Fibonacci spiral: smooth enough for every command, with no symmetry that would make a
/// command's choices ties.
fn bumpy(n: usize) -> Vec<V> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let s = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            let u = [s * a.cos(), s * a.sin(), z];
            let r = 1.0 + 0.08 * (3.0 * u[0]).sin() * (2.0 * u[1] + 1.0).cos() + 0.05 * u[2];
            [1.2 * r * u[0], 0.9 * r * u[1], 0.7 * r * u[2]]
        })
        .collect()
}

fn write_xyz(path: &Path, points: &[V]) {
    let text: String = points
        .iter()
        .map(|p| format!("{:?} {:?} {:?}\n", p[0], p[1], p[2]))
        .collect();
    std::fs::write(path, text).unwrap();
}

/// An OFF of `points` and the faces (as written in OFF, "3 a b c") `faces`.
fn write_off(path: &Path, points: &[V], faces: &[Vec<usize>]) {
    let mut text = format!("OFF\n{} {} 0\n", points.len(), faces.len());
    for p in points {
        text.push_str(&format!("{:?} {:?} {:?}\n", p[0], p[1], p[2]));
    }
    for f in faces {
        text.push_str(&f.len().to_string());
        for v in f {
            text.push_str(&format!(" {v}"));
        }
        text.push('\n');
    }
    std::fs::write(path, text).unwrap();
}

/// What a written file holds, in f64.
struct Read {
    positions: Vec<V>,
    normals: Option<Vec<V>>,
    scalars: Vec<(String, Vec<f64>)>,
    faces: Vec<Vec<usize>>,
}

fn read(path: &Path) -> Read {
    let loaded = pss::io::read::<f64>(path)
        .unwrap_or_else(|e| panic!("{} does not read back: {e}", path.display()));
    let c = &loaded.model.points;
    Read {
        positions: c.positions().iter().map(|p| [p.x, p.y, p.z]).collect(),
        normals: c
            .normals()
            .map(|n| n.iter().map(|v| [v.x, v.y, v.z]).collect()),
        scalars: c
            .scalars()
            .iter()
            .map(|s| (s.name.clone(), s.values.clone()))
            .collect(),
        faces: loaded
            .model
            .faces
            .iter()
            .map(|f| f.iter().map(|&v| v as usize).collect())
            .collect(),
    }
}

/// A folder with the inputs, unmoved and moved by each motion.
struct Case {
    dir: tempfile::TempDir,
}

impl Case {
    fn new() -> Self {
        Case {
            dir: tempfile::tempdir().unwrap(),
        }
    }
    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
    fn s(&self, name: &str) -> String {
        self.path(name).to_string_lossy().to_string()
    }
}

/// The bundled fandisk mesh (6475 vertices, 12946 triangles, about 1 × 0.5 × 1).
fn fandisk() -> (Vec<V>, Vec<Vec<usize>>) {
    let r = read(&bundled("fandisk.off"));
    (r.positions, r.faces)
}

/// Writes `points` unmoved as `stem.xyz` and moved by each motion as `stem.<k>.xyz`.
fn cloud_inputs(case: &Case, stem: &str, points: &[V], motions: &[Motion]) {
    write_xyz(&case.path(&format!("{stem}.xyz")), points);
    for (k, m) in motions.iter().enumerate() {
        let moved: Vec<V> = points.iter().map(|&p| m.point(p)).collect();
        write_xyz(&case.path(&format!("{stem}.{k}.xyz")), &moved);
    }
}

/// Writes a mesh unmoved as `stem.off` and moved by each motion as `stem.<k>.off`.
fn mesh_inputs(case: &Case, stem: &str, points: &[V], faces: &[Vec<usize>], motions: &[Motion]) {
    write_off(&case.path(&format!("{stem}.off")), points, faces);
    for (k, m) in motions.iter().enumerate() {
        let moved: Vec<V> = points.iter().map(|&p| m.point(p)).collect();
        write_off(&case.path(&format!("{stem}.{k}.off")), &moved, faces);
    }
}

/// Replaces `{IN}` / `{IN2}` with input `k` (`None`: the unmoved one) of the stems, and
/// `{OUT}` with `out`; runs `pss` on it, quietly, and returns its standard output.
fn run(case: &Case, template: &[&str], k: Option<usize>, out: &str) -> String {
    let tag = k.map_or(String::new(), |k| format!(".{k}"));
    let args: Vec<String> = template
        .iter()
        .map(|a| {
            if let Some(rest) = a.strip_prefix("IN:") {
                // IN:stem.ext
                let (stem, ext) = rest.split_once('.').unwrap();
                case.s(&format!("{stem}{tag}.{ext}"))
            } else if *a == "OUT" {
                case.s(out)
            } else {
                a.to_string()
            }
        })
        .chain(["--quiet".to_string()])
        .collect();
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    String::from_utf8(succeed(&refs).stdout).unwrap()
}

/// The largest distance between the reference's points and the moved run's points moved
/// back, point by point (the commands keep the order of their points).
fn worst_point(m: &Motion, reference: &[V], moved: &[V]) -> f64 {
    assert_eq!(reference.len(), moved.len(), "{}: point counts", m.name);
    reference
        .iter()
        .zip(moved)
        .map(|(&p, &q)| dist(p, m.point_back(q)))
        .fold(0.0, f64::max)
}

/// The largest angle (radians) between the reference's normals and the moved run's,
/// turned back, after one global flip of the moved run's normals where that agrees better
/// (the orientation starts from the highest point, which a rotation changes); returns
/// the angle and whether the flip was taken.
fn worst_normal(m: &Motion, reference: &[V], moved: &[V]) -> (f64, bool) {
    let back: Vec<V> = moved.iter().map(|&n| m.vector_back(n)).collect();
    let agreement: f64 = reference.iter().zip(&back).map(|(&a, &b)| dot(a, b)).sum();
    let flip = agreement < 0.0;
    let s = if flip { -1.0 } else { 1.0 };
    let worst = reference
        .iter()
        .zip(&back)
        .map(|(&a, &b)| angle(a, [s * b[0], s * b[1], s * b[2]]))
        .fold(0.0, f64::max);
    (worst, flip)
}

/// Positions that a command keeps (or copies from its input): the moved input rounds each
/// coordinate by at most half an ulp of |t| ≤ 1e7, and moving the output back by as much
/// again, so a kept point is off by at most √3 · ULP_T (analytic).
const KEPT: f64 = 1.7320508075688772 * ULP_T;

/// The named figure of a JSON object, as f64.
fn figure(v: &serde_json::Value, name: &str) -> f64 {
    v[name]
        .as_f64()
        .unwrap_or_else(|| panic!("no figure {name} in {v}"))
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("not JSON ({e}): {text}"))
}

#[test]
fn normals_are_invariant() {
    let case = Case::new();
    let motions = Motion::all();
    cloud_inputs(&case, "bumpy", &bumpy(2000), &motions);
    let t = ["normals", "IN:bumpy.xyz", "-o", "OUT"];
    run(&case, &t, None, "ref.ply");
    let reference = read(&case.path("ref.ply"));
    for (k, m) in motions.iter().enumerate() {
        run(&case, &t, Some(k), "moved.ply");
        let moved = read(&case.path("moved.ply"));
        let p = worst_point(m, &reference.positions, &moved.positions);
        let (a, flip) = worst_normal(
            m,
            reference.normals.as_ref().unwrap(),
            moved.normals.as_ref().unwrap(),
        );
        eprintln!(
            "normals, {}: position {p:e}, angle {a:e}, flipped {flip}",
            m.name
        );
        assert!(p <= KEPT, "normals, {}: a point moved by {p:e}", m.name);
        // Measured 4.4e-9 rad at 1e7 (input rounding of ULP_T over a PCA neighbourhood of
        // about 0.15), 5e-14 under the rotation alone; 1e-7 is 20 times the measured and
        // still 1e5 times below what a sum about the world's origin gives.
        assert!(
            a <= 1e-7,
            "normals, {}: a normal turned by {a:e} rad",
            m.name
        );
    }
}

/// The largest distance from a point of `moved` (moved back) to its nearest in
/// `reference`, both ways: the Hausdorff distance of the two sets, for commands whose
/// output is a set of new points.
fn hausdorff(m: &Motion, reference: &[V], moved: &[V]) -> f64 {
    let back: Vec<V> = moved.iter().map(|&q| m.point_back(q)).collect();
    let one_way = |a: &[V], b: &[V]| {
        a.iter()
            .map(|&p| b.iter().map(|&q| dist(p, q)).fold(f64::INFINITY, f64::min))
            .fold(0.0, f64::max)
    };
    one_way(reference, &back).max(one_way(&back, reference))
}

/// The named scalar of a read file.
fn scalar<'a>(r: &'a Read, name: &str) -> &'a [f64] {
    &r.scalars
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no {name} in the output"))
        .1
}

fn worst_abs(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn curvature_is_invariant() {
    let case = Case::new();
    let motions = Motion::all();
    cloud_inputs(&case, "bumpy", &bumpy(2000), &motions);
    let t = ["curvature", "IN:bumpy.xyz", "-o", "OUT"];
    run(&case, &t, None, "ref.ply");
    let reference = read(&case.path("ref.ply"));
    for (k, m) in motions.iter().enumerate() {
        run(&case, &t, Some(k), "moved.ply");
        let moved = read(&case.path("moved.ply"));
        let p = worst_point(m, &reference.positions, &moved.positions);
        let (a, flip) = worst_normal(
            m,
            reference.normals.as_ref().unwrap(),
            moved.normals.as_ref().unwrap(),
        );
        // A flipped orientation negates the mean curvature and swaps k1 = −k2.
        let sign = if flip { -1.0 } else { 1.0 };
        let get = |name: &str| -> Vec<f64> {
            let of = |n: &str| scalar(&moved, n).iter().map(|x| sign * x).collect();
            match (flip, name) {
                (true, "k1") => of("k2"),
                (true, "k2") => of("k1"),
                (_, "gaussian_curvature") => scalar(&moved, name).to_vec(),
                _ => of(name),
            }
        };
        for name in ["mean_curvature", "gaussian_curvature", "k1", "k2"] {
            let w = worst_abs(scalar(&reference, name), &get(name));
            eprintln!("curvature, {}: {name} off by {w:e}", m.name);
            // Measured 1.2e-7 at 1e7 (curvatures of 1 to 3 over a neighbourhood of 0.15,
            // from inputs rounded by ULP_T: second derivatives amplify the rounding by
            // about 1/h²), 2.6e-14 under the rotation alone; asserted 1e-6.
            assert!(w <= 1e-6, "curvature, {}: {name} off by {w:e}", m.name);
        }
        // The positions are projected (measured 1.1e-9 at 1e7); the normals as in
        // normals_are_invariant (measured 4.4e-9 rad).
        assert!(p <= 10.0 * ULP_T, "curvature, {}: {p:e}", m.name);
        assert!(a <= 1e-7, "curvature, {}: {a:e} rad", m.name);
    }
}

#[test]
fn downsample_is_invariant() {
    let case = Case::new();
    let motions = Motion::all();
    cloud_inputs(&case, "bumpy", &bumpy(2000), &motions);
    for (t, bound) in [
        // The kept points are input points: KEPT (analytic).
        (
            vec!["downsample", "IN:bumpy.xyz", "-o", "OUT", "--count", "600"],
            KEPT,
        ),
        // Projected: measured 2.5e-9 at 1e7; asserted 10 ulps of 1e7, 1.9e-8.
        (
            vec![
                "downsample",
                "IN:bumpy.xyz",
                "-o",
                "OUT",
                "--count",
                "600",
                "--project",
            ],
            10.0 * ULP_T,
        ),
    ] {
        run(&case, &t, None, "ref.ply");
        let reference = read(&case.path("ref.ply"));
        for (k, m) in motions.iter().enumerate() {
            run(&case, &t, Some(k), "moved.ply");
            let moved = read(&case.path("moved.ply"));
            // The same points are kept, in the same order.
            let p = worst_point(m, &reference.positions, &moved.positions);
            eprintln!("{t:?}, {}: {p:e}", m.name);
            assert!(p <= bound, "{t:?}, {}: {p:e}", m.name);
        }
    }
}

/// The largest distance between the MLS surfaces of the written `reference` and of
/// `points` moved back by `m`, by `pss distance` (over every point of `reference`).
fn surface_gap(case: &Case, reference: &str, m: &Motion, points: &[V]) -> f64 {
    let back: Vec<V> = points.iter().map(|&q| m.point_back(q)).collect();
    write_xyz(&case.path("back.xyz"), &back);
    let out = common::stdout_of(&[
        "distance",
        &case.s(reference),
        &case.s("back.xyz"),
        "--json",
        "-q",
    ]);
    let j = json(&out);
    assert_eq!(figure(&j, "failed"), 0.0, "{j}");
    figure(&j, "max")
}

#[test]
fn upsample_is_invariant() {
    let case = Case::new();
    let motions = Motion::all();
    let input = bumpy(600);
    cloud_inputs(&case, "bumpy", &input, &motions);
    let spacing = 0.06;
    let t = [
        "upsample",
        "IN:bumpy.xyz",
        "-o",
        "OUT",
        "--spacing",
        "0.06",
        "--seed",
        "7",
    ];
    run(&case, &t, None, "ref.ply");
    let reference = read(&case.path("ref.ply"));
    for (k, m) in motions.iter().enumerate() {
        run(&case, &t, Some(k), "moved.ply");
        let moved = read(&case.path("moved.ply"));
        // Up-sampling's choices (which circle is refined, which centre is refused) turn on
        // comparisons that the last bit of an input can decide: a shift of 1e-15 changes
        // the inserted points (2040 of them on this input, 2048 with a shift). So what is
        // invariant is what the command promises, not the points: the input is kept, in
        // order; as many points are added, within 2% (measured 0.4%); both sets leave no
        // empty circle above the spacing on the same surface, so each point of one lies
        // within about the spacing of the other (measured 0.054 for 0.06; asserted 1.25
        // × the spacing, the stretch of a circle on a surface tilted by up to 37° from the
        // plane it was measured on); and they sample the same MLS surface (measured 1.5e-4
        // apart, two samplings of one surface fitted again; asserted 1e-3, a sixtieth of
        // the spacing).
        let kept = worst_point(m, &input, &moved.positions[..input.len()]);
        let (a, b) = (
            reference.positions.len() as f64,
            moved.positions.len() as f64,
        );
        let h = hausdorff(m, &reference.positions, &moved.positions);
        let gap = surface_gap(&case, "ref.ply", m, &moved.positions);
        eprintln!(
            "upsample, {}: kept {kept:e}, {a} vs {b} points, hausdorff {h:e}, surface gap {gap:e}",
            m.name
        );
        assert!(kept <= KEPT, "upsample, {}: {kept:e}", m.name);
        assert!(
            (a - b).abs() <= 0.02 * a,
            "upsample, {}: {a} vs {b}",
            m.name
        );
        assert!(h <= 1.25 * spacing, "upsample, {}: {h:e}", m.name);
        assert!(gap <= 1e-3, "upsample, {}: {gap:e}", m.name);
    }
}

#[test]
fn distance_is_invariant() {
    let case = Case::new();
    let motions = Motion::all();
    let a = bumpy(1500);
    // B: the same surface, slightly swollen and sampled elsewhere.
    let b: Vec<V> = bumpy(1700)
        .iter()
        .map(|p| [p[0] * 1.01, p[1] * 1.01, p[2] * 1.02])
        .collect();
    cloud_inputs(&case, "a", &a, &motions);
    cloud_inputs(&case, "b", &b, &motions);
    let t = [
        "distance",
        "IN:a.xyz",
        "IN:b.xyz",
        "--json",
        "--samples",
        "300",
        "--seed",
        "3",
    ];
    let reference = json(&run(&case, &t, None, "-"));
    for (k, m) in motions.iter().enumerate() {
        let moved = json(&run(&case, &t, Some(k), "-"));
        eprintln!("distance, {}: {reference} vs {moved}", m.name);
        assert_eq!(figure(&moved, "failed"), 0.0);
        assert_eq!(figure(&moved, "samples"), 300.0);
        for name in ["mean", "rms", "max"] {
            let (x, y) = (figure(&reference, name), figure(&moved, name));
            if m.rotates() {
                // Each sample starts at a point moved by a random offset drawn in the
                // world's axes: a rotation draws other offsets (of the same law), so the
                // figures agree to their sampling error, not to rounding. Measured
                // relative changes: 1.7e-5 (mean and RMS), 2.9e-4 (max); asserted 100
                // times that.
                let bound = if name == "max" { 3e-2 } else { 2e-3 };
                assert!(
                    (x - y).abs() <= bound * x,
                    "distance, {}: {name} {x:e} vs {y:e}",
                    m.name
                );
            } else {
                // Measured 1.6e-9 (max) at 1e7: projections of points rounded by ULP_T;
                // asserted 10 ulps of 1e7.
                assert!(
                    (x - y).abs() <= 10.0 * ULP_T,
                    "distance, {}: {name} {x:e} vs {y:e}",
                    m.name
                );
            }
        }
        if !m.rotates() {
            // The relative figures' unit, the bounding box's diagonal, turns with the box.
            let (x, y) = (figure(&reference, "diagonal"), figure(&moved, "diagonal"));
            assert!((x - y).abs() <= 10.0 * ULP_T, "{x:e} vs {y:e}");
        }
    }
}

#[test]
fn noise_is_invariant() {
    let case = Case::new();
    let motions = Motion::all();
    let (points, faces) = fandisk();
    mesh_inputs(&case, "fandisk", &points, &faces, &motions);
    for (direction, rotation_too) in [("normal", true), ("random", false)] {
        let t = [
            "noise",
            "IN:fandisk.off",
            "-o",
            "OUT",
            "--sigma",
            "0.3",
            "--seed",
            "5",
            "--direction",
            direction,
        ];
        run(&case, &t, None, "ref.off");
        let reference = read(&case.path("ref.off"));
        for (k, m) in motions.iter().enumerate() {
            if m.rotates() && !rotation_too {
                // Random directions are drawn in the world's axes: a rotated mesh gets
                // other directions of the same law (measured 1.5e-2 apart), as it should
                // for a seeded protocol whose numbers must not change.
                continue;
            }
            run(&case, &t, Some(k), "moved.off");
            let moved = read(&case.path("moved.off"));
            let p = worst_point(m, &reference.positions, &moved.positions);
            eprintln!("noise along {direction}s, {}: {p:e}", m.name);
            // Measured 2.2e-9 at 1e7: the input's and the output's rounding (KEPT, twice
            // over as the offsets are added to the rounded point); asserted 2 × KEPT.
            assert!(p <= 2.0 * KEPT, "noise, {}: {p:e}", m.name);
            assert_eq!(moved.faces, reference.faces);
        }
    }
}

#[test]
fn compare_is_invariant() {
    let case = Case::new();
    let motions = Motion::all();
    let (points, faces) = fandisk();
    // The "denoised" mesh: fandisk with a deterministic bump of up to 1% of its size.
    let bumped: Vec<V> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let w = 0.01 * ((i as f64) * 0.7).sin();
            [p[0] + w, p[1] - 0.5 * w, p[2] + 0.3 * w]
        })
        .collect();
    mesh_inputs(&case, "truth", &points, &faces, &motions);
    mesh_inputs(&case, "bumped", &bumped, &faces, &motions);
    let t = ["compare", "IN:bumped.off", "IN:truth.off", "--json"];
    let reference = json(&run(&case, &t, None, "-"));
    for (k, m) in motions.iter().enumerate() {
        let moved = json(&run(&case, &t, Some(k), "-"));
        eprintln!("compare, {}: {reference} vs {moved}", m.name);
        // Measured at 1e7: distances 5e-10, the normal error 5e-8 degrees (face normals
        // from edges rounded by ULP_T, over edges of 0.02: 1e-7 rad at most), the volume
        // change 3e-8 percentage points (a volume about a local origin, off by the area
        // times ULP_T). Asserted: 10 ulps of 1e7, 1e-5 degrees, 1e-6 points.
        for (name, bound) in [
            ("mean_distance", 10.0 * ULP_T),
            ("rms_distance", 10.0 * ULP_T),
            ("max_distance", 10.0 * ULP_T),
            ("normal_error_deg", 1e-5),
            ("volume_change_percent", 1e-6),
            // A maximum distance as the three above; dihedral angles from the same face
            // normals as the normal error.
            ("hausdorff", 10.0 * ULP_T),
            ("sharp_edge_error_deg", 1e-5),
        ] {
            let (x, y) = (figure(&reference, name), figure(&moved, name));
            assert!(
                (x - y).abs() <= bound,
                "compare, {}: {name} {x:e} vs {y:e}",
                m.name
            );
        }
    }
}

#[test]
fn convert_is_invariant() {
    let case = Case::new();
    let motions = Motion::all();
    let (points, faces) = fandisk();
    mesh_inputs(&case, "fandisk", &points, &faces, &motions);
    for ext in ["ply", "off", "obj", "xyz", "pcd"] {
        for (k, m) in motions.iter().enumerate() {
            let out = format!("moved.{ext}");
            let mut t = vec!["convert", "IN:fandisk.off", "-o", "OUT"];
            if matches!(ext, "xyz" | "pcd") {
                t.push("--allow-loss");
            }
            run(&case, &t, Some(k), &out);
            let input = read(&case.path(&format!("fandisk.{k}.off")));
            let moved = read(&case.path(&out));
            // Survey coordinates need every bit of an f64 (a float32 property would move
            // them by up to 0.5): the conversion is exact.
            assert!(
                input.positions == moved.positions,
                "convert to {ext}, {}: the positions changed",
                m.name
            );
            if matches!(ext, "ply" | "off" | "obj") {
                assert_eq!(input.faces, moved.faces, "convert to {ext}");
            }
        }
    }
}

#[test]
fn info_is_invariant() {
    let case = Case::new();
    let motions = Motion::all();
    let (points, faces) = fandisk();
    mesh_inputs(&case, "fandisk", &points, &faces, &motions);
    let t = ["info", "IN:fandisk.off", "--json"];
    let reference = json(&run(&case, &t, None, "-"));
    for (k, m) in motions.iter().enumerate() {
        let moved = json(&run(&case, &t, Some(k), "-"));
        eprintln!("info, {}: {reference} vs {moved}", m.name);
        assert_eq!(moved["points"], reference["points"]);
        for count in [
            "faces",
            "edges",
            "components",
            "boundary_loops",
            "genus",
            "closed",
            "manifold",
            "problem_count",
            "isolated_vertices",
        ] {
            assert_eq!(moved["mesh"][count], reference["mesh"][count], "{count}");
        }
        // Means of lengths from coordinates rounded by ULP_T: within √3 · ULP_T of the
        // reference (measured 2e-12 and 5e-12); the volume about a local origin (area
        // 2.8 times ULP_T, measured 4e-11). Asserted 10 ulps of 1e7.
        for (x, y) in [
            (
                figure(&reference, "mean_spacing"),
                figure(&moved, "mean_spacing"),
            ),
            (
                figure(&reference["mesh"], "mean_edge_length"),
                figure(&moved["mesh"], "mean_edge_length"),
            ),
            (
                figure(&reference["mesh"], "volume"),
                figure(&moved["mesh"], "volume"),
            ),
        ] {
            assert!(
                (x - y).abs() <= 10.0 * ULP_T,
                "info, {}: {x} vs {y}",
                m.name
            );
        }
        if !m.rotates() {
            // The box moves with the model (it turns with a rotation).
            let b = |j: &serde_json::Value, c: &str, i: usize| {
                j["bounding_box"][c][i].as_f64().unwrap()
            };
            for c in ["min", "max"] {
                for i in 0..3 {
                    let d = b(&moved, c, i) - m.t[i] - b(&reference, c, i);
                    assert!(d.abs() <= ULP_T, "info, {}: {c}[{i}] off by {d:e}", m.name);
                }
            }
        }
    }
}

#[test]
fn ppss_is_invariant() {
    let case = Case::new();
    let motions = Motion::all();
    cloud_inputs(&case, "bumpy", &bumpy(2000), &motions);
    let enc = [
        "ppss",
        "encode",
        "IN:bumpy.xyz",
        "-o",
        "OUT",
        "--error",
        "1e-3",
        "--json",
    ];
    run(&case, &enc, None, "ref.ppss");
    let decode = |from: &str, to: &str| {
        succeed(&["ppss", "decode", &case.s(from), "-o", &case.s(to), "-q"]);
        read(&case.path(to))
    };
    let decoded = decode("ref.ppss", "ref.ply");
    // How far the unmoved decoding's surface lies from the input's.
    let own = surface_gap(
        &case,
        "bumpy.xyz",
        &Motion::rotation_by(IDENTITY),
        &decoded.positions,
    );
    for (k, m) in motions.iter().enumerate() {
        run(&case, &enc, Some(k), "moved.ppss");
        let back = decode("moved.ppss", "moved.ply");
        // Under a translation, point for point: measured 6.6e-9 at 1e7 (four levels of
        // projections of points rounded by ULP_T); asserted 10 ulps of 1e7. Before format
        // version 2 the spacing test turned on the rounding of lifted positions, and 1 to
        // 2 of the 840 insertions of level 2 changed (points 2.1 apart in order).
        //
        // A rotation turns the input against the octree of the base set, whose cells are
        // aligned with the axes: another base set, another sampling. What is asserted then
        // is what the format promises: as many points within 2% (measured 0.4%), and a
        // surface as close to the input's as the unmoved decoding's (measured 0.97 to 1.0
        // times its 3.3e-3; asserted 1.5 times: another sampling, not a worse one).
        let (a, b) = (decoded.positions.len() as f64, back.positions.len() as f64);
        let gap = surface_gap(&case, "bumpy.xyz", m, &back.positions);
        if !m.rotates() {
            let p = worst_point(m, &decoded.positions, &back.positions);
            eprintln!("ppss, {}: point for point {p:e}", m.name);
            assert!(p <= 10.0 * ULP_T, "ppss, {}: {p:e}", m.name);
        }
        eprintln!(
            "ppss, {}: {a} vs {b} points, from the input's surface {gap:e} (unmoved {own:e})",
            m.name
        );
        assert!((a - b).abs() <= 0.02 * a, "ppss, {}: {a} vs {b}", m.name);
        assert!(
            gap <= 2.0 * own + 1e-3 * 2.0,
            "ppss, {}: {gap:e} vs {own:e}",
            m.name
        );
    }
}

#[test]
fn render_is_invariant_under_translation() {
    // The default camera is fitted to the bounding box and looks along fixed axes, so the
    // image is invariant under a translation only (a rotation shows another side).
    let case = Case::new();
    let motions = [Motion::translation()];
    let (points, faces) = fandisk();
    mesh_inputs(&case, "fandisk", &points, &faces, &motions);
    cloud_inputs(&case, "bumpy", &bumpy(2000), &motions);
    for (input, mode) in [
        ("IN:bumpy.xyz", "patches"),
        ("IN:bumpy.xyz", "splats"),
        ("IN:bumpy.xyz", "points"),
        ("IN:fandisk.off", "mesh"),
    ] {
        let t = [
            "render", input, "-o", "OUT", "--size", "128x128", "--mode", mode,
        ];
        run(&case, &t, None, "ref.png");
        run(&case, &t, Some(0), "moved.png");
        let a = image::open(case.path("ref.png")).unwrap().into_rgb8();
        let b = image::open(case.path("moved.png")).unwrap().into_rgb8();
        let differ = a.pixels().zip(b.pixels()).filter(|(x, y)| x != y).count();
        let p = psnr(a.as_raw(), b.as_raw());
        eprintln!("render {mode}: {differ} pixels differ, {p:.2} dB");
        // Drawn about the box's centre, the moved model differs from the unmoved one by
        // the input's rounding, 1e-9 of its size: a pixel changes only where an edge or a
        // depth test falls within that. Measured 0 pixels (1 for the mesh) of 16384;
        // asserted at most 16 (0.1%). Drawn in f32 at 1e7, it was 16 dB off.
        assert!(
            differ <= 16,
            "render {mode}: {differ} pixels differ ({p:.2} dB)"
        );
    }
}
