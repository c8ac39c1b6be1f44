//! The standing adversarial suite (issue 22): every subcommand against inputs and options
//! a hostile or careless user would give, generated here: empty, tiny, degenerate, lying,
//! truncated, non-finite, far from the origin, huge options, unwritable outputs, a closed
//! stdout and an interrupted write. Every run is held to what pss promises (README, "What
//! pss promises"):
//!
//! - no panic (no exit 101, no "panicked" on stderr) and no hang (each run is killed and
//!   the case fails after [`TIMEOUT`]);
//! - a failure exits non-zero with exactly one `pss: error:` line (warnings may precede it);
//! - no file left behind: no `.pss-io-` temporary file ever, and no output after a failure;
//! - nothing non-finite written: every output that is read back has finite values only;
//! - no silent loss and no silent failure: the cases of the issue fail, and say so.
//!
//! The whole suite runs in well under a minute in release on two cores.

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The longest any one run may take. The slowest case takes about 2 s on two cores.
const TIMEOUT: Duration = Duration::from_secs(60);

/// What a run did.
struct Run {
    status: ExitStatus,
    stderr: String,
    elapsed: Duration,
}

/// Runs `pss args` with its stdout discarded, killing it after [`TIMEOUT`].
fn run(args: &[String]) -> Run {
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_pss"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the pss binary runs");
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut s).ok();
        s
    });
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > TIMEOUT {
            child.kill().ok();
            child.wait().ok();
            panic!("pss {args:?} hung: killed after {TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Run {
        status,
        stderr: reader.join().unwrap(),
        elapsed: start.elapsed(),
    }
}

/// What a case must do.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Expect {
    /// Fail, with one error line.
    Fail,
    /// Succeed.
    Succeed,
    /// Either, held to the rules of a failure when it fails.
    Either,
}

/// Checks the rules of the module documentation for one run whose outputs are `outputs`,
/// in the folder `dir`, and returns the run.
fn check(dir: &Path, args: &[String], outputs: &[PathBuf], expect: Expect) -> Run {
    for o in outputs {
        std::fs::remove_file(o).ok();
    }
    let r = run(args);
    let what = format!("pss {}", args.join(" "));
    assert_ne!(r.status.code(), Some(101), "{what} panicked: {}", r.stderr);
    assert!(!r.stderr.contains("panicked"), "{what}: {}", r.stderr);
    let left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with(".pss-io-"))
        .collect();
    assert!(left.is_empty(), "{what} left {left:?} behind");
    if r.status.success() {
        assert_ne!(expect, Expect::Fail, "{what} succeeded: {}", r.stderr);
        for o in outputs {
            if o.exists() {
                assert_finite(o, &what);
            }
        }
    } else {
        assert_ne!(expect, Expect::Succeed, "{what} failed: {}", r.stderr);
        let errors: Vec<&str> = r.stderr.lines().filter(|l| l.contains("error")).collect();
        assert_eq!(
            errors.len(),
            1,
            "{what}: one error line expected: {}",
            r.stderr
        );
        let e = errors[0];
        // clap's own errors start `error:`; pss's `pss: error:`.
        assert!(
            e.starts_with("pss: error: ") || e.starts_with("error: "),
            "{what}: {e}"
        );
        for o in outputs {
            assert!(!o.exists(), "{what} failed but wrote {}", o.display());
        }
    }
    r
}

/// Reads `path` back and checks that every value in it is finite.
fn assert_finite(path: &Path, what: &str) {
    match path.extension().and_then(|e| e.to_str()) {
        Some("ppss") | Some("png") | Some("gif") => return,
        _ => {}
    }
    let bytes = std::fs::read(path).unwrap();
    let text = String::from_utf8_lossy(&bytes).to_lowercase();
    if !matches!(
        path.extension().and_then(|e| e.to_str()),
        Some("ply") | Some("pcd")
    ) || text.contains("format ascii")
    {
        for bad in ["nan", "inf"] {
            assert!(
                !text
                    .split_ascii_whitespace()
                    .any(|t| t.trim_start_matches('-').starts_with(bad)),
                "{what} wrote `{bad}` into {}",
                path.display()
            );
        }
    }
    let loaded = pss::io::read::<f64>(path)
        .unwrap_or_else(|e| panic!("{what}: its output does not read back: {e}"));
    assert_eq!(
        loaded.info.dropped_non_finite, 0,
        "{what}: non-finite points written"
    );
    let c = &loaded.model.points;
    assert!(
        c.positions()
            .iter()
            .all(|p| p.iter().all(|x| x.is_finite())),
        "{what}: a non-finite position"
    );
    if let Some(n) = c.normals() {
        assert!(
            n.iter().all(|v| v.iter().all(|x| x.is_finite())),
            "{what}: a non-finite normal"
        );
    }
    for s in c.scalars() {
        assert!(
            s.values.iter().all(|x| x.is_finite()),
            "{what}: non-finite {}",
            s.name
        );
    }
}

