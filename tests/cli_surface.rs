//! The MLS surface's options, one set for every command that builds a surface (`project`,
//! `curvature`, `downsample`, `upsample`, `distance`, `render`, and `view` with the `gpu`
//! feature): the same spellings everywhere, `--h` and `--radius` tied by the weight and
//! exclusive, the old spellings still accepted, one default said in one way, and options a
//! command cannot use refused. On every 10th point of the bundled bunny (3,595 points).

mod common;

use common::*;

use std::path::{Path, PathBuf};

use pss_io::{Model, WriteOptions};

/// The commands that build an MLS surface, with what each needs besides its input and
/// output (`distance` takes a second set instead of an output).
const SURFACE_COMMANDS: &[&str] = &[
    "project",
    "curvature",
    "downsample",
    "upsample",
    "distance",
    "render",
    #[cfg(feature = "gpu")]
    "view",
];

/// The surface options, as `--help` names them.
const OPTIONS: [&str; 6] = [
    "--h <H>",
    "--radius <R>",
    "--weight <WEIGHT>",
    "--epsilon <E>",
    "--degree <DEGREE>",
    "--domain <DOMAIN>",
];

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Every 10th point of the bundled bunny, as a PLY in `dir`.
fn bunny(dir: &Path) -> PathBuf {
    let source = pss_io::read::<f64>(&bundled("bunny.ply"))
        .unwrap()
        .model
        .points;
    let indices: Vec<usize> = (0..source.len()).step_by(10).collect();
    let path = dir.join("bunny.ply");
    pss_io::write(
        &path,
        &Model::from_points(source.select(&indices).unwrap()),
        &WriteOptions::default(),
    )
    .unwrap();
    path
}

/// The command line of `command` on `input` (and `other`, for `distance`) writing `out`
/// (a PNG for `render`), with the options it requires.
fn line<'a>(command: &'a str, input: &'a str, other: &'a str, out: &'a str) -> Vec<&'a str> {
    match command {
        "distance" => vec![command, input, other],
        "downsample" => vec![command, input, "-o", out, "--count", "3000"],
        "upsample" => vec![command, input, "-o", out, "--spacing", "0.004"],
        "view" => vec![command, input],
        _ => vec![command, input, "-o", out],
    }
}

/// The output file of `command` in `dir`, named after `name`.
fn output(dir: &Path, command: &str, name: &str) -> PathBuf {
    let ext = if command == "render" { "png" } else { "ply" };
    dir.join(format!("{command}-{name}.{ext}"))
}

/// The text of option `option` in `help`: from its name to the next option's.
fn section<'a>(help: &'a str, option: &str) -> &'a str {
    let start = help
        .find(option)
        .unwrap_or_else(|| panic!("{option} in {help}"));
    let rest = &help[start + option.len()..];
    let end = rest.find("\n      --").unwrap_or(rest.len());
    &rest[..end]
}

#[test]
fn every_surface_command_takes_the_same_options() {
    for command in SURFACE_COMMANDS {
        let help = stdout_of(&[command, "--help"]);
        assert!(help.contains("MLS surface:"), "{command}: {help}");
        for option in OPTIONS {
            assert!(help.contains(option), "{command} lacks {option}: {help}");
        }
        // The old spelling is said, and the per-command default domain shown.
        let domain = section(&help, "--domain <DOMAIN>");
        assert!(domain.contains("`--frame`"), "{command}: {domain}");
        assert!(domain.contains("kept until 0.2"), "{command}: {domain}");
        let default = if ["downsample", "upsample"].contains(command) {
            "[default: pca]"
        } else {
            "[default: thesis]"
        };
        assert!(domain.contains(default), "{command}: {domain}");
        assert!(
            section(&help, "--weight <WEIGHT>").contains("[default: gaussian]"),
            "{command}"
        );
        assert!(
            section(&help, "--degree <DEGREE>").contains("[default: 2]"),
            "{command}"
        );
    }
    // `pss normals` fits no surface: it takes the scale alone.
    let help = stdout_of(&["normals", "--help"]);
    for option in ["--h <H>", "--radius <R>"] {
        assert!(help.contains(option), "normals lacks {option}");
    }
    for option in ["--weight", "--epsilon", "--degree", "--domain"] {
        assert!(!help.contains(option), "normals offers {option}: {help}");
    }
}

#[test]
fn h_and_radius_together_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    // Refused while parsing, before the (missing) input is looked at.
    let missing = dir.path().join("missing.ply");
    for command in SURFACE_COMMANDS.iter().copied().chain(["normals"]) {
        let out = output(dir.path(), command, "both");
        let mut args = line(command, s(&missing), s(&missing), s(&out));
        args.extend(["--h", "0.01", "--radius", "0.03"]);
        let run = pss(&args);
        assert!(!run.status.success(), "{command}");
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(
            err.contains("'--h <H>' cannot be used with '--radius <R>'"),
            "{command}: {err}"
        );
    }
}

#[test]
fn radius_and_h_give_the_same_surface() {
    let dir = tempfile::tempdir().unwrap();
    let input = bunny(dir.path());
    let radius = 0.012_f64;
    // h = radius / √ln(1/τ), pss-mls's relation, printed so that it parses back exactly.
    let gaussian_h = pss_mls::Weight::h(&pss_mls::Gaussian::<f64>::from_radius(radius).unwrap());
    for (command, weight, h) in [
        ("project", "gaussian", gaussian_h),
        ("project", "cubic", radius),
        ("project", "interpolating", gaussian_h),
        ("curvature", "gaussian", gaussian_h),
        ("downsample", "gaussian", gaussian_h),
        ("downsample", "cubic", radius),
        ("render", "gaussian", gaussian_h),
    ] {
        let (r, h) = (radius.to_string(), h.to_string());
        let bytes = |flag: &str, value: &str| {
            let out = output(dir.path(), command, &format!("{weight}-{}", &flag[2..]));
            let mut args = line(command, s(&input), "", s(&out));
            args.extend([flag, value, "-q"]);
            if command != "render" {
                args.extend(["--weight", weight]);
            }
            stderr_of(&args);
            std::fs::read(&out).unwrap()
        };
        assert!(
            bytes("--radius", &r) == bytes("--h", &h),
            "{command} --weight {weight}: --radius {r} and --h {h} differ"
        );
    }
}

