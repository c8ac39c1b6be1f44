//! `pss ppss encode|decode` and `pss info` on .ppss files, end to end: the decoder, in its
//! own process, regenerates the encoder's points bit for bit at any thread count and with
//! or without the AVX2 paths; cut and hostile files give one error line.

mod common;

use common::*;

use std::path::Path;
use std::process::Command;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Encodes the bundled bunny at 1e-5 with two levels into `dir`; the file and the points
/// the encoder says the decoder will regenerate.
fn encode_bunny(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let out = dir.join("bunny.ppss");
    let decoded = dir.join("encoder.ply");
    let err = stderr_of(&[
        "ppss",
        "encode",
        s(&bundled("bunny.ply")),
        "-o",
        s(&out),
        "--error",
        "1e-5",
        "--levels",
        "2",
        "--decoded",
        s(&decoded),
    ]);
    // The level table: a header and one row a level.
    assert!(
        err.contains("b/Δ")
            && err
                .lines()
                .filter(|l| l.trim_start().starts_with('2'))
                .count()
                >= 1,
        "{err}"
    );
    (out, decoded)
}

#[test]
fn a_separate_decoder_process_regenerates_the_encoders_bits() {
    let dir = tempfile::tempdir().unwrap();
    let (file, by_encoder) = encode_bunny(dir.path());
    let expected = std::fs::read(&by_encoder).unwrap();
    for (threads, no_avx2) in [("1", false), ("2", false), ("2", true)] {
        let out = dir.path().join(format!("dec-{threads}-{no_avx2}.ply"));
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_pss"));
        cmd.args([
            "-q",
            "ppss",
            "decode",
            s(&file),
            "-o",
            s(&out),
            "--threads",
            threads,
        ]);
        if no_avx2 {
            cmd.env("PSS_NO_AVX2", "1");
        }
        let run = cmd.output().unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        assert!(
            std::fs::read(&out).unwrap() == expected,
            "threads {threads}, no AVX2 {no_avx2}: other bits"
        );
    }
    // An encoder at another thread count writes the same file.
    let again = dir.path().join("again.ppss");
    succeed(&[
        "-q",
        "ppss",
        "encode",
        s(&bundled("bunny.ply")),
        "-o",
        s(&again),
        "--error",
        "1e-5",
        "--levels",
        "2",
        "--threads",
        "1",
    ]);
    assert!(std::fs::read(&again).unwrap() == std::fs::read(&file).unwrap());
}

#[test]
fn info_shows_the_header_and_levels_and_a_level_prefix_decodes() {
    let dir = tempfile::tempdir().unwrap();
    let (file, _) = encode_bunny(dir.path());
    let text = stdout_of(&["info", s(&file)]);
    assert!(
        text.contains("progressive point set surface") && text.contains("level  2"),
        "{text}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&stdout_of(&["info", s(&file), "--json"])).unwrap();
    assert_eq!(json["levels"].as_array().unwrap().len(), 3);
    assert_eq!(json["input_points"], 35947);
    let one = dir.path().join("one.xyz");
    succeed(&[
        "-q",
        "ppss",
        "decode",
        s(&file),
        "-o",
        s(&one),
        "--level",
        "1",
        // XYZ has no room for the `level` scalar of each point: accepted here.
        "--allow-loss",
    ]);
    let level1: u64 = json["levels"][0]["points"].as_u64().unwrap()
        + json["levels"][1]["points"].as_u64().unwrap();
    let lines = std::fs::read_to_string(&one).unwrap().lines().count() as u64;
    // The level-1 count in the file counts the samples before the encoder's vetoes.
    assert!(lines <= level1 && lines > level1 / 2, "{lines} of {level1}");
}

#[test]
fn cut_corrupt_and_hostile_files_give_one_error_line() {
    let dir = tempfile::tempdir().unwrap();
    let (file, _) = encode_bunny(dir.path());
    let bytes = std::fs::read(&file).unwrap();
    let out = dir.path().join("out.ply");
    let cut = dir.path().join("cut.ppss");
    std::fs::write(&cut, &bytes[..bytes.len() - 10]).unwrap();
    let line = fails_with_one_line(&["ppss", "decode", s(&cut), "-o", s(&out)]);
    assert!(
        line.contains("truncated") && line.contains("--level 1"),
        "{line}"
    );
    assert!(!out.exists(), "a failed decode wrote its output");
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 2] ^= 0x10;
    std::fs::write(&cut, &flipped).unwrap();
    let line = fails_with_one_line(&["ppss", "decode", s(&cut), "-o", s(&out)]);
    assert!(line.contains("CRC"), "{line}");
    std::fs::write(&cut, b"PPSS\x07rest").unwrap();
    let line = fails_with_one_line(&["ppss", "decode", s(&cut), "-o", s(&out)]);
    assert!(line.contains("version 7"), "{line}");
    let line = fails_with_one_line(&["info", s(&cut)]);
    assert!(line.contains("version 7"), "{line}");
    let line = fails_with_one_line(&["ppss", "decode", s(&file), "-o", s(&out), "--level", "5"]);
    assert!(line.contains("level 5"), "{line}");
    let line = fails_with_one_line(&[
        "ppss",
        "encode",
        s(&bundled("bunny.ply")),
        "-o",
        s(&cut),
        "--error",
        "0",
    ]);
    assert!(line.contains("error bound"), "{line}");
}