/// The inputs, written into a temporary folder.
struct Inputs {
    dir: tempfile::TempDir,
}

fn unit_sphere(n: usize) -> Vec<[f64; 3]> {
    // A Fibonacci sphere: deterministic and even.
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let t = golden * i as f64;
            [r * t.cos(), r * t.sin(), z]
        })
        .collect()
}

fn xyz(points: &[[f64; 3]]) -> String {
    points
        .iter()
        .map(|p| format!("{:?} {:?} {:?}\n", p[0], p[1], p[2]))
        .collect()
}

/// Shifts the vertex lines of an OFF text by `t`.
fn shifted_off(text: &str, t: f64) -> String {
    let mut lines = text.lines();
    let mut out = String::new();
    out.push_str(lines.next().unwrap());
    out.push('\n');
    let counts = lines.next().unwrap();
    out.push_str(counts);
    out.push('\n');
    let nv: usize = counts.split_whitespace().next().unwrap().parse().unwrap();
    for (i, l) in lines.filter(|l| !l.trim().is_empty()).enumerate() {
        if i < nv {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            out.push_str(&format!("{:?} {:?} {:?}\n", v[0] + t, v[1] + t, v[2] + t));
        } else {
            out.push_str(l);
            out.push('\n');
        }
    }
    out
}

const HEADER: &str = "ply\nformat ascii 1.0\nelement vertex {N}\nproperty double x\nproperty double y\nproperty double z\nend_header\n";

impl Inputs {
    fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        let w = |name: &str, bytes: &[u8]| std::fs::write(dir.path().join(name), bytes).unwrap();
        let sphere = unit_sphere(500);
        w("sphere.xyz", xyz(&sphere).as_bytes());
        w("empty.xyz", b"");
        w("empty.ply", HEADER.replace("{N}", "0").as_bytes());
        w("empty.off", b"OFF\n0 0 0\n");
        w("one.xyz", b"0.5 0.5 0.5\n");
        w("three.xyz", b"0 0 0\n1 0 0\n0 1 0\n");
        let line: Vec<[f64; 3]> = (0..50).map(|i| [i as f64 * 0.1, 0.0, 0.0]).collect();
        w("collinear.xyz", xyz(&line).as_bytes());
        w("coincident.xyz", xyz(&[[1.0, 2.0, 3.0]; 50]).as_bytes());
        let grid: Vec<[f64; 3]> = (0..100)
            .map(|i| [(i % 10) as f64 * 0.1, (i / 10) as f64 * 0.1, 0.0])
            .collect();
        w("flat.xyz", xyz(&grid).as_bytes());
        // A flat, open mesh and a flat closed one (a doubled square: no volume).
        w(
            "square.off",
            b"OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n",
        );
        w(
            "flat_closed.off",
            b"OFF\n4 4 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n3 2 1 0\n3 3 2 0\n",
        );
        w(
            "tetrahedron.off",
            b"OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n",
        );
        // Lying headers: more vertices declared than held (an error), fewer (a warning).
        let body = "0 0 0\n1 0 0\n0 1 0\n";
        w(
            "lying_more.ply",
            format!("{}{body}", HEADER.replace("{N}", "5")).as_bytes(),
        );
        w(
            "lying_fewer.ply",
            format!("{}{body}0 0 1\n1 1 1\n", HEADER.replace("{N}", "3")).as_bytes(),
        );
        w(
            "lying.off",
            b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n",
        );
        // Binary: the sphere, cut in half, and with garbage after it.
        let mut ply = format!(
            "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty double x\nproperty double y\nproperty double z\nend_header\n",
            sphere.len()
        )
        .into_bytes();
        for p in &sphere {
            for x in p {
                ply.extend_from_slice(&x.to_le_bytes());
            }
        }
        w("truncated.ply", &ply[..ply.len() / 2]);
        let mut garbage = ply.clone();
        garbage.extend_from_slice(b"\x00\xffnot a vertex");
        w("garbage.ply", &garbage);
        w("sphere.ply", &ply);
        // Non-finite values.
        w(
            "nan.xyz",
            format!("{}nan nan nan\ninf 0 0\n", xyz(&sphere)).as_bytes(),
        );
        w("nan.off", b"OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n");
        // Far from the origin: survey coordinates.
        let far: Vec<[f64; 3]> = sphere
            .iter()
            .map(|p| [p[0] + 4.3e6, p[1] + 5.5e6, p[2] + 1e7])
            .collect();
        w("far.xyz", xyz(&far).as_bytes());
        let fandisk = std::fs::read_to_string(common::bundled("fandisk.off")).unwrap();
        w("fandisk.off", fandisk.as_bytes());
        w("far_fandisk.off", shifted_off(&fandisk, 1e7).as_bytes());
        // Not a model at all, and a .ppss that is not one.
        w(
            "binary_noise.ply",
            &(0..4096u32)
                .map(|i| ((i * 2654435761u32) >> 24) as u8)
                .collect::<Vec<_>>(),
        );
        w("bad.ppss", b"PPSS but not really");
        Inputs { dir }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn s(&self, name: &str) -> String {
        self.path(name).to_string_lossy().to_string()
    }
}