#[test]
fn old_spellings_still_run_and_give_the_same_output() {
    let dir = tempfile::tempdir().unwrap();
    let input = bunny(dir.path());
    for command in ["project", "curvature", "downsample", "render"] {
        for (old, new) in [
            (["--frame", "full"], ["--domain", "thesis"]),
            (["--frame", "fixed"], ["--domain", "fixed"]),
            (["--domain", "full"], ["--domain", "thesis"]),
        ] {
            let bytes = |spelling: [&str; 2], name: &str| {
                let out = output(dir.path(), command, name);
                let mut args = line(command, s(&input), "", s(&out));
                args.extend(spelling);
                args.push("-q");
                stderr_of(&args);
                std::fs::read(&out).unwrap()
            };
            assert!(
                bytes(old, "old") == bytes(new, "new"),
                "{command}: {old:?} and {new:?} differ"
            );
        }
    }
    // And `pss distance`, whose output is its report.
    let report = |spelling: &[&str]| {
        let mut args = vec!["distance", s(&input), s(&input), "--json", "-q"];
        args.extend(spelling);
        stdout_of(&args)
    };
    assert_eq!(
        report(&["--frame", "full"]),
        report(&["--domain", "thesis"])
    );
}

/// The line in which a command says the default h it chose, `label` (`surface A: `)
/// aside.
fn default_line(err: &str, label: &str) -> String {
    err.lines()
        .find_map(|l| l.strip_prefix(label).filter(|l| l.starts_with("h = ")))
        .unwrap_or_else(|| panic!("no default h in {err}"))
        .to_string()
}

#[test]
fn one_default_said_the_same_way_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let input = bunny(dir.path());
    let mut said = Vec::new();
    for command in SURFACE_COMMANDS.iter().filter(|c| **c != "view") {
        let out = output(dir.path(), command, "default");
        let err = stderr_of(&line(command, s(&input), s(&input), s(&out)));
        let label = if *command == "distance" {
            "surface A: "
        } else {
            ""
        };
        said.push((command, default_line(&err, label)));
    }
    let first = &said[0].1;
    assert!(
        first.contains(", radius = ")
            && first.contains("(default: 3.6 × mean spacing ")
            && first.ends_with("; gaussian weight: h = radius / 2.628)"),
        "{first}"
    );
    for (command, line) in &said {
        assert_eq!(line, first, "{command}");
    }
    // `pss normals` too, its PCA's weight being the Gaussian.
    let out = dir.path().join("normals.ply");
    let err = stderr_of(&["normals", s(&input), "-o", s(&out)]);
    assert_eq!(&default_line(&err, ""), first);
    // Given --h or --radius, nothing is said of a default.
    let err = stderr_of(&["project", s(&input), "-o", s(&out), "--radius", "0.01"]);
    assert!(!err.contains("default"), "{err}");
}

#[test]
fn options_a_command_cannot_use_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let input = bunny(dir.path());
    // ε without the interpolating weight, on every surface command.
    for command in SURFACE_COMMANDS {
        let out = output(dir.path(), command, "epsilon");
        let mut args = line(command, s(&input), s(&input), s(&out));
        args.extend(["--epsilon", "0.1"]);
        let e = fails_with_one_line(&args);
        assert!(e.contains("--weight interpolating"), "{command}: {e}");
        assert!(!out.exists(), "{command}");
    }
    // The renderer's tree has the Gaussian weight and no PCA plane.
    let png = dir.path().join("r.png");
    for (option, value, says) in [
        ("--weight", "cubic", "Gaussian weight only"),
        ("--domain", "pca", "thesis or fixed"),
    ] {
        let e = fails_with_one_line(&["render", s(&input), "-o", s(&png), option, value]);
        assert!(e.contains(says), "{e}");
    }
    // `pss normals` does not offer what it cannot use.
    let out = dir.path().join("n.ply");
    let run = pss(&["normals", s(&input), "-o", s(&out), "--degree", "1"]);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("unexpected argument '--degree'"));
}

#[test]
fn the_resampling_commands_take_every_weight() {
    let dir = tempfile::tempdir().unwrap();
    let input = bunny(dir.path());
    let down = dir.path().join("down.ply");
    for weight in [
        &["--weight", "cubic"][..],
        &["--weight", "interpolating", "--epsilon", "0.2"],
    ] {
        let mut args = line("downsample", s(&input), "", s(&down));
        args.extend(weight);
        args.push("-q");
        stderr_of(&args);
        assert_eq!(
            pss_io::read::<f64>(&down).unwrap().model.points.len(),
            3000,
            "{weight:?}"
        );
        let mut args = vec!["distance", s(&input), s(&down), "--json", "-q"];
        args.extend(weight);
        let v: serde_json::Value = serde_json::from_str(&stdout_of(&args)).unwrap();
        let mean = v["mean_relative"].as_f64().unwrap();
        assert!(mean > 0.0 && mean < 1e-2, "{weight:?}: {v}");
    }
}
