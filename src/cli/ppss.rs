//! `pss ppss encode|decode`: progressive point set surfaces (thesis chapter 3).

use std::path::{Path, PathBuf};
use std::time::Instant;

use pss_core::PointCloud;
use pss_io::{Model, WriteOptions};
use pss_ppss::{EncodeOptions, LevelReport, decode, encode, read_info};
use serde::Serialize;

use super::distance::read_points;
use super::mls_params::with_threads;
use super::output;
use super::surface_args::Domain;

/// The subcommands of `pss ppss`.
#[derive(clap::Subcommand, Debug)]
pub enum PpssCommand {
    /// Encode a point set as a progressive point set surface (.ppss).
    Encode(EncodeArgs),
    /// Decode a .ppss file up to a level and write the points.
    Decode(DecodeArgs),
}

/// Arguments of `pss ppss encode`.
#[derive(clap::Args, Debug)]
pub struct EncodeArgs {
    /// The point set to encode (the reference set R).
    pub input: PathBuf,
    /// The .ppss file to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// The bound on each displacement's error, relative to the bounding-box diagonal
    /// (the thesis's Table 3.1 uses 1e-7 to 5e-5).
    #[arg(long, allow_negative_numbers = true)]
    pub error: f64,
    /// Refinement levels (default: until ρ reaches the input's mean spacing).
    #[arg(long)]
    pub levels: Option<usize>,
    /// The seed of the base set's random visiting order.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The reference domain of every plane.
    #[arg(long, value_enum, default_value_t = Domain::Thesis)]
    pub domain: Domain,
    /// The polynomial degree.
    #[arg(long, default_value_t = 2)]
    pub degree: usize,
    /// The neglect radius of the input's surface (default: 3.6 mean spacings).
    #[arg(long, allow_negative_numbers = true)]
    pub radius: Option<f64>,
    /// The base set's weight radius in units of the input's radius (sets P₀'s spacing).
    #[arg(long, allow_negative_numbers = true, default_value_t = EncodeOptions::new(1e-4).base_scale)]
    pub base_scale: f64,
    /// The largest angle between a base point's planes with and without its neighbourhood,
    /// in degrees (section 3.3.2).
    #[arg(long, allow_negative_numbers = true, default_value_t = EncodeOptions::new(1e-4).max_deviation_deg)]
    pub deviation: f64,
    /// Worker threads (default: one per core). The file is the same at any count.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Also print the level table as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Also write the points a decoder regenerates (all levels, with a `level` scalar),
    /// as the encoder computed them: `pss ppss decode` writes the same bytes.
    #[arg(long, value_name = "FILE")]
    pub decoded: Option<PathBuf>,
}