/// The point inputs and the mesh inputs of the matrix.
const POINTS: [&str; 15] = [
    "sphere.xyz",
    "empty.xyz",
    "empty.ply",
    "one.xyz",
    "three.xyz",
    "collinear.xyz",
    "coincident.xyz",
    "flat.xyz",
    "lying_more.ply",
    "lying_fewer.ply",
    "truncated.ply",
    "garbage.ply",
    "nan.xyz",
    "far.xyz",
    "binary_noise.ply",
];
const MESHES: [&str; 7] = [
    "empty.off",
    "square.off",
    "flat_closed.off",
    "tetrahedron.off",
    "lying.off",
    "nan.off",
    "far_fandisk.off",
];

/// The commands of the matrix, with `IN` and `OUT` (a `.ply`) to fill in.
fn commands() -> Vec<Vec<&'static str>> {
    vec![
        vec!["info", "IN"],
        vec!["info", "IN", "--json"],
        vec!["convert", "IN", "-o", "OUT"],
        vec!["denoise", "IN", "-o", "OUT"],
        vec!["noise", "IN", "-o", "OUT", "--sigma", "0.3"],
        vec!["compare", "IN", "IN"],
        vec!["project", "IN", "-o", "OUT", "--curvature"],
        vec!["normals", "IN", "-o", "OUT"],
        vec!["curvature", "IN", "-o", "OUT", "--colors"],
        vec!["downsample", "IN", "-o", "OUT", "--count", "20"],
        vec!["upsample", "IN", "-o", "OUT", "--spacing", "0.1"],
        vec!["distance", "IN", "IN", "--samples", "100"],
        vec!["ppss", "encode", "IN", "-o", "OUT.ppss", "--error", "1e-3"],
        vec!["render", "IN", "-o", "OUT.png", "--size", "48x48"],
    ]
}

/// Runs every command of the matrix on `inputs`, each held to the rules, and returns the
/// number of runs.
fn matrix(inputs: &Inputs, names: &[&str]) -> usize {
    let mut runs = 0;
    for name in names {
        for command in commands() {
            let out = inputs.path("out.ply");
            let mut outputs = Vec::new();
            let args: Vec<String> = command
                .iter()
                .map(|a| match *a {
                    "IN" => inputs.s(name),
                    "OUT" => {
                        outputs.push(out.clone());
                        out.to_string_lossy().to_string()
                    }
                    "OUT.ppss" | "OUT.png" => {
                        let p = inputs.path(&format!("out.{}", &a[4..]));
                        outputs.push(p.clone());
                        p.to_string_lossy().to_string()
                    }
                    other => other.to_string(),
                })
                .chain(["--quiet".to_string()])
                .collect();
            check(inputs.dir.path(), &args, &outputs, Expect::Either);
            runs += 1;
        }
    }
    runs
}

#[test]
fn every_command_on_every_point_input_keeps_the_rules() {
    let inputs = Inputs::new();
    let runs = matrix(&inputs, &POINTS);
    assert_eq!(runs, POINTS.len() * commands().len());
}

#[test]
fn every_command_on_every_mesh_input_keeps_the_rules() {
    let inputs = Inputs::new();
    matrix(&inputs, &MESHES);
}

/// Builds an argument list from `&str`s and paths.
macro_rules! args {
    ($($a:expr),* $(,)?) => { vec![$(String::from($a)),*] };
}

