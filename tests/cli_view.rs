//! `pss view` as a person would use it, under Xvfb (feature `gpu`): the window opens on
//! Mesa's software Vulkan, the scripted camera turns once round the bunny, and the window's
//! settled frame shows the model: not blank, not one colour, and the same picture as
//! `pss render` draws from that camera with the software rasteriser.
//!
//! Without Xvfb or a Vulkan driver the test says so and passes, unless `PSS_REQUIRE_GPU=1`
//! (set by `.ci/run`, which installs both).
#![cfg(feature = "gpu")]

mod common;
#[path = "support/psnr.rs"]
mod psnr;
use psnr::psnr;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::bundled;

const PSS: &str = env!("CARGO_BIN_EXE_pss");

fn required() -> bool {
    std::env::var("PSS_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

/// An X server on a display of its own, killed when dropped.
struct Xvfb {
    child: Child,
    display: String,
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn xvfb() -> Option<Xvfb> {
    for n in 0..20 {
        let number = 70 + (std::process::id() as usize + n) % 200;
        if Path::new(&format!("/tmp/.X11-unix/X{number}")).exists() {
            continue;
        }
        let child = Command::new("Xvfb")
            .args([
                format!(":{number}"),
                "-screen".into(),
                "0".into(),
                "640x480x24".into(),
                "-nolisten".into(),
                "tcp".into(),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .ok()?;
        let server = Xvfb {
            child,
            display: format!(":{number}"),
        };
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(10) {
            if Path::new(&format!("/tmp/.X11-unix/X{number}")).exists() {
                return Some(server);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    None
}

/// Runs `command` to its end or for at most `limit`, and returns its status and stderr.
fn run_with_limit(mut command: Command, limit: Duration) -> (bool, String) {
    let mut child = command
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
            return (status.success(), err);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("{command:?} ran past {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn the_viewer_shows_the_model_under_xvfb() {
    let Some(x) = xvfb() else {
        assert!(!required(), "PSS_REQUIRE_GPU=1 but Xvfb does not start");
        eprintln!("SKIPPED: the viewer test, no Xvfb");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let runtime = dir.path().join("xdg");
    std::fs::create_dir(&runtime).unwrap();
    let shot = dir.path().join("view.png");
    let bunny = bundled("bunny.ply");
    let mut view = Command::new(PSS);
    view.args(["view", bunny.to_str().unwrap(), "--size", "256x256"])
        .args(["--orbit", "6", "--screenshot", shot.to_str().unwrap()])
        .env("DISPLAY", &x.display)
        .env("XDG_RUNTIME_DIR", &runtime);
    let (ok, err) = run_with_limit(view, Duration::from_secs(180));
    if !ok && err.contains("no GPU adapter") && !required() {
        eprintln!("SKIPPED: the viewer test, {err}");
        return;
    }
    assert!(ok, "pss view failed: {err}");
    // It says what it drew on, and how long its frames took.
    assert!(
        err.contains(" on ") && err.contains("moving frames at half detail"),
        "{err}"
    );
    let shown = image::open(&shot).unwrap().into_rgb8();
    assert_eq!(shown.dimensions(), (256, 256));
    let background = shown.pixels().filter(|p| p.0 == [255, 255, 255]).count();
    let covered = 1.0 - background as f64 / (256.0 * 256.0);
    // The bunny fills about 40% of its default view.
    assert!(
        (0.2..0.8).contains(&covered),
        "{covered:.3} of the window covered"
    );
    let mut colours: Vec<[u8; 3]> = shown.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 100, "{} colours", colours.len());

    // The scripted orbit ends where it began, at the default camera of `pss render`.
    let reference = dir.path().join("render.png");
    let mut render = Command::new(PSS);
    render
        .args(["render", bunny.to_str().unwrap(), "--size", "256x256", "-o"])
        .arg(&reference);
    let (ok, err) = run_with_limit(render, Duration::from_secs(120));
    assert!(ok, "{err}");
    let reference = image::open(&reference).unwrap().into_rgb8();
    let p = psnr(reference.as_raw(), shown.as_raw());
    eprintln!("the window against pss render: {p:.2} dB");
    // Measured 52 dB (the back-ends' agreement, see crates/render/tests/backends.rs); a
    // window that shows another view, mode or light falls far below 35.
    assert!(p > 35.0, "{p:.2} dB");
}
