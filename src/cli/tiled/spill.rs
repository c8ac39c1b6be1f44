//! The tiles of a streamed run: spill files in a hidden folder beside the output, one per
//! tile with the points of its data, one per tile with its results, and one with every
//! point's other attributes in input order; the results are merged back into input order
//! and streamed to the output.

use std::collections::BinaryHeap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use pss_core::tiles::TilePlan;
use pss_core::{Point3, PointCloud, Vector3};
use pss_io::WriteOptions;
use pss_io::stream::{PointChunkWriter, PointChunks};

use super::super::project::CurvatureScalar;
use super::CHUNK;
use super::survey::Survey;
use super::work::{TileData, TileResults, TileStore};

/// The bytes of one point's attributes in the attribute file: colour, confidence, scalars.
pub(super) fn attribute_record_len(attributes: &PointCloud<f64>) -> usize {
    let colour = if attributes.colors().is_some() { 3 } else { 0 };
    let confidence = if attributes.confidence().is_some() {
        8
    } else {
        0
    };
    colour + confidence + 8 * attributes.scalars().len()
}

/// One point of a tile's spill file: its index in the input, position and normal.
const SPILL_RECORD: usize = 8 + 24 + 24;

/// The spill files of the tiles, in a hidden folder that is removed when dropped, or by
/// the signal handler ([`pss_io::exit_removing_temporaries`]).
pub(super) struct Spill {
    dir: tempfile::TempDir,
    plan: TilePlan,
    /// Whether the results carry the four curvatures.
    curvature: bool,
    _pending: pss_io::PendingTemporary,
}

impl Spill {
    fn data_path(&self, tile: usize) -> PathBuf {
        self.dir.path().join(format!("tile-{tile}.points"))
    }

    fn result_path(&self, tile: usize) -> PathBuf {
        self.dir.path().join(format!("tile-{tile}.results"))
    }

    /// Every point's colour, confidence and scalars, in input order.
    fn attribute_path(&self) -> PathBuf {
        self.dir.path().join("attributes")
    }
}

/// Reads the input again and writes each point into the spill file of every tile whose
/// data hold it.
pub(super) fn spill(
    path: &Path,
    plan: TilePlan,
    beside: &Path,
    attributes: &PointCloud<f64>,
    curvature: bool,
) -> Result<Spill, String> {
    let folder = match beside.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let dir = tempfile::Builder::new()
        .prefix(".pss-tiles-")
        .tempdir_in(folder)
        .map_err(|e| {
            format!(
                "{}: cannot make a folder for the tiles: {e}",
                folder.display()
            )
        })?;
    let pending = pss_io::PendingTemporary::register(dir.path());
    let spill = Spill {
        dir,
        plan,
        curvature,
        _pending: pending,
    };
    let io = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
    let mut files = Vec::with_capacity(spill.plan.tiles().len());
    for t in 0..spill.plan.tiles().len() {
        let p = spill.data_path(t);
        let f = File::create(&p).map_err(|e| io(&p, e))?;
        files.push(BufWriter::with_capacity(1 << 16, f));
    }
    let attribute_len = attribute_record_len(attributes);
    let mut attribute_file = if attribute_len > 0 {
        let p = spill.attribute_path();
        Some(BufWriter::with_capacity(
            1 << 16,
            File::create(&p).map_err(|e| io(&p, e))?,
        ))
    } else {
        None
    };
    let mut chunks = PointChunks::<f64>::open(path).map_err(|e| e.to_string())?;
    let mut index = 0u64;
    let mut near = Vec::new();
    let mut record = [0u8; SPILL_RECORD];
    let mut extra = Vec::with_capacity(attribute_len);
    while let Some(chunk) = chunks.next_chunk(CHUNK).map_err(|e| e.to_string())? {
        let normals = chunk.normals();
        for (k, p) in chunk.positions().iter().enumerate() {
            if let Some(f) = &mut attribute_file {
                extra.clear();
                if let Some(c) = chunk.colors() {
                    extra.extend_from_slice(&c[k]);
                }
                if let Some(c) = chunk.confidence() {
                    extra.extend_from_slice(&c[k].to_le_bytes());
                }
                for a in chunk.scalars() {
                    extra.extend_from_slice(&a.values[k].to_le_bytes());
                }
                f.write_all(&extra)
                    .map_err(|e| io(&spill.attribute_path(), e))?;
            }
            record[..8].copy_from_slice(&index.to_le_bytes());
            put(&mut record[8..32], &p.coords);
            put(
                &mut record[32..],
                &normals.map_or_else(Vector3::zeros, |n| n[k]),
            );
            spill.plan.tiles_near(p, &mut near);
            for &t in &near {
                files[t]
                    .write_all(&record)
                    .map_err(|e| io(&spill.data_path(t), e))?;
            }
            index += 1;
        }
    }
    for (t, f) in files.into_iter().enumerate() {
        f.into_inner()
            .map_err(|e| io(&spill.data_path(t), e.into_error()))?;
    }
    if let Some(f) = attribute_file {
        f.into_inner()
            .map_err(|e| io(&spill.attribute_path(), e.into_error()))?;
    }
    Ok(spill)
}

