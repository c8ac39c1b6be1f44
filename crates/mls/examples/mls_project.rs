//! Projects every point of a cloud onto its MLS surface, times it, and writes the projected
//! points with their normals: the Rust side of the PCL comparison in
//! `benches/peers/pcl_mls/run.sh`.
//!
//! ```text
//! cargo run --release -p pss-mls --example mls_project -- INPUT OUTPUT \
//!     [--radius R | --neighbours K] [--degree 2] [--domain fixed|pca|thesis|thesis-onplane]
//!     [--h H] [--threads N] [--f32] [--octree THETA] [--repeat N]
//! ```
//!
//! The radius is the weight's neglect distance, by default with the Gaussian's h = R/2.63
//! (θ = 10⁻³ at R); `--h H` sets h instead, the Gaussian then cut off at R (`--h R` gives
//! PCL's weight, e^{-d²/R²} within R). `--neighbours K` takes R as the mean distance to the
//! K-th nearest neighbour. The peak heap in use during
//! the projection, beyond what was allocated before it (the input, its index and the
//! surface), is counted by a global allocator and printed per point.

use std::path::PathBuf;
use std::time::Instant;

use pss_core::prelude::KdTreeIndex;
use pss_core::{Point3, PointCloud, Real, Vector3};
use pss_mls::octree::Octree;
use pss_mls::surface::neighbour_radius;
use pss_mls::{
    Degree, FixedPlane, Gaussian, MlsSurface, NormalStep, PcaPlane, ReferenceDomain, ThesisSolver,
    Weight,
};

#[path = "support/counting_alloc.rs"]
mod counting_alloc;

struct Args {
    input: PathBuf,
    output: PathBuf,
    radius: Option<f64>,
    h: Option<f64>,
    neighbours: usize,
    degree: usize,
    domain: String,
    threads: usize,
    f32: bool,
    octree: Option<f64>,
    repeat: usize,
}

fn parse() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut args = Args {
        input: it.next().ok_or("missing INPUT")?.into(),
        output: it.next().ok_or("missing OUTPUT")?.into(),
        radius: None,
        h: None,
        neighbours: 50,
        degree: 2,
        domain: "thesis".into(),
        threads: 1,
        f32: false,
        octree: None,
        repeat: 1,
    };
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        let num = |v: String| v.parse::<f64>().map_err(|e| format!("{flag}: {e}"));
        match flag.as_str() {
            "--radius" => args.radius = Some(num(value()?)?),
            "--h" => args.h = Some(num(value()?)?),
            "--neighbours" => args.neighbours = num(value()?)? as usize,
            "--degree" => args.degree = num(value()?)? as usize,
            "--domain" => args.domain = value()?,
            "--threads" => args.threads = num(value()?)? as usize,
            "--octree" => args.octree = Some(num(value()?)?),
            "--repeat" => args.repeat = (num(value()?)? as usize).max(1),
            "--f32" => args.f32 = true,
            other => return Err(format!("unknown option {other}")),
        }
    }
    Ok(args)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = parse().map_err(|e| format!("{e}\nusage: mls_project INPUT OUTPUT [options]"))?;
    rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build_global()?;
    if args.f32 {
        run::<f32>(&args)
    } else {
        run::<f64>(&args)
    }
}

fn run<S: Real>(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let points = pss_io::read::<S>(&args.input)?
        .model
        .points
        .positions()
        .to_vec();
    let index = KdTreeIndex::new(&points);
    let radius = match args.radius {
        Some(r) => S::of_f64(r),
        None => neighbour_radius(&points, &index, args.neighbours)?,
    };
    let weight = match args.h {
        Some(h) => {
            let r = radius.as_f64();
            Gaussian::with_threshold(S::of_f64(h), (-(r * r) / (h * h)).exp())?
        }
        None => Gaussian::from_radius(radius)?,
    };
    let degree = Degree::new(args.degree)?;
    let thesis = |normal_step| ThesisSolver {
        normal_step,
        ..ThesisSolver::default()
    };
    match args.domain.as_str() {
        "fixed" => go(args, &points, &index, weight, FixedPlane, degree),
        "pca" => go(args, &points, &index, weight, PcaPlane, degree),
        "thesis" => go(
            args,
            &points,
            &index,
            weight,
            thesis(NormalStep::AtQ),
            degree,
        ),
        "thesis-onplane" => go(
            args,
            &points,
            &index,
            weight,
            thesis(NormalStep::OnPlane),
            degree,
        ),
        other => Err(format!("unknown domain {other}").into()),
    }
}

fn go<S: Real, D: ReferenceDomain<S>>(
    args: &Args,
    points: &[Point3<S>],
    index: &KdTreeIndex<S>,
    weight: Gaussian<S>,
    domain: D,
    degree: Degree,
) -> Result<(), Box<dyn std::error::Error>> {
    let octree = match args.octree {
        Some(theta) => {
            let start = Instant::now();
            let tree = Octree::new(points, theta)?;
            eprintln!(
                "octree θ = {theta}: {} nodes, {:.1} B/point, built in {:.3} s",
                tree.node_count(),
                tree.heap_bytes() as f64 / points.len() as f64,
                start.elapsed().as_secs_f64()
            );
            Some(tree)
        }
        None => None,
    };
    let mut surface = MlsSurface::new(points, index, weight, domain, degree)?;
    if let Some(tree) = &octree {
        surface = surface.with_source(tree)?;
    }
    let (out, normals, failed) = project(args, &surface, points)?;
    let mut cloud = PointCloud::new(out)?;
    cloud.set_normals(Some(normals))?;
    pss_io::write(
        &args.output,
        &pss_io::Model::from_points(cloud),
        &pss_io::WriteOptions::default(),
    )?;
    eprintln!("{failed} of {} projections failed", points.len());
    Ok(())
}

type Output<S> = (Vec<Point3<S>>, Vec<Vector3<S>>, usize);

fn project<S: Real, D: ReferenceDomain<S>>(
    args: &Args,
    surface: &MlsSurface<'_, S, KdTreeIndex<S>, Gaussian<S>, D>,
    points: &[Point3<S>],
) -> Result<Output<S>, Box<dyn std::error::Error>> {
    let before = counting_alloc::start();
    let mut best = f64::INFINITY;
    let mut results = Vec::new();
    for _ in 0..args.repeat {
        drop(results);
        let start = Instant::now();
        results = surface.project_points(points, None)?;
        best = best.min(start.elapsed().as_secs_f64());
    }
    let peak = counting_alloc::peak_since(before);
    let n = points.len();
    println!(
        "pss-mls {} {} degree {} radius {:.6e} threads {}: {n} points in {best:.3} s = {:.0} points/s; peak heap beyond input {:.1} B/point",
        args.domain,
        S::NAME,
        args.degree,
        surface.weight().radius().as_f64(),
        args.threads,
        n as f64 / best,
        peak as f64 / n as f64,
    );
    let mut failed = 0;
    let (mut out, mut normals) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for (r, p) in results.into_iter().zip(points) {
        match r {
            Ok((q, m)) => {
                out.push(q);
                normals.push(m);
            }
            Err(_) => {
                failed += 1;
                out.push(*p);
                normals.push(Vector3::zeros());
            }
        }
    }
    Ok((out, normals, failed))
}
