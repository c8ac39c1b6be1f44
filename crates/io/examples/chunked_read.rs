//! Times a whole read against a chunked read of the same file, for the figures of a
//! chunked reader; run each under `/usr/bin/time -f '%e s %M kB'` for the peak memory.
//!
//! ```text
//! cargo run --release -p pss-io --example chunked_read -- make OUT.pcd POINTS [ENCODING]
//! cargo run --release -p pss-io --example chunked_read -- whole FILE
//! cargo run --release -p pss-io --example chunked_read -- chunks FILE [MAX]
//! ```
//!
//! `make` writes a point set of `POINTS` points with normals (`f32`) on a wavy sphere, in
//! the format of the extension (PCD: `binary` unless `ascii` or `binary_compressed` is
//! given; LAS or LAZ, through the `las` crate: point format 3, positions to 1e-6, colours
//! and intensity, no normals). `whole` reads it with `pss_io::read::<f64>`, `chunks` with `PointChunks::<f64>`
//! in chunks of `MAX` points (default 262144); both print the count and a checksum of the
//! positions' bits, which agree.

use std::path::Path;
use std::time::Instant;

use pss_core::{Point3, PointCloud, Polygons, Vector3};
use pss_io::stream::PointChunks;
use pss_io::{Model, PcdEncoding, WriteOptions};

fn checksum(cloud: &PointCloud<f64>, sum: &mut u64) {
    for p in cloud.positions() {
        for v in [p.x, p.y, p.z] {
            *sum = sum.rotate_left(5) ^ v.to_bits();
        }
    }
}

/// Writes `positions` as LAS (or LAZ, by the extension) of point format 3.
fn write_las(path: &Path, positions: &[Point3<f32>]) -> Result<(), Box<dyn std::error::Error>> {
    let mut builder = las::Builder::from((1, 2));
    builder.point_format = las::point::Format::new(3)?;
    builder.point_format.is_compressed = path.extension().is_some_and(|e| e == "laz");
    for t in [
        &mut builder.transforms.x,
        &mut builder.transforms.y,
        &mut builder.transforms.z,
    ] {
        t.scale = 1e-6;
    }
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut w = las::Writer::new(file, builder.into_header()?)?;
    for (i, p) in positions.iter().enumerate() {
        w.write_point(las::Point {
            x: f64::from(p.x),
            y: f64::from(p.y),
            z: f64::from(p.z),
            intensity: (i % 65536) as u16,
            color: Some(las::Color::new(i as u16, 0x8000, 0xff00)),
            gps_time: Some(i as f64),
            ..Default::default()
        })?;
    }
    w.close()?;
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: chunked_read make OUT POINTS [ENCODING] | whole FILE | chunks FILE [MAX]";
    let (command, path) = match (args.first(), args.get(1)) {
        (Some(c), Some(p)) => (c.as_str(), Path::new(p)),
        _ => return Err(usage.into()),
    };
    let start = Instant::now();
    match command {
        "make" => {
            let n: usize = args.get(2).ok_or(usage)?.parse()?;
            let encoding = match args.get(3).map(String::as_str) {
                None | Some("binary") => PcdEncoding::Binary,
                Some("ascii") => PcdEncoding::Ascii,
                Some("binary_compressed") => PcdEncoding::BinaryCompressed,
                Some(other) => return Err(format!("unknown encoding {other}").into()),
            };
            let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
            let (mut positions, mut normals) = (Vec::with_capacity(n), Vec::with_capacity(n));
            for i in 0..n {
                let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
                let r = (1.0 - z * z).sqrt();
                let t = golden * i as f32;
                let d = Vector3::new(r * t.cos(), r * t.sin(), z);
                let radius = 1.0 + 0.05 * (7.0 * t).sin() * z;
                positions.push(Point3::from(d * radius));
                normals.push(d);
            }
            if matches!(
                path.extension().and_then(|e| e.to_str()),
                Some("las" | "laz")
            ) {
                write_las(path, &positions)?;
                println!("wrote {n} points");
                return Ok(());
            }
            let mut points = PointCloud::<f32>::new(positions)?;
            points.set_normals(Some(normals))?;
            let model = Model {
                points,
                faces: Polygons::new(),
            };
            let options = WriteOptions {
                pcd_encoding: encoding,
                ..Default::default()
            };
            pss_io::write(path, &model, &options)?;
            println!("wrote {n} points");
        }
        "whole" => {
            let loaded = pss_io::read::<f64>(path)?;
            let mut sum = 0;
            checksum(&loaded.model.points, &mut sum);
            println!("{} points, checksum {sum:016x}", loaded.model.points.len());
        }
        "chunks" => {
            let max: usize = match args.get(2) {
                Some(m) => m.parse()?,
                None => 1 << 18,
            };
            let mut reader = PointChunks::<f64>::open(path)?;
            let (mut count, mut sum) = (0, 0);
            while let Some(chunk) = reader.next_chunk(max)? {
                count += chunk.len();
                checksum(&chunk, &mut sum);
            }
            println!("{count} points, checksum {sum:016x}");
        }
        _ => return Err(usage.into()),
    }
    eprintln!("{command}: {:.2} s", start.elapsed().as_secs_f64());
    Ok(())
}