fn put(out: &mut [u8], v: &Vector3<f64>) {
    for a in 0..3 {
        out[8 * a..8 * a + 8].copy_from_slice(&v[a].to_le_bytes());
    }
}

fn get(bytes: &[u8]) -> Vector3<f64> {
    let f = |a: usize| f64::from_le_bytes(bytes[8 * a..8 * a + 8].try_into().expect("8 bytes"));
    Vector3::new(f(0), f(1), f(2))
}

/// One result record: index, point, normal, and the four curvatures where asked for.
fn result_record_len(curvature: bool) -> usize {
    8 + 24 + 24 + if curvature { 32 } else { 0 }
}

impl TileStore for Spill {
    fn plan(&self) -> &TilePlan {
        &self.plan
    }

    fn load(&self, tile: usize) -> Result<TileData, String> {
        let spill = self;
        let path = spill.data_path(tile);
        let file = File::open(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let n = file
            .metadata()
            .map_or(0, |m| m.len() as usize / SPILL_RECORD);
        let mut reader = BufReader::with_capacity(1 << 16, file);
        let mut data = TileData {
            indices: Vec::with_capacity(n),
            positions: Vec::with_capacity(n),
            normals: Vec::with_capacity(n),
            core: Vec::with_capacity(n),
        };
        let mut record = [0u8; SPILL_RECORD];
        for _ in 0..n {
            reader
                .read_exact(&mut record)
                .map_err(|e| format!("{}: {e}", path.display()))?;
            let p = Point3::from(get(&record[8..32]));
            data.indices
                .push(u64::from_le_bytes(record[..8].try_into().expect("8 bytes")));
            data.core.push(spill.plan.tile_of(&p) == tile);
            data.positions.push(p);
            data.normals.push(get(&record[32..]));
        }
        Ok(data)
    }

    fn release(&self, tile: usize) {
        std::fs::remove_file(self.data_path(tile)).ok();
    }

    fn keep(&mut self, tile: usize, results: TileResults<'_>) -> Result<(), String> {
        let path = self.result_path(tile);
        let io = |e: std::io::Error| format!("{}: {e}", path.display());
        let mut w = BufWriter::with_capacity(1 << 16, File::create(&path).map_err(io)?);
        let mut record = vec![0u8; result_record_len(self.curvature)];
        for (k, index) in results.indices.iter().enumerate() {
            record[..8].copy_from_slice(&index.to_le_bytes());
            put(&mut record[8..32], &results.positions[k].coords);
            put(&mut record[32..56], &results.normals[k]);
            if self.curvature {
                let c = results.projections[k]
                    .as_ref()
                    .map_or([0.0; 4], |p| p.curvature);
                for (a, v) in c.iter().enumerate() {
                    record[56 + 8 * a..64 + 8 * a].copy_from_slice(&v.to_le_bytes());
                }
            }
            w.write_all(&record).map_err(io)?;
        }
        w.into_inner().map_err(|e| io(e.into_error()))?;
        Ok(())
    }
}

/// The output's attributes: normals, the input's colours, confidence and scalars, and the
/// curvatures where asked for (replacing input scalars of their names), on an empty cloud:
/// the order of the in-memory run, which sets them on a copy of the input.
fn output_template(survey: &Survey, curvature: bool) -> Result<PointCloud<f64>, String> {
    let e = |e: pss_core::CoreError| e.to_string();
    let mut template = survey.attributes.clone();
    template.set_normals(Some(Vec::new())).map_err(e)?;
    if curvature {
        for s in CurvatureScalar::ALL {
            template.set_scalar(s.name(), Vec::new()).map_err(e)?;
        }
    }
    Ok(template)
}

/// Merges the tiles' result files by input index into the output, with the input's
/// attributes read beside them in input order.
pub(super) fn merge(spill: &Spill, survey: &Survey, output: &Path) -> Result<(), String> {
    let curvature = spill.curvature;
    let len = result_record_len(curvature);
    let template = output_template(survey, curvature)?;
    let options = WriteOptions::default();
    let count = survey.count as u64;
    let mut writer = if survey.fits_f32 {
        PointChunkWriter::create::<f32>(output, count, &template.cast::<f32>(), &options)
    } else {
        PointChunkWriter::create::<f64>(output, count, &template, &options)
    }
    .map_err(|e| e.to_string())?;
    let mut readers = Vec::new();
    for t in 0..spill.plan.tiles().len() {
        let p = spill.result_path(t);
        let f = File::open(&p).map_err(|e| format!("{}: {e}", p.display()))?;
        readers.push(BufReader::with_capacity(1 << 16, f));
    }
    let attribute_len = attribute_record_len(&survey.attributes);
    let mut attributes = if attribute_len > 0 {
        let p = spill.attribute_path();
        let f = File::open(&p).map_err(|e| format!("{}: {e}", p.display()))?;
        Some(BufReader::with_capacity(1 << 16, f))
    } else {
        None
    };
    let next = |r: &mut BufReader<File>, buf: &mut [u8]| -> Option<u64> {
        r.read_exact(buf).ok()?;
        Some(u64::from_le_bytes(buf[..8].try_into().expect("8 bytes")))
    };
    let mut heads: Vec<Vec<u8>> = vec![vec![0u8; len]; readers.len()];
    let mut heap = BinaryHeap::new();
    for (t, r) in readers.iter_mut().enumerate() {
        if let Some(i) = next(r, &mut heads[t]) {
            heap.push(std::cmp::Reverse((i, t)));
        }
    }
    let mut chunk = Chunk::new(&survey.attributes, curvature);
    let mut extra = vec![0u8; attribute_len];
    let mut expected = 0u64;
    while let Some(std::cmp::Reverse((i, t))) = heap.pop() {
        if i != expected {
            return Err(format!(
                "internal error: the tiles' results skip from point {expected} to {i}"
            ));
        }
        expected += 1;
        if let Some(a) = &mut attributes {
            a.read_exact(&mut extra)
                .map_err(|e| format!("{}: {e}", spill.attribute_path().display()))?;
        }
        chunk.push(&heads[t], &extra);
        if let Some(i) = next(&mut readers[t], &mut heads[t]) {
            heap.push(std::cmp::Reverse((i, t)));
        }
        if chunk.len() == CHUNK {
            chunk.write(&template, &mut writer, survey.fits_f32)?;
        }
    }
    chunk.write(&template, &mut writer, survey.fits_f32)?;
    writer.finish().map_err(|e| e.to_string())
}

/// Results gathered for one chunk of the output.
struct Chunk {
    positions: Vec<Point3<f64>>,
    normals: Vec<Vector3<f64>>,
    colours: Option<Vec<pss_core::Rgb>>,
    confidence: Option<Vec<f64>>,
    /// The input's scalars, then the curvatures.
    scalars: Vec<Vec<f64>>,
    input_scalars: usize,
    curvature: bool,
}

impl Chunk {
    fn new(attributes: &PointCloud<f64>, curvature: bool) -> Self {
        let input_scalars = attributes.scalars().len();
        Chunk {
            positions: Vec::new(),
            normals: Vec::new(),
            colours: attributes.colors().map(|_| Vec::new()),
            confidence: attributes.confidence().map(|_| Vec::new()),
            scalars: vec![Vec::new(); input_scalars + if curvature { 4 } else { 0 }],
            input_scalars,
            curvature,
        }
    }

