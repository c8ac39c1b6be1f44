//! `pss noise`, `pss denoise` and `pss compare` end to end (thesis chapter 4) on the bundled
//! fandisk, and their one-line errors. Skipped, with a printed reason, where fandisk is
//! absent.

mod common;

use common::*;

use std::path::{Path, PathBuf};

fn fandisk() -> Option<PathBuf> {
    let path = bundled("fandisk.off");
    if path.is_file() {
        Some(path)
    } else {
        println!("skipped: {} is absent", path.display());
        None
    }
}

/// `pss compare --json`'s mean face-normal error, in degrees.
fn normal_error(denoised: &Path, truth: &Path) -> f64 {
    let json = stdout_of(&[
        "compare",
        denoised.to_str().unwrap(),
        truth.to_str().unwrap(),
        "--json",
        "--quiet",
    ]);
    let value: serde_json::Value = serde_json::from_str(&json).unwrap();
    value["normal_error_deg"].as_f64().expect("a normal error")
}

#[test]
fn the_noise_rule_and_the_default_beat_the_thesis_defaults_and_taubin_on_noisy_fandisk() {
    let Some(clean) = fandisk() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let noisy = path("noisy.off");
    succeed(&[
        "noise",
        clean.to_str().unwrap(),
        "-o",
        &noisy,
        "--sigma",
        "0.4",
        "--seed",
        "2",
    ]);
    let run = |name: &str, extra: &[&str]| {
        let out = path(name);
        let mut args = vec!["denoise", noisy.as_str(), "-o", out.as_str()];
        args.extend_from_slice(extra);
        let err = stderr_of(&args);
        (normal_error(Path::new(&out), &clean), err)
    };
    let input = normal_error(Path::new(&noisy), &clean);
    let (defaults, _) = run("defaults.off", &["--method", "bilateral"]);
    let (rule, said) = run("rule.off", &["--adaptive"]);
    let (taubin, _) = run("taubin.off", &["--method", "taubin", "--iterations", "60"]);
    // The same rule, spelled out flag by flag, is the same filter.
    let (spelled, _) = run(
        "spelled.off",
        &["--normal-sigma", "0.5", "--relax", "--adaptive"],
    );
    eprintln!(
        "fandisk at 0.4: noisy {input:.2}°, defaults {defaults:.2}°, rule {rule:.2}°, taubin {taubin:.2}°"
    );
    // Measured: 35.18°, 12.31°, 8.87°, 10.14° (the library's fandisk test has the table).
    assert!(
        rule < defaults && rule < taubin,
        "{rule} vs {defaults}, {taubin}"
    );
    assert!(rule < 0.3 * input, "{input} -> {rule}");
    assert_eq!(rule, spelled);
    assert!(said.contains("mean-shift normals"), "{said}");
    // The command's default, guided normal filtering, beats them all here: measured 4.91°
    // (bilateral normals 5.20°), 4.0° below the noise rule; the bound asks 0.8 of the
    // rule's error (7.10°).
    let (default, said) = run("default.off", &[]);
    let (bnf, _) = run("bnf.off", &["--method", "bilateral-normals"]);
    eprintln!("default (guided) {default:.2}°, bilateral normals {bnf:.2}°");
    assert!(
        default < 0.8 * rule && default < taubin,
        "{default} vs {rule}, {taubin}"
    );
    assert!(bnf < taubin, "{bnf} vs {taubin}");
    assert!(said.contains("guided normals"), "{said}");
}

#[test]
fn every_filter_is_listed_and_bilateral_options_pick_the_bilateral_filter() {
    let help = stdout_of(&["denoise", "--help"]);
    for method in [
        "guided",
        "bilateral-normals",
        "bilateral",
        "laplacian",
        "taubin",
        "mls",
    ] {
        assert!(help.contains(method), "{method} missing from {help}");
    }
    let Some(clean) = fandisk() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.off");
    let (input, output) = (clean.to_str().unwrap(), out.to_str().unwrap());
    // An option of the thesis's filter without --method runs that filter.
    let said = stderr_of(&["denoise", input, "-o", output, "--adaptive"]);
    assert!(said.contains("bilateral(σc="), "{said}");
    // With another method it is an error, not silently ignored.
    let line = fails_with_one_line(&[
        "denoise",
        input,
        "-o",
        output,
        "--method",
        "guided",
        "--sigma-s",
        "0.1",
        "--quiet",
    ]);
    assert!(line.contains("--method bilateral"), "{line}");
}

#[test]
fn bad_denoise_parameters_are_one_line_errors() {
    let Some(clean) = fandisk() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.off");
    let (input, output) = (clean.to_str().unwrap(), out.to_str().unwrap());
    for sigma in [
        "--normal-sigma=0",
        "--normal-sigma=-1",
        "--normal-sigma=nan",
    ] {
        let line = fails_with_one_line(&["denoise", input, "-o", output, sigma, "--quiet"]);
        assert!(line.contains("normal-sigma"), "{line}");
    }
    let line = fails_with_one_line(&[
        "denoise",
        input,
        "-o",
        output,
        "--filtered-normals",
        "5",
        "--normal-sigma",
        "0.5",
        "--quiet",
    ]);
    assert!(line.contains("--filtered-normals"), "{line}");
    assert!(!out.exists(), "a failed run writes nothing");
}