#[test]
fn what_cannot_work_fails_and_says_so() {
    let i = Inputs::new();
    let d = i.dir.path();
    let out = i.path("out.ply");
    let o = || out.to_string_lossy().to_string();
    let fail = |args: Vec<String>| {
        check(d, &args, std::slice::from_ref(&out), Expect::Fail);
    };
    // Nothing to work on.
    for empty in ["empty.xyz", "empty.ply", "one.xyz", "coincident.xyz"] {
        fail(args!["project", i.s(empty), "-o", o()]);
        fail(args!["curvature", i.s(empty), "-o", o()]);
        fail(args!["normals", i.s(empty), "-o", o()]);
    }
    fail(args!["project", i.s("collinear.xyz"), "-o", o()]);
    // The cases of the issue: h far too small or large, a compact weight that holds too
    // few neighbours, a reference of 3 points or of collinear points.
    fail(args![
        "project",
        i.s("sphere.xyz"),
        "-o",
        o(),
        "--h",
        "1e-30"
    ]);
    fail(args![
        "project",
        i.s("sphere.xyz"),
        "-o",
        o(),
        "--h",
        "1e30"
    ]);
    fail(args![
        "curvature",
        i.s("sphere.xyz"),
        "-o",
        o(),
        "--h",
        "1e-30"
    ]);
    fail(args![
        "project",
        i.s("sphere.xyz"),
        "-o",
        o(),
        "--weight",
        "cubic",
        "--h",
        "0.01"
    ]);
    fail(args![
        "project",
        i.s("sphere.xyz"),
        "-o",
        o(),
        "--onto",
        i.s("three.xyz")
    ]);
    fail(args![
        "project",
        i.s("sphere.xyz"),
        "-o",
        o(),
        "--onto",
        i.s("collinear.xyz")
    ]);
    fail(args![
        "upsample",
        i.s("sphere.xyz"),
        "-o",
        o(),
        "--spacing",
        "0.1",
        "--radius",
        "1e-9"
    ]);
    // Option values out of range, negative ones included.
    fail(args!["project", i.s("sphere.xyz"), "-o", o(), "--h", "-1"]);
    fail(args![
        "project",
        i.s("sphere.xyz"),
        "-o",
        o(),
        "--min-projected",
        "2"
    ]);
    // A lying header is an error where the file is short, and under --strict where it is
    // long; so are non-finite points under --strict.
    fail(args!["convert", i.s("lying_more.ply"), "-o", o()]);
    fail(args![
        "convert",
        i.s("lying_fewer.ply"),
        "-o",
        o(),
        "--strict"
    ]);
    fail(args!["convert", i.s("lying.off"), "-o", o(), "--strict"]);
    fail(args!["convert", i.s("garbage.ply"), "-o", o(), "--strict"]);
    fail(args!["convert", i.s("nan.xyz"), "-o", o(), "--strict"]);
    fail(args!["convert", i.s("truncated.ply"), "-o", o()]);
    fail(args!["convert", i.s("nan.off"), "-o", o()]);
}

#[test]
fn lying_and_non_finite_inputs_are_read_with_a_warning() {
    let i = Inputs::new();
    let out = i.path("out.ply");
    for (name, words) in [
        ("lying_fewer.ply", "line 11"),
        ("lying.off", "line 7"),
        ("garbage.ply", "bytes after"),
        ("nan.xyz", "2 points with a NaN"),
    ] {
        let args = args!["convert", i.s(name), "-o", out.to_string_lossy(), "--quiet"];
        let r = check(
            i.dir.path(),
            &args,
            std::slice::from_ref(&out),
            Expect::Succeed,
        );
        assert!(
            r.stderr.contains("warning") && r.stderr.contains(words),
            "{name}: {}",
            r.stderr
        );
    }
}