/// Arguments of `pss ppss decode`.
#[derive(clap::Args, Debug)]
pub struct DecodeArgs {
    /// The .ppss file.
    pub input: PathBuf,
    /// Where to write the decoded points (format by extension).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Decode levels 0..=K only (default: every level in the file).
    #[arg(long)]
    pub level: Option<usize>,
    /// Worker threads (default: one per core). The points are the same at any count.
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Runs `pss ppss …`.
pub fn run(command: &PpssCommand, quiet: bool) -> Result<(), String> {
    match command {
        PpssCommand::Encode(a) => with_threads(a.threads, || run_encode(a, quiet).map(|_| ())),
        PpssCommand::Decode(a) => with_threads(a.threads, || run_decode(a, quiet)),
    }
}

/// One row of the encoder's table, as JSON.
#[derive(Serialize, Clone)]
pub struct LevelRow {
    level: usize,
    inserted: usize,
    points: usize,
    bytes: usize,
    bits_per_displacement: f64,
    bits_per_point_so_far: f64,
    bits_per_input_point_so_far: f64,
    error_bound: f64,
    clamped: usize,
    seconds: f64,
}

fn row(r: &LevelReport, bytes_so_far: usize, input: usize, error: f64) -> LevelRow {
    LevelRow {
        level: r.level,
        inserted: r.inserted,
        points: r.total,
        bytes: r.bytes,
        bits_per_displacement: r.bits_per_point,
        bits_per_point_so_far: r.cumulative_bits_per_point,
        bits_per_input_point_so_far: bytes_so_far as f64 * 8.0 / input as f64,
        error_bound: error,
        clamped: r.clamped,
        seconds: r.seconds,
    }
}

fn print_header(quiet: bool) {
    if !quiet {
        eprintln!(
            "{:>5} {:>9} {:>9} {:>10} {:>8} {:>10} {:>10} {:>9} {:>7}",
            "level", "inserted", "points", "bytes", "b/Δ", "b/p (out)", "b/p (in)", "bound", "s"
        );
    }
}

fn print_row(r: &LevelRow, quiet: bool) {
    if !quiet {
        eprintln!(
            "{:>5} {:>9} {:>9} {:>10} {:>8.2} {:>10.2} {:>10.2} {:>9.1e} {:>7.2}",
            r.level,
            r.inserted,
            r.points,
            r.bytes,
            r.bits_per_displacement,
            r.bits_per_point_so_far,
            r.bits_per_input_point_so_far,
            r.error_bound,
            r.seconds
        );
    }
}

/// Encodes `args.input`; returns the rows of the level table.
pub fn run_encode(args: &EncodeArgs, quiet: bool) -> Result<Vec<LevelRow>, String> {
    let options = EncodeOptions {
        levels: args.levels,
        seed: args.seed,
        domain: args.domain.into(),
        degree: args.degree,
        radius: args.radius,
        base_scale: args.base_scale,
        max_deviation_deg: args.deviation,
        ..EncodeOptions::new(args.error)
    };
    options.validate().map_err(|e| e.to_string())?;
    let cloud = read_points(&args.input, quiet)?;
    let points = cloud.positions();
    if !quiet {
        eprintln!(
            "encoding {} points: error bound {:e} of the diagonal, domain {}, degree {}, base scale {}, deviation {}°, seed {}",
            points.len(),
            args.error,
            options.domain.name(),
            options.degree,
            options.base_scale,
            options.max_deviation_deg,
            options.seed
        );
    }
    let start = Instant::now();
    let mut rows = Vec::new();
    let mut bytes_so_far = 5;
    print_header(quiet);
    let encoded = encode(points, &options, &mut |r| {
        bytes_so_far += r.bytes;
        let line = row(r, bytes_so_far, points.len(), args.error);
        print_row(&line, quiet);
        rows.push(line);
    })
    .map_err(|e| format!("{}: {e}", args.input.display()))?;
    pss_io::write_file_atomically(&args.output, &encoded.bytes).map_err(|e| e.to_string())?;
    if let Some(path) = &args.decoded {
        let mut level_of = Vec::with_capacity(encoded.points.len());
        for l in &encoded.levels {
            level_of.resize(l.total, l.level as u8);
        }
        write_points(path, encoded.points.clone(), &level_of)?;
    }
    let clamped: usize = encoded.levels.iter().map(|l| l.clamped).sum();
    if clamped > 0 {
        eprintln!(
            "warning: {clamped} displacements exceeded the largest code and were clamped; their error bound is not met"
        );
    }
    if !quiet {
        eprintln!(
            "wrote {}: {} bytes, {} points from {} ({:.2} bits per output point, {:.2} per input point) in {:.2} s",
            args.output.display(),
            encoded.bytes.len(),
            encoded.points.len(),
            points.len(),
            encoded.bytes.len() as f64 * 8.0 / encoded.points.len() as f64,
            encoded.bytes.len() as f64 * 8.0 / points.len() as f64,
            start.elapsed().as_secs_f64()
        );
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())?
        );
    }
    Ok(rows)
}

fn read_file(path: &Path) -> Result<Vec<u8>, String> {
    std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))
}