    fn len(&self) -> usize {
        self.positions.len()
    }

    fn push(&mut self, record: &[u8], extra: &[u8]) {
        let f64_at =
            |b: &[u8], at: usize| f64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"));
        self.positions.push(Point3::from(get(&record[8..32])));
        self.normals.push(get(&record[32..56]));
        let mut at = 0;
        if let Some(c) = &mut self.colours {
            c.push([extra[0], extra[1], extra[2]]);
            at += 3;
        }
        if let Some(c) = &mut self.confidence {
            c.push(f64_at(extra, at));
            at += 8;
        }
        for column in &mut self.scalars[..self.input_scalars] {
            column.push(f64_at(extra, at));
            at += 8;
        }
        if self.curvature {
            for (a, column) in self.scalars[self.input_scalars..].iter_mut().enumerate() {
                column.push(f64_at(record, 56 + 8 * a));
            }
        }
    }

    fn write(
        &mut self,
        template: &PointCloud<f64>,
        writer: &mut PointChunkWriter,
        single: bool,
    ) -> Result<(), String> {
        let e = |e: pss_core::CoreError| e.to_string();
        let mut cloud = PointCloud::new(std::mem::take(&mut self.positions)).map_err(e)?;
        cloud
            .set_normals(Some(std::mem::take(&mut self.normals)))
            .map_err(e)?;
        if let Some(c) = &mut self.colours {
            cloud.set_colors(Some(std::mem::take(c))).map_err(e)?;
        }
        if let Some(c) = &mut self.confidence {
            cloud.set_confidence(Some(std::mem::take(c))).map_err(e)?;
        }
        // The input's scalars, then the curvatures; a curvature named like an input scalar
        // takes its place, as in the template.
        let names = self.scalars_names(template);
        for (name, column) in names.iter().zip(self.scalars.iter_mut()) {
            cloud.set_scalar(name, std::mem::take(column)).map_err(e)?;
        }
        let result = if single {
            writer.write(&cloud.cast::<f32>())
        } else {
            writer.write(&cloud)
        };
        result.map_err(|e| e.to_string())
    }

    /// The names of the chunk's scalar columns: the input's, then the curvatures'.
    fn scalars_names(&self, template: &PointCloud<f64>) -> Vec<String> {
        let input = template.scalars()[..self.input_scalars.min(template.scalars().len())]
            .iter()
            .map(|a| a.name.clone());
        let curvature = CurvatureScalar::ALL
            .iter()
            .take(if self.curvature { 4 } else { 0 })
            .map(|s| s.name().to_string());
        input.chain(curvature).collect()
    }
}