#[test]
fn huge_options_are_refused_at_once() {
    let i = Inputs::new();
    let d = i.dir.path();
    let out = i.path("out.ply");
    let o = out.to_string_lossy().to_string();
    let sphere = i.s("sphere.xyz");
    let fandisk = i.s("fandisk.off");
    for args in [
        args!["project", &sphere, "-o", &o, "--threads", "100000"],
        args!["normals", &sphere, "-o", &o, "--threads", "100000"],
        args![
            "ppss",
            "encode",
            &sphere,
            "-o",
            i.s("x.ppss"),
            "--error",
            "1e-3",
            "--threads",
            "100000"
        ],
        args!["render", &sphere, "-o", i.s("x.png"), "--threads", "100000"],
        args![
            "upsample",
            &sphere,
            "-o",
            &o,
            "--spacing",
            "0.1",
            "--neighbours",
            "100000"
        ],
        args!["denoise", &fandisk, "-o", &o, "--iterations", "1000000000"],
        args!["denoise", &sphere, "-o", &o, "--iterations", "1000000000"],
        args!["downsample", &sphere, "-o", &o, "--count", "1000000000000"],
        args![
            "ppss",
            "encode",
            &sphere,
            "-o",
            i.s("x.ppss"),
            "--error",
            "1e-3",
            "--levels",
            "1000000"
        ],
        args!["upsample", &sphere, "-o", &o, "--spacing", "1e-300"],
    ] {
        let r = check(d, &args, std::slice::from_ref(&out), Expect::Fail);
        assert!(
            r.elapsed < Duration::from_secs(5),
            "{args:?} took {:?}",
            r.elapsed
        );
        if args.iter().any(|a| a == "--spacing") {
            // The value is printed in exponent form, not as 700 digits.
            let line = r.stderr.lines().find(|l| l.contains("error")).unwrap();
            assert!(line.len() < 300, "{line}");
        }
    }
    // Many neighbours, fewer than the bound but more than the points: clamped, and done.
    let args = args![
        "upsample",
        i.s("three.xyz"),
        "-o",
        &o,
        "--spacing",
        "0.3",
        "--neighbours",
        "200"
    ];
    check(d, &args, std::slice::from_ref(&out), Expect::Either);
}

#[test]
fn unwritable_outputs_are_refused_before_the_work() {
    let i = Inputs::new();
    let d = i.dir.path();
    let folder = i.path("a_folder.ply");
    std::fs::create_dir(&folder).unwrap();
    let big = i.s("fandisk.off");
    for target in [
        i.path("missing/folder/out.ply"),
        i.path("out.unknown"),
        i.path("out.las"),
        folder.clone(),
    ] {
        let t = target.to_string_lossy().to_string();
        for args in [
            args!["convert", &big, "-o", &t],
            args!["denoise", &big, "-o", &t, "--iterations", "1000"],
            args!["project", &big, "-o", &t],
            args!["ppss", "decode", i.s("bad.ppss"), "-o", &t],
        ] {
            let outputs: Vec<PathBuf> = if target == folder {
                vec![]
            } else {
                vec![target.clone()]
            };
            let r = check(d, &args, &outputs, Expect::Fail);
            // Before the work: a thousand passes over fandisk would take seconds.
            assert!(
                r.elapsed < Duration::from_secs(2),
                "{args:?}: {:?}",
                r.elapsed
            );
            let file = target.file_name().unwrap().to_string_lossy().to_string();
            assert!(r.stderr.contains(&file), "{args:?}: {}", r.stderr);
        }
    }
    assert!(folder.is_dir(), "the folder is left alone");
    let enc = args![
        "ppss",
        "encode",
        i.s("sphere.xyz"),
        "-o",
        i.s("missing/x.ppss"),
        "--error",
        "1e-3"
    ];
    check(d, &enc, &[], Expect::Fail);
}

#[test]
fn nothing_is_lost_without_a_word() {
    let i = Inputs::new();
    let d = i.dir.path();
    let fandisk = i.s("fandisk.off");
    let sphere = i.s("sphere.xyz");
    for (args, out, lost) in [
        (
            args!["convert", &fandisk, "-o", i.s("f.xyz")],
            "f.xyz",
            "faces",
        ),
        (
            args!["convert", &fandisk, "-o", i.s("f.pcd")],
            "f.pcd",
            "faces",
        ),
        (
            args!["project", &sphere, "-o", i.s("p.xyz"), "--curvature"],
            "p.xyz",
            "k1",
        ),
        (
            args!["project", &sphere, "-o", i.s("p.off"), "--curvature"],
            "p.off",
            "mean_curvature",
        ),
        (
            args!["curvature", &sphere, "-o", i.s("c.xyz"), "--colors"],
            "c.xyz",
            "colours",
        ),
        (
            args!["curvature", &sphere, "-o", i.s("c.obj")],
            "c.obj",
            "gaussian_curvature",
        ),
    ] {
        let target = i.path(out);
        let r = check(d, &args, std::slice::from_ref(&target), Expect::Fail);
        assert!(
            r.stderr.contains(lost) && r.stderr.contains("--allow-loss"),
            "{}",
            r.stderr
        );
        let mut allowed = args.clone();
        allowed.push("--allow-loss".into());
        let r = check(d, &allowed, std::slice::from_ref(&target), Expect::Succeed);
        assert!(
            r.stderr.contains("left out") && r.stderr.contains(lost),
            "{}",
            r.stderr
        );
        if lost == "faces" {
            // Not counted as written.
            assert!(r.stderr.contains(" 0 faces"), "{}", r.stderr);
        }
    }
}

