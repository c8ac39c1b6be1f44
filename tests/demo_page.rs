//! `pss demo`'s pictures and page as a person sees them: every picture that report.json
//! lists exists and is not blank, index.html links each one by a relative path and has no
//! scripts, and headless Chromium draws the page to a screenshot of the window's size that
//! is not a single colour. Chromium is looked for on PATH (chromium, chromium-browser); where
//! it is absent the screenshot is skipped, saying so, unless `PSS_REQUIRE_CHROMIUM=1` (as
//! .ci/run sets, having installed it), which makes its absence a failure.

mod common;

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The browser's window, and so the screenshot's size.
const WINDOW: (u32, u32) = (1200, 2000);

/// A Chromium on PATH.
fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|dir| ["chromium", "chromium-browser"].map(|name| dir.join(name)))
        .find(|p| p.is_file())
}

/// The number of distinct colours in the PNG at `path`, and its size.
fn colours(path: &Path) -> (usize, (u32, u32)) {
    let image = image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8();
    let distinct: HashSet<[u8; 3]> = image.pixels().map(|p| p.0).collect();
    (distinct.len(), image.dimensions())
}

/// Headless Chromium's screenshot of `page` into `shot`, within two minutes.
fn screenshot(browser: &Path, page: &Path, shot: &Path, profile: &Path) {
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("--window-size={},{}", WINDOW.0, WINDOW.1))
        .arg(format!("file://{}", page.display()))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("chromium starts");
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("chromium can be waited for") {
            assert!(status.success(), "chromium failed: {status}");
            return;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("chromium took over two minutes to take the screenshot");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn the_demo_pictures_and_page_are_not_blank() {
    let required = std::env::var_os("PSS_REQUIRE_CHROMIUM").is_some_and(|v| v == "1");
    let browser = chromium();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    common::succeed(&["demo", "--quiet", "-o", out.to_str().unwrap()]);

    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(!page.contains("<script"), "the page needs no scripts");
    let stages = ["mls_projection", "resampling", "denoising", "progressive"];
    for stage in stages {
        let pictures = report["pictures"][stage]
            .as_array()
            .unwrap_or_else(|| panic!("report.json has no pictures of {stage}"));
        assert!(!pictures.is_empty(), "no pictures of {stage}");
        for picture in pictures {
            let file = picture["file"].as_str().unwrap();
            assert!(!file.contains('/'), "{file}: not beside report.json");
            assert!(
                page.contains(&format!("<img src=\"{file}\"")),
                "index.html does not show {file}"
            );
            let (distinct, size) = colours(&out.join(file));
            let listed = picture["size"].as_array().unwrap();
            assert_eq!(
                [size.0, size.1].map(u64::from).to_vec(),
                listed
                    .iter()
                    .map(|v| v.as_u64().unwrap())
                    .collect::<Vec<_>>(),
                "{file}: not the size report.json gives"
            );
            assert!(distinct > 20, "{file}: {distinct} colours, blank");
        }
    }
    let picture_count = |stage: &str| report["pictures"][stage].as_array().map_or(0, Vec::len);
    assert_eq!(picture_count("denoising"), 1, "noisy beside denoised");
    assert!(picture_count("progressive") >= 2, "at least two levels");

    let Some(browser) = browser else {
        assert!(
            !required,
            "PSS_REQUIRE_CHROMIUM=1 but no chromium or chromium-browser is on PATH"
        );
        eprintln!(
            "skipped the page's screenshot: no chromium on PATH (CI installs it and sets \
             PSS_REQUIRE_CHROMIUM=1)"
        );
        return;
    };
    let shot = dir.path().join("page.png");
    let profile = dir.path().join("chromium-profile");
    screenshot(&browser, &out.join("index.html"), &shot, &profile);
    let (distinct, size) = colours(&shot);
    assert_eq!(size, WINDOW, "the screenshot is the window's size");
    // Text on a plain background gives a few dozen colours; the shaded pictures, thousands.
    assert!(
        distinct > 500,
        "the screenshot has {distinct} colours: the page or its pictures did not draw"
    );
}