fn run_decode(args: &DecodeArgs, quiet: bool) -> Result<(), String> {
    let bytes = read_file(&args.input)?;
    let start = Instant::now();
    let decoded = decode(&bytes, args.level, &mut |level, total| {
        if !quiet {
            eprintln!(
                "level {level}: {total} points ({:.2} s)",
                start.elapsed().as_secs_f64()
            );
        }
    })
    .map_err(|e| format!("{}: {e}", args.input.display()))?;
    let count = decoded.points.len();
    let mut cloud = PointCloud::new(decoded.points).map_err(|e| e.to_string())?;
    cloud
        .set_scalar(
            "level",
            decoded.level_of.iter().map(|&l| f64::from(l)).collect(),
        )
        .map_err(|e| e.to_string())?;
    output::save(
        &args.output,
        &Model::from_points(cloud),
        &WriteOptions::default(),
    )
    .map_err(|e| e.to_string())?;
    if !quiet {
        eprintln!(
            "wrote {}: {count} points of levels 0..={} in {:.2} s",
            args.output.display(),
            decoded.totals.len() - 1,
            start.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// Writes points with their level as a scalar (in `f64`: the decoder's bits).
fn write_points(
    path: &Path,
    points: Vec<pss_core::Point3<f64>>,
    level_of: &[u8],
) -> Result<(), String> {
    let mut cloud = PointCloud::new(points).map_err(|e| e.to_string())?;
    cloud
        .set_scalar("level", level_of.iter().map(|&l| f64::from(l)).collect())
        .map_err(|e| e.to_string())?;
    output::save(path, &Model::from_points(cloud), &WriteOptions::default())
        .map_err(|e| e.to_string())
}

/// `pss info FILE.ppss`: the header and the levels, without decoding.
pub fn info(path: &Path, json: bool) -> Result<(), String> {
    let bytes = read_file(path)?;
    let info = read_info(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    let h = &info.header;
    if json {
        let levels: Vec<_> = info
            .levels
            .iter()
            .map(|l| serde_json::json!({"level": l.level, "rho": l.rho, "radius": l.radius, "points": l.count, "bytes": l.bytes}))
            .collect();
        let v = serde_json::json!({
            "format": "ppss",
            "bytes": info.bytes,
            "input_points": h.input_count,
            "domain": h.domain.name(),
            "degree": h.degree.get(),
            "error_bound": h.error,
            "diagonal": h.diagonal,
            "step": h.step,
            "base_points": h.base_count,
            "base_grid_depth": h.grid.depth,
            "levels_declared": h.levels,
            "levels": levels,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    println!(
        "{}: progressive point set surface (.ppss), {} bytes",
        path.display(),
        info.bytes
    );
    println!(
        "  encoded from {} points; domain {}, degree {}; error bound {:e} of the diagonal {:.6} (step {:.3e})",
        h.input_count,
        h.domain.name(),
        h.degree.get(),
        h.error,
        h.diagonal,
        h.step
    );
    println!(
        "  base set: {} points on a 2^{} grid (cell {:.3e})",
        h.base_count, h.grid.depth, h.grid.cell
    );
    println!(
        "  levels: {} declared, {} present",
        h.levels + 1,
        info.levels.len()
    );
    let mut total = 0;
    for l in &info.levels {
        total += l.count;
        println!(
            "  level {:>2}: +{:>8} points ({:>9} total), {:>9} bytes, rho {}, radius {}",
            l.level,
            l.count,
            total,
            l.bytes,
            super::output::sci(l.rho, 3),
            super::output::sci(l.radius, 3)
        );
    }
    Ok(())
}

/// The error bounds of the demo's PPSS stage, relative to the diagonal.
const DEMO_BOUNDS: [f64; 3] = [1e-4, 1e-5, 1e-6];

/// The demo's PPSS stage: encodes `input` (the bundled bunny) at three error bounds into
/// `output`, decodes each file (checking that the decoder regenerates the encoder's points)
/// and measures the decoded surface against the input's (section 3.5).
pub fn demo_stage(input: &Path, output: &Path, quiet: bool) -> Result<serde_json::Value, String> {
    let cloud = read_points(input, quiet)?;
    let points = cloud.positions();
    let mut runs = Vec::new();
    for bound in DEMO_BOUNDS {
        let start = Instant::now();
        let encoded = encode(points, &EncodeOptions::new(bound), &mut |_| {})
            .map_err(|e| format!("{}: {e}", input.display()))?;
        let encode_s = start.elapsed().as_secs_f64();
        let file = output.join(format!("bunny-{bound:e}.ppss"));
        pss_io::write_file_atomically(&file, &encoded.bytes).map_err(|e| e.to_string())?;
        let start = Instant::now();
        let decoded = decode(&encoded.bytes, None, &mut |_, _| {}).map_err(|e| e.to_string())?;
        let decode_s = start.elapsed().as_secs_f64();
        if decoded.points != encoded.points {
            return Err(format!(
                "{}: the decoder did not regenerate the encoder's points",
                file.display()
            ));
        }
        let distance = super::distance::surface_distance(
            &decoded.points,
            points,
            &[],
            &super::surface_args::SurfaceArgs::default(),
            &pss_mls::resample::DistanceOptions::default(),
            true,
        )?;
        let [mean, _, max] = distance.relative();
        write_points(
            &file.with_extension("ply"),
            decoded.points,
            &decoded.level_of,
        )?;
        let bits = encoded.bytes.len() as f64 * 8.0;
        let base = &encoded.levels[0];
        println!(
            "ppss: bound {bound:.0e}: {} levels, {} points from {}, {} bytes: {:.2} b/p out, {:.2} b/p in (base {} points, {:.1} b/p); MLS error mean {mean:.2e} max {max:.2e} of the diagonal; encode {encode_s:.2} s, decode {decode_s:.2} s",
            encoded.levels.len() - 1,
            encoded.points.len(),
            points.len(),
            encoded.bytes.len(),
            bits / encoded.points.len() as f64,
            bits / points.len() as f64,
            base.total,
            base.bits_per_point,
        );
        runs.push(serde_json::json!({
            "error_bound": bound,
            "file": file.file_name().map(|f| f.to_string_lossy().to_string()),
            "bytes": encoded.bytes.len(),
            "levels": encoded.levels.len() - 1,
            "level_points": encoded.levels.iter().map(|l| l.total).collect::<Vec<_>>(),
            "base_points": base.total,
            "base_bits_per_point": base.bits_per_point,
            "output_points": encoded.points.len(),
            "bits_per_output_point": bits / encoded.points.len() as f64,
            "bits_per_input_point": bits / points.len() as f64,
            "mls_error_mean": mean,
            "mls_error_max": max,
            "encode_seconds": encode_s,
            "decode_seconds": decode_s,
        }));
    }
    Ok(serde_json::Value::Array(runs))
}