/// Closes the read end of `pss args`'s stdout at once: the program must end without a
/// panic, by success or by SIGPIPE.
fn with_closed_stdout(args: Vec<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_pss"))
        .args(&args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(start.elapsed() < TIMEOUT, "{args:?} hung");
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        assert!(
            status.success() || status.signal() == Some(13),
            "{args:?}: {status:?} {stderr}"
        );
    }
}

#[test]
fn a_closed_stdout_ends_quietly() {
    let i = Inputs::new();
    let sphere = i.s("sphere.xyz");
    let fandisk = i.s("fandisk.off");
    with_closed_stdout(args!["distance", &sphere, &sphere, "--json"]);
    with_closed_stdout(args!["distance", &sphere, &sphere]);
    with_closed_stdout(args!["info", &fandisk, "--json"]);
    with_closed_stdout(args!["info", &fandisk]);
    with_closed_stdout(args!["compare", &fandisk, &fandisk, "--json"]);
    with_closed_stdout(args!["--help"]);
}

#[test]
fn an_interrupted_write_leaves_the_old_output_and_nothing_else() {
    let i = Inputs::new();
    // Large enough that writing takes a good fraction of a second (ascii PLY, 1.5M points).
    let mut text = String::with_capacity(60_000_000);
    for k in 0..1_500_000u64 {
        let x = (k * 2654435761 % 1_000_003) as f64 / 1e6;
        text.push_str(&format!("{x} {} {}\n", 1.0 - x, (k % 1000) as f64 / 1e3));
    }
    let big = i.path("big.xyz");
    std::fs::write(&big, text).unwrap();
    let out = i.path("big.ply");
    #[cfg_attr(not(unix), allow(unused_mut, unused_variables))]
    let mut interruptions = 0;
    #[cfg(unix)]
    for signal in [libc::SIGTERM, libc::SIGINT] {
        std::fs::write(&out, b"precious").unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_pss"))
            .args([
                "convert",
                &i.s("big.xyz"),
                "-o",
                &out.to_string_lossy(),
                "--encoding",
                "ascii",
                "-q",
            ])
            .spawn()
            .unwrap();
        // Wait until the temporary file has data, then interrupt.
        let start = Instant::now();
        let mut interrupted = false;
        while start.elapsed() < TIMEOUT {
            let writing = std::fs::read_dir(i.dir.path())
                .unwrap()
                .filter_map(|e| e.ok())
                .any(|e| {
                    e.file_name().to_string_lossy().starts_with(".pss-io-")
                        && e.metadata().map(|m| m.len() > 0).unwrap_or(false)
                });
            if writing {
                // SAFETY: kill(2) on the child's pid, which is ours and not yet reaped.
                unsafe {
                    libc::kill(child.id() as libc::pid_t, signal);
                }
                interrupted = true;
                break;
            }
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        let status = child.wait().unwrap();
        if !interrupted {
            // The write outran the polling: nothing to test this time, but it must have
            // finished cleanly.
            assert!(status.success());
            continue;
        }
        interruptions += 1;
        assert_eq!(
            status.code(),
            Some(128 + signal),
            "signal {signal}: {status:?}"
        );
        assert_eq!(
            std::fs::read(&out).unwrap(),
            b"precious",
            "the old output is kept"
        );
        let left: Vec<_> = std::fs::read_dir(i.dir.path())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with(".pss-io-"))
            .collect();
        assert!(left.is_empty(), "signal {signal} left {left:?}");
    }
    // A test that never interrupted tested nothing.
    #[cfg(unix)]
    assert!(interruptions > 0, "no write was caught in progress");
}

#[cfg(unix)]
#[test]
fn a_device_without_end_is_an_error_not_a_read_until_memory_runs_out() {
    let i = Inputs::new();
    // Its content is no format; a name that says PLY reads at most 1 GiB of it.
    let args = args!["info", "/dev/zero"];
    let r = check(i.dir.path(), &args, &[], Expect::Fail);
    assert!(r.elapsed < Duration::from_secs(5), "{:?}", r.elapsed);
    assert!(r.stderr.contains("/dev/zero"), "{}", r.stderr);
}

/// Reads the positions of a written file.
fn positions(path: &Path) -> Vec<[f64; 3]> {
    pss::io::read::<f64>(path)
        .unwrap()
        .model
        .points
        .positions()
        .iter()
        .map(|p| [p.x, p.y, p.z])
        .collect()
}

#[test]
fn far_from_the_origin_gives_the_moved_result() {
    let i = Inputs::new();
    let d = i.dir.path();
    // project: the sphere at the origin and at (4.3e6, 5.5e6, 1e7).
    let (a, b) = (i.path("near.ply"), i.path("far.ply"));
    for (input, out) in [("sphere.xyz", &a), ("far.xyz", &b)] {
        let args = args!["project", i.s(input), "-o", out.to_string_lossy(), "-q"];
        check(d, &args, std::slice::from_ref(out), Expect::Succeed);
    }
    let t = [4.3e6, 5.5e6, 1e7];
    let worst = positions(&a)
        .iter()
        .zip(positions(&b))
        .map(|(p, q)| {
            (0..3)
                .map(|k| (q[k] - t[k] - p[k]).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    // The moved input is rounded to ulp(1e7) ≈ 1.9e-9; the library's property test
    // measures 1.3 ε·|t| for the projection. 1e-7 is 50 ulps, a thousandth of the spacing.
    assert!(
        worst < 1e-7,
        "project: the far result is {worst:e} from the moved one"
    );
    // denoise: fandisk at the origin and at +1e7 on every axis.
    let (a, b) = (i.path("near.off"), i.path("far.off"));
    for (input, out) in [("fandisk.off", &a), ("far_fandisk.off", &b)] {
        let args = args!["denoise", i.s(input), "-o", out.to_string_lossy(), "-q"];
        check(d, &args, std::slice::from_ref(out), Expect::Succeed);
    }
    let worst = positions(&a)
        .iter()
        .zip(positions(&b))
        .map(|(p, q)| {
            (0..3)
                .map(|k| (q[k] - 1e7 - p[k]).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    // Measured 6.7e-9 in pss-denoise's far_from_origin test (3 passes); the OFF written at
    // the origin holds single-precision decimals (fandisk is f32 data), whose rounding is
    // up to 2.4e-7 on fandisk's coordinates (about 2 in size). Before the fix: 0.95.
    assert!(
        worst < 1e-6,
        "denoise: the far result is {worst:e} from the moved one"
    );
    let _ = std::io::stdout().flush();
}

/// Runs `pss args` and returns its standard output and standard error.
fn texts(args: Vec<String>) -> (bool, String, String) {
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = common::pss(&refs);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

/// The error line of a failed run of `args` (held to the rules by [`check`]).
fn error_of(dir: &Path, args: Vec<String>) -> String {
    let r = check(dir, &args, &[], Expect::Fail);
    r.stderr
        .lines()
        .find(|l| l.contains("error"))
        .unwrap()
        .to_string()
}

#[test]
fn the_smaller_items_of_the_issue_say_the_right_thing() {
    let i = Inputs::new();
    let d = i.dir.path();
    let w = |name: &str, bytes: &[u8]| std::fs::write(i.path(name), bytes).unwrap();
    // A count of 1e21 is not a count (it was "not a whole number").
    w("count.ply", HEADER.replace("{N}", "1e21").as_bytes());
    let e = error_of(d, args!["info", i.s("count.ply")]);
    assert!(e.contains("`1e21` is not a count"), "{e}");
    // OBJ's index 0 is named as written (it reported vertex 3).
    w("zero.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n");
    let e = error_of(d, args!["info", i.s("zero.obj")]);
    assert!(
        e.contains("line 4") && e.contains("index 0 is out of range"),
        "{e}"
    );
    // OFF's index -1 is negative (it was "not a number").
    w(
        "negative.off",
        b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n",
    );
    let e = error_of(d, args!["info", i.s("negative.off")]);
    assert!(e.contains("line 6") && e.contains("-1 is negative"), "{e}");
    // A LAS cut inside its first point record: no whole position (it was the std
    // library's "failed to fill whole buffer").
    let las = {
        let mut builder = las::Builder::from((1, 2));
        builder.point_format = las::point::Format::new(0).unwrap();
        let mut w = las::Writer::new(
            std::io::Cursor::new(Vec::new()),
            builder.into_header().unwrap(),
        )
        .unwrap();
        for k in 0..5 {
            w.write_point(las::Point {
                x: k as f64,
                ..Default::default()
            })
            .unwrap();
        }
        w.into_inner().unwrap().into_inner()
    };
    w("cut.las", &las[..las.len() - 5 * 20 + 7]);
    let e = error_of(d, args!["info", i.s("cut.las")]);
    assert!(
        e.contains("cut.las") && e.contains("no whole position"),
        "{e}"
    );
    // compare blames the file that lacks faces, the ground truth here.
    let e = error_of(d, args!["compare", i.s("fandisk.off"), i.s("sphere.xyz")]);
    assert!(
        e.contains("sphere.xyz") && e.contains("ground truth") && !e.contains("fandisk"),
        "{e}"
    );
    // A flat ground truth: the volume is n/a, the rest reported (it aborted).
    let (ok, out, err) = texts(args!["compare", i.s("square.off"), i.s("square.off")]);
    assert!(ok, "{err}");
    assert!(out.contains("volume change:  n/a"), "{out}");
    // A quad's triangulation diagonal is not an edge.
    w(
        "quad.off",
        b"OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
    );
    let (ok, out, err) = texts(args!["info", i.s("quad.off"), "--json"]);
    assert!(ok, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(j["mesh"]["edges"], 4, "{out}");
    // noise's help promises what it does: meshes, not clouds, which it refuses.
    let (_, help, _) = texts(args!["noise", "--help"]);
    assert!(!help.contains("cloud"), "{help}");
    let e = error_of(
        d,
        args![
            "noise",
            i.s("sphere.xyz"),
            "-o",
            i.s("n.ply"),
            "--sigma",
            "0.1"
        ],
    );
    assert!(e.contains("needs faces"), "{e}");
    // A negative value after a space is taken as the value, and gets the range error.
    let e = error_of(
        d,
        args![
            "project",
            i.s("sphere.xyz"),
            "-o",
            i.s("p.ply"),
            "--h",
            "-1"
        ],
    );
    assert!(e.contains("--h must be positive"), "{e}");
}

#[test]
fn printed_figures_say_zero_and_missing_in_words() {
    let i = Inputs::new();
    // Coincident points (zero spacings, a zero diagonal) and identical meshes (zero
    // distances): no NaN, no -0, no 0.000e0 in what is printed.
    for args in [
        args!["info", i.s("coincident.xyz")],
        args!["info", i.s("flat_closed.off")],
        args!["compare", i.s("tetrahedron.off"), i.s("tetrahedron.off")],
        args!["compare", i.s("square.off"), i.s("square.off")],
        args![
            "distance",
            i.s("sphere.xyz"),
            i.s("sphere.xyz"),
            "--samples",
            "50"
        ],
        args![
            "downsample",
            i.s("coincident.xyz"),
            "-o",
            i.s("d.ply"),
            "--count",
            "5"
        ],
    ] {
        let (_, out, err) = texts(args.clone());
        // The paths left out: a random folder name could hold any letters.
        let text = format!("{out}{err}").replace(&*i.dir.path().to_string_lossy(), "DIR");
        for bad in ["NaN", "nan ", "-0.0", "-0 ", "0.000e0", "0.000000e0", "inf"] {
            assert!(!text.contains(bad), "{args:?} printed {bad}: {text}");
        }
    }
    let (_, out, _) = texts(args![
        "compare",
        i.s("tetrahedron.off"),
        i.s("tetrahedron.off")
    ]);
    assert!(out.contains("mean 0 (0% of the diagonal)"), "{out}");
    assert!(out.contains("volume change:  0%"), "{out}");
    assert!(
        out.contains("hausdorff:      0 (0% of the diagonal)"),
        "{out}"
    );
    // A tetrahedron's six edges are all sharp (its faces' normals meet at 109.5°).
    assert!(
        out.contains(
            "sharp edges:    0 degrees of dihedral-angle error (mean over the 6 edges above 30°)"
        ),
        "{out}"
    );
}

#[test]
fn render_checks_its_output_before_the_work() {
    let i = Inputs::new();
    let d = i.dir.path();
    let folder = i.path("folder.png");
    std::fs::create_dir(&folder).unwrap();
    let bunny = common::bundled("bunny.ply").to_string_lossy().to_string();
    for (target, words) in [
        (i.path("x.jpg"), "extension"),
        (i.path("x.gif"), "--turntable"),
        (i.path("missing/x.png"), "does not exist"),
        (folder.clone(), "is a folder"),
    ] {
        let t = target.to_string_lossy().to_string();
        let outputs: Vec<PathBuf> = if target == folder {
            vec![]
        } else {
            vec![target.clone()]
        };
        // The bunny's tree takes about 1.5 s to build on two cores: refused before it.
        let args = args!["render", &bunny, "-o", &t, "--size", "400x400"];
        let r = check(d, &args, &outputs, Expect::Fail);
        assert!(
            r.elapsed < Duration::from_millis(700),
            "{t}: {:?}",
            r.elapsed
        );
        assert!(r.stderr.contains(words), "{t}: {}", r.stderr);
    }
    assert!(folder.is_dir());
}
