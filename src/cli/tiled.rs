//! `pss project` on inputs larger than memory: the points are streamed from the file into
//! spatial tiles ([`pss_core::tiles::TilePlan`]) whose halos hold every point that can
//! change a projection in their core, each tile is projected and oriented on its own, and
//! the results are merged back into the input's order, streamed to the output.
//!
//! Every output position and unoriented normal is, bit for bit, what the in-memory run
//! computes: a tile's data are the points within the halo of its core, in input order,
//! so each projection sees the same neighbours in the same order; the default h is the
//! same exact sum of the same per-point spacings ([`pss_core::ExactSum`]). The orientation
//! is Hoppe's MST within each tile, carried across seams: the points near a tile's border,
//! once oriented, seed the tiles that meet it ([`orient_normals_from`]): starting from the
//! tile of the highest point (the in-memory seed), the next tile is always the one whose
//! data hold the most oriented seam points.
//!
//! Stages: (1) read once for the count, bounds, precision and an even sample; (2) plan the
//! tiles; (3) read again, writing each point into the spill file of every tile whose data
//! hold it; (4) for the default h, the spacing of each tile's core points; (5) per tile,
//! project, orient and write the results with their input index; (6) merge the tiles'
//! results by index into the output. Spill files go to a hidden folder beside the output,
//! removed at the end (and on error).

use std::collections::{BinaryHeap, HashMap};
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use pss_core::prelude::KdTreeIndex;
use pss_core::spatial::UniformGrid;
use pss_core::tiles::TilePlan;
use pss_core::{BoundingBox, ExactSum, Point3, PointCloud, SpatialIndex, Vector3};
use pss_io::WriteOptions;
use pss_io::stream::{PointChunkWriter, PointChunks};
use pss_mls::normals::{DEFAULT_ORIENTATION_NEIGHBOURS, orient_normals_from};
use pss_mls::surface::SPACING_NEIGHBOURS;
use rayon::prelude::*;

use super::mls_params::{self, MlsArgs, Projected};
use super::project::CurvatureScalar;

/// Points read from the input at a time.
pub const CHUNK: usize = 1 << 18;

/// The most sample points kept for planning and the first guess at h.
const SAMPLE: usize = 1 << 18;

/// The most points a tile's data hold, whatever the budget: a tile's index and grid then
/// stay near the processor's caches. On the 4M-point sphere (`benches/tiles/run.sh`),
/// tiles of 265K points ran the whole program in 23.8 s where tiles of 2M took 27.8 s and
/// the in-memory run 27.5 s; the halos of tiles this size add about 5% of points.
pub const MAX_TILE_POINTS: u64 = 1 << 18;

/// Bytes a point of a tile's data takes while the tile is worked on: its position and
/// normal, the kd-tree, the batch's grid, the kept projections, the orientation's graph.
/// Measured on the 4M-point sphere at `--frame fixed` (peak resident set over the points
/// in memory) as about 550; rounded up for the thesis solver's larger gathers.
pub const TILE_BYTES_PER_POINT: u64 = 640;

/// Bytes a point takes in the in-memory run, its input model included (measured as above,
/// 550 beyond a 48-byte input): the input is streamed when its points times this exceed
/// the memory budget.
pub const IN_MEMORY_BYTES_PER_POINT: u64 = 600;

/// The memory option of the commands that stream.
#[derive(clap::Args, Debug, Clone)]
pub struct MemoryArgs {
    /// The memory budget, in bytes with an optional K, M, G or T (default: half the memory
    /// available). An input whose in-memory run would need more is streamed through
    /// spatial tiles that fit it, with the same positions and unoriented normals, bit for
    /// bit (a binary PLY or XYZ of points with or without normals, written as PLY or XYZ).
    #[arg(long, value_name = "BYTES", value_parser = parse_bytes)]
    pub memory: Option<u64>,
}

impl MemoryArgs {
    /// The budget given, or [`default_budget`].
    pub fn budget(&self) -> u64 {
        self.memory.unwrap_or_else(default_budget)
    }
}

/// The default memory budget: half the memory the system has available now (Linux
/// `MemAvailable`), or 4 GiB where that cannot be read.
pub fn default_budget() -> u64 {
    let available = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
        m.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<u64>().ok())
            .map(|kb| kb * 1024)
    });
    available.map_or(4 << 30, |a| a / 2)
}

/// Parses a byte count with an optional K, M, G or T suffix (powers of 1024).
pub fn parse_bytes(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let (digits, scale) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let scale: u64 = match c.to_ascii_uppercase() {
                'K' => 1 << 10,
                'M' => 1 << 20,
                'G' => 1 << 30,
                'T' => 1 << 40,
                _ => return Err(format!("`{text}`: the unit must be K, M, G or T")),
            };
            (&t[..i], scale)
        }
        _ => (t, 1),
    };
    let value: f64 = digits
        .parse()
        .map_err(|_| format!("`{text}` is not a byte count such as 2G or 512M"))?;
    if !(value.is_finite() && value > 0.0) || value * scale as f64 > u64::MAX as f64 {
        return Err(format!("`{text}`: the budget must be positive"));
    }
    Ok((value * scale as f64) as u64)
}

/// What a tiled run computes at each point.
#[derive(Clone, Copy, Debug)]
pub struct Job {
    /// Write the four curvatures as scalars.
    pub curvature: bool,
    /// Keep the input positions (and the input normals, where there are any), as
    /// `pss curvature` does, instead of moving the points onto the surface.
    pub in_place: bool,
}

/// Whether a command streams `input` through tiles: when its format streams and its points
/// times [`IN_MEMORY_BYTES_PER_POINT`] exceed `budget`.
pub fn streams(input: &Path, budget: u64, quiet: bool) -> bool {
    streams_at(input, budget, IN_MEMORY_BYTES_PER_POINT, quiet)
}

/// Whether a command that takes `bytes_per_point` in memory streams `input` within
/// `budget`: when its format streams and it is over budget. Says so where the input is
/// over budget but cannot be streamed (it has faces).
pub fn streams_at(input: &Path, budget: u64, bytes_per_point: u64, quiet: bool) -> bool {
    let Ok(chunks) = PointChunks::<f64>::open(input) else {
        return false;
    };
    let points = chunks.declared_points().unwrap_or_else(|| {
        // XYZ: at least 24 bytes a line of three values as written by most tools.
        std::fs::metadata(input).map_or(0, |m| m.len() / 24)
    });
    let over = points.saturating_mul(bytes_per_point) > budget;
    let left_out = chunks.left_out();
    if over && !left_out.is_empty() && !quiet {
        eprintln!(
            "pss: note: about {points} points would take more than the memory budget of {} MiB, but the file also holds {}, which streaming does not carry: reading it whole",
            budget >> 20,
            left_out.join(", ")
        );
    }
    over && left_out.is_empty()
}

/// Fails, before any work, where a streamed run of `args` cannot read `input` or write
/// `output`: a folder or permission problem, a format other than PLY or XYZ, one that would
/// lose attributes of the input or the curvatures (unless `--allow-loss`), or the
/// interpolating weight over the input's confidences (not carried into the tiles).
pub fn check_run(
    input: &Path,
    output: &Path,
    args: &MlsArgs,
    curvature: bool,
) -> Result<(), String> {
    super::output::check_target(output)?;
    if !matches!(
        pss_io::Format::from_path(output),
        Some(pss_io::Format::Ply | pss_io::Format::Xyz)
    ) {
        return Err(format!(
            "{}: a streamed run writes PLY or XYZ; choose such an output or a larger --memory",
            output.display()
        ));
    }
    let mut chunks = PointChunks::<f64>::open(input).map_err(|e| e.to_string())?;
    let first = chunks.next_chunk(1).map_err(|e| e.to_string())?;
    let Some(first) = first else {
        return Err(format!("{}: no points to project", input.display()));
    };
    if args.weight == super::mls_params::WeightKind::Interpolating && first.confidence().is_some() {
        return Err(format!(
            "{}: the interpolating weight over per-point confidences is not streamed; give a larger --memory",
            input.display()
        ));
    }
    let names: Vec<&str> = if curvature {
        CurvatureScalar::ALL.iter().map(|s| s.name()).collect()
    } else {
        Vec::new()
    };
    super::output::check_loss_before(output, &pss_io::Model::from_points(first), &names, false)
}

/// What the first read of the input found.
struct Survey {
    count: usize,
    /// The input's attributes beyond positions and normals, on an empty cloud.
    attributes: PointCloud<f64>,
    bounds: BoundingBox<f64>,
    sample: Vec<Point3<f64>>,
    normals: bool,
    fits_f32: bool,
    /// The highest point (largest z, the smaller index on ties): the in-memory seed of the
    /// orientation, whose tile goes first.
    top: Point3<f64>,
    dropped: usize,
}

/// Reads the input once: count, bounds, precision, the highest point and an even sample
/// (every s-th point, s doubling as the sample fills).
fn survey(path: &Path) -> Result<Survey, String> {
    let mut chunks = PointChunks::<f64>::open(path).map_err(|e| e.to_string())?;
    let left_out = chunks.left_out();
    if !left_out.is_empty() {
        return Err(format!(
            "{}: streaming keeps positions and normals only, and this file also holds {} (give a --memory budget it fits in, or convert it without them)",
            path.display(),
            left_out.join(", ")
        ));
    }
    let (mut count, mut stride) = (0usize, 1usize);
    let mut bounds: Option<BoundingBox<f64>> = None;
    let mut sample = Vec::new();
    let mut fits_f32 = true;
    let mut top = Point3::origin();
    let mut attributes = None;
    while let Some(chunk) = chunks.next_chunk(CHUNK).map_err(|e| e.to_string())? {
        fits_f32 &= chunk.fits_f32();
        if attributes.is_none() {
            attributes = Some(empty_like(&chunk)?);
        }
        for p in chunk.positions() {
            match &mut bounds {
                Some(b) => b.grow(p),
                None => bounds = Some(BoundingBox { min: *p, max: *p }),
            }
            if count == 0 || p.z > top.z {
                top = *p;
            }
            if count % stride == 0 {
                sample.push(*p);
                if sample.len() == SAMPLE {
                    sample = sample.into_iter().step_by(2).collect();
                    stride *= 2;
                }
            }
            count += 1;
        }
    }
    let bounds = bounds.ok_or_else(|| format!("{}: no points to project", path.display()))?;
    Ok(Survey {
        count,
        attributes: match attributes {
            Some(a) => a,
            None => PointCloud::new(Vec::new()).map_err(|e| e.to_string())?,
        },
        bounds,
        sample,
        normals: chunks.has_normals(),
        fits_f32,
        top,
        dropped: chunks.dropped_non_finite(),
    })
}

/// An empty cloud with the colours, confidence and scalars of `cloud` (not its normals).
pub fn empty_like(cloud: &PointCloud<f64>) -> Result<PointCloud<f64>, String> {
    let e = |e: pss_core::CoreError| e.to_string();
    let mut empty = PointCloud::new(Vec::new()).map_err(e)?;
    if cloud.colors().is_some() {
        empty.set_colors(Some(Vec::new())).map_err(e)?;
    }
    if cloud.confidence().is_some() {
        empty.set_confidence(Some(Vec::new())).map_err(e)?;
    }
    for a in cloud.scalars() {
        empty.set_scalar(&a.name, Vec::new()).map_err(e)?;
    }
    Ok(empty)
}

/// The bytes of one point's attributes in the attribute file: colour, confidence, scalars.
fn attribute_record_len(attributes: &PointCloud<f64>) -> usize {
    let colour = if attributes.colors().is_some() { 3 } else { 0 };
    let confidence = if attributes.confidence().is_some() {
        8
    } else {
        0
    };
    colour + confidence + 8 * attributes.scalars().len()
}

/// A first guess at the default h, from the sample's mean spacing scaled to the whole
/// set's density (spacing ∝ 1/√density on a surface): it only sizes the spill's halo,
/// which is checked against the exact h and widened where it falls short.
fn guess_h(survey: &Survey, args: &MlsArgs) -> Result<f64, String> {
    let index = KdTreeIndex::new(&survey.sample);
    let spacing = pss_core::mean_spacing_with(&survey.sample, &index, SPACING_NEIGHBOURS)
        .map(|s| s * (survey.sample.len() as f64 / survey.count as f64).sqrt());
    mls_params::h_from_spacing(spacing, args.weight, survey.count, true)
}

/// One point of a tile's spill file: its index in the input, position and normal.
const SPILL_RECORD: usize = 8 + 24 + 24;

/// The spill files of the tiles, in a hidden folder that is removed when dropped, or by
/// the signal handler ([`pss_io::exit_removing_temporaries`]).
struct Spill {
    dir: tempfile::TempDir,
    plan: TilePlan,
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
fn spill(
    path: &Path,
    plan: TilePlan,
    beside: &Path,
    attributes: &PointCloud<f64>,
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

/// A tile's data, in input order: indices, positions, normals, and which are its core.
struct TileData {
    indices: Vec<u64>,
    positions: Vec<Point3<f64>>,
    normals: Vec<Vector3<f64>>,
    core: Vec<bool>,
}

fn load(spill: &Spill, tile: usize) -> Result<TileData, String> {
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

/// The exact default h: each point's mean distance to its nearest neighbours, from the
/// tile whose core holds it, summed exactly. A point's value is certain where its
/// neighbours lie within the halo (every point there is in the tile); the others (isolated
/// points) are found by a scan of the tiles within their neighbours' distance.
fn exact_spacing(spill: &Spill, count: usize) -> Result<f64, String> {
    let k = SPACING_NEIGHBOURS;
    let halo2 = spill.plan.halo() * spill.plan.halo();
    let mut total = ExactSum::new();
    // (index, position, squared distance bound) of the uncertain points.
    let mut uncertain: Vec<(u64, Point3<f64>, f64)> = Vec::new();
    for tile in 0..spill.plan.tiles().len() {
        let data = load(spill, tile)?;
        let index = KdTreeIndex::new(&data.positions);
        let found: Vec<Option<(f64, Option<f64>)>> = (0..data.positions.len())
            .into_par_iter()
            .map_init(Vec::new, |buf, i| {
                if !data.core[i] {
                    return None;
                }
                index.knn(&data.positions[i], k + 1, buf);
                let bound = buf.last().map_or(f64::INFINITY, |nb| nb.dist2);
                let certain = buf.len() == k + 1 && bound <= halo2;
                let mean =
                    certain.then(|| mean_distance(buf.iter().map(|nb| (nb.index, nb.dist2)), i, k));
                Some((
                    if buf.len() == k + 1 {
                        bound
                    } else {
                        f64::INFINITY
                    },
                    mean,
                ))
            })
            .collect();
        for (i, f) in found.into_iter().enumerate() {
            match f {
                Some((_, Some(mean))) => {
                    total.add(mean);
                }
                Some((bound, None)) => uncertain.push((data.indices[i], data.positions[i], bound)),
                None => {}
            }
        }
    }
    for mean in uncertain_spacings(spill, &uncertain, k)? {
        total.add(mean);
    }
    Ok(total.value() / count as f64)
}

/// The mean of the first `k` distances of `neighbours` (sorted by distance) other than
/// point `me`'s own: as [`pss_core::mean_spacing_with`] takes them.
fn mean_distance(neighbours: impl Iterator<Item = (usize, f64)>, me: usize, k: usize) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (_, d2) in neighbours.filter(|&(j, _)| j != me).take(k) {
        sum += d2.sqrt();
        n += 1;
    }
    if n > 0 { sum / n as f64 } else { 0.0 }
}

/// The spacings of the uncertain points, by a scan of every tile's core within each one's
/// distance bound, keeping the k + 1 nearest by (squared distance, index).
fn uncertain_spacings(
    spill: &Spill,
    uncertain: &[(u64, Point3<f64>, f64)],
    k: usize,
) -> Result<Vec<f64>, String> {
    if uncertain.is_empty() {
        return Ok(Vec::new());
    }
    let mut nearest: Vec<Vec<(f64, u64)>> = vec![Vec::new(); uncertain.len()];
    for (tile, t) in spill.plan.tiles().iter().enumerate() {
        let wanted: Vec<usize> = (0..uncertain.len())
            .filter(|&u| box_distance2(&t.core, &uncertain[u].1) <= uncertain[u].2)
            .collect();
        if wanted.is_empty() {
            continue;
        }
        let data = load(spill, tile)?;
        for &u in &wanted {
            let (_, q, bound) = uncertain[u];
            let list = &mut nearest[u];
            for (i, p) in data.positions.iter().enumerate() {
                let d2 = (p - q).norm_squared();
                if data.core[i] && d2 <= bound {
                    list.push((d2, data.indices[i]));
                }
            }
            list.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            list.truncate(k + 1);
        }
    }
    Ok(uncertain
        .iter()
        .zip(&nearest)
        .map(|(&(me, _, _), list)| {
            mean_distance(list.iter().map(|&(d2, j)| (j as usize, d2)), me as usize, k)
        })
        .collect())
}

fn box_distance2(b: &BoundingBox<f64>, p: &Point3<f64>) -> f64 {
    (0..3)
        .map(|a| {
            let d = (b.min[a] - p[a]).max(p[a] - b.max[a]).max(0.0);
            d * d
        })
        .sum()
}

/// The seams: points oriented in a finished tile that lie in the data of another tile,
/// with their projected position and oriented normal, by input index; and how many of them
/// each tile's data holds, which picks the next tile.
struct Seams {
    points: HashMap<u64, (Point3<f64>, Vector3<f64>)>,
    waiting: Vec<usize>,
    done: Vec<bool>,
}

impl Seams {
    fn new(tiles: usize) -> Self {
        Seams {
            points: HashMap::new(),
            waiting: vec![0; tiles],
            done: vec![false; tiles],
        }
    }

    /// The next tile to orient: `first` (the tile of the highest point, the in-memory
    /// seed) to begin with; then the unfinished tile whose data hold the most oriented seam
    /// points (the lower id on ties), so that each grows from what is oriented already;
    /// where none holds any (a part of the set apart from the rest), the unfinished tile
    /// whose core reaches highest.
    fn next(&self, plan: &TilePlan, first: usize) -> Option<usize> {
        if !self.done[first] {
            return Some(first);
        }
        let open = || (0..self.done.len()).filter(|&t| !self.done[t]);
        let best = open().max_by(|&a, &b| self.waiting[a].cmp(&self.waiting[b]).then(b.cmp(&a)))?;
        if self.waiting[best] > 0 {
            return Some(best);
        }
        open().max_by(|&a, &b| {
            let z = |t: usize| plan.tiles()[t].core.max.z;
            z(a).total_cmp(&z(b)).then(b.cmp(&a))
        })
    }
}

/// What the tiles' projection added up to.
#[derive(Default)]
struct Totals {
    failures: usize,
    /// The failure of the point of least input index.
    first_failure: Option<(u64, String)>,
    moved: f64,
    project_seconds: f64,
    orient_seconds: f64,
}

/// One result record: index, point, normal, and the four curvatures where asked for.
fn result_record_len(curvature: bool) -> usize {
    8 + 24 + 24 + if curvature { 32 } else { 0 }
}

/// Projects and orients the core points of `tile`, writing their results to its result
/// file in input order, and adds its border points to `seams`.
/// What every tile of a run shares.
struct Run<'a> {
    spill: &'a Spill,
    args: &'a MlsArgs,
    h: f64,
    job: Job,
    /// Whether the input has normals, which then orient the projected ones.
    given_normals: bool,
}

fn run_tile(
    run: &Run<'_>,
    tile: usize,
    seams: &mut Seams,
    totals: &mut Totals,
) -> Result<(), String> {
    let Run {
        spill,
        args,
        h,
        job,
        given_normals,
    } = *run;
    let data = load(spill, tile)?;
    std::fs::remove_file(spill.data_path(tile)).ok();
    let start = Instant::now();
    let mut cloud = PointCloud::new(data.positions.clone()).map_err(|e| e.to_string())?;
    if given_normals {
        cloud
            .set_normals(Some(data.normals.clone()))
            .map_err(|e| e.to_string())?;
    }
    let core: Vec<usize> = (0..data.positions.len())
        .filter(|&i| data.core[i])
        .collect();
    let queries: Vec<Point3<f64>> = core.iter().map(|&i| data.positions[i]).collect();
    let index = KdTreeIndex::new(cloud.positions());
    let mut projections =
        mls_params::project_points(&cloud, &index, args, h, &queries, job.curvature, true)?;
    drop(index);
    totals.project_seconds += start.elapsed().as_secs_f64();
    for (k, p) in projections.iter().enumerate() {
        match p {
            Ok(p) => totals.moved += (p.point - queries[k]).norm(),
            Err(e) => {
                totals.failures += 1;
                let at = data.indices[core[k]];
                if totals
                    .first_failure
                    .as_ref()
                    .is_none_or(|(first, _)| at < *first)
                {
                    totals.first_failure = Some((at, format!("point {at} of the input: {e}")));
                }
            }
        }
    }
    let start = Instant::now();
    let positions: Vec<Point3<f64>> = if job.in_place {
        queries
    } else {
        queries
            .iter()
            .zip(&projections)
            .map(|(q, p)| p.as_ref().map_or(*q, |p| p.point))
            .collect()
    };
    let normals = if given_normals {
        let given: Vec<Vector3<f64>> = core.iter().map(|&i| data.normals[i]).collect();
        let oriented = mls_params::orient(&positions, &mut projections, Some(&given))?;
        if job.in_place { given } else { oriented }
    } else {
        orient_across_seams(&data, &core, &positions, &mut projections, seams)?
    };
    totals.orient_seconds += start.elapsed().as_secs_f64();
    // The border: core points within the halo of a side of the core shared with another
    // tile's data.
    let t = &spill.plan.tiles()[tile];
    let halo = spill.plan.halo();
    let mut near = Vec::new();
    for (k, &i) in core.iter().enumerate() {
        let p = &data.positions[i];
        let inner = (0..3).all(|a| p[a] - t.core.min[a] > halo && t.core.max[a] - p[a] > halo);
        if inner {
            continue;
        }
        spill.plan.tiles_near(p, &mut near);
        let mut seam = false;
        for &u in &near {
            if !seams.done[u] && u != tile {
                seams.waiting[u] += 1;
                seam = true;
            }
        }
        if seam {
            seams
                .points
                .insert(data.indices[i], (positions[k], normals[k]));
        }
    }
    seams.done[tile] = true;
    write_results(
        spill,
        tile,
        &data,
        &core,
        &positions,
        &normals,
        &projections,
        job.curvature,
    )
}

/// Orients the tile's projected normals by Hoppe's MST over its core points and the seam
/// points of finished tiles within its data, which keep their orientation and seed it.
fn orient_across_seams(
    data: &TileData,
    core: &[usize],
    positions: &[Point3<f64>],
    projections: &mut [Result<Projected, pss_mls::MlsError>],
    seams: &Seams,
) -> Result<Vec<Vector3<f64>>, String> {
    let mut nodes = positions.to_vec();
    let mut unoriented: Vec<Option<Vector3<f64>>> = projections
        .iter()
        .map(|p| p.as_ref().ok().map(|p| p.normal))
        .collect();
    let mut fixed = vec![false; nodes.len()];
    for (i, &index) in data.indices.iter().enumerate() {
        if data.core[i] {
            continue;
        }
        if let Some((p, n)) = seams.points.get(&index) {
            nodes.push(*p);
            unoriented.push(Some(*n));
            fixed.push(true);
        }
    }
    if core.is_empty() {
        return Ok(Vec::new());
    }
    if unoriented[..core.len()].iter().all(Option::is_none) && !fixed.contains(&true) {
        // Nothing in this tile projected: its points keep +z, as isolated failures would.
        return Ok(vec![Vector3::z(); core.len()]);
    }
    // A grid answers the k-nearest queries as a tree would, and faster.
    let index = UniformGrid::for_knn(&nodes, DEFAULT_ORIENTATION_NEIGHBOURS + 1)
        .map_err(|e| format!("cannot orient the normals: {e}"))?;
    let oriented = orient_normals_from(
        &nodes,
        &index,
        &unoriented,
        DEFAULT_ORIENTATION_NEIGHBOURS,
        Some(&fixed),
    )
    .map_err(|e| format!("cannot orient the normals: {e}"))?;
    let normals: Vec<Vector3<f64>> = oriented.normals[..core.len()].to_vec();
    for (p, n) in projections.iter_mut().zip(&normals) {
        if let Ok(p) = p
            && p.normal.dot(n) < 0.0
        {
            mls_params::flip(p);
        }
    }
    Ok(normals)
}

#[allow(clippy::too_many_arguments)]
fn write_results(
    spill: &Spill,
    tile: usize,
    data: &TileData,
    core: &[usize],
    positions: &[Point3<f64>],
    normals: &[Vector3<f64>],
    projections: &[Result<Projected, pss_mls::MlsError>],
    curvature: bool,
) -> Result<(), String> {
    let path = spill.result_path(tile);
    let io = |e: std::io::Error| format!("{}: {e}", path.display());
    let mut w = BufWriter::with_capacity(1 << 16, File::create(&path).map_err(io)?);
    let mut record = vec![0u8; result_record_len(curvature)];
    for (k, &i) in core.iter().enumerate() {
        record[..8].copy_from_slice(&data.indices[i].to_le_bytes());
        put(&mut record[8..32], &positions[k].coords);
        put(&mut record[32..56], &normals[k]);
        if curvature {
            let c = projections[k].as_ref().map_or([0.0; 4], |p| p.curvature);
            for (a, v) in c.iter().enumerate() {
                record[56 + 8 * a..64 + 8 * a].copy_from_slice(&v.to_le_bytes());
            }
        }
        w.write_all(&record).map_err(io)?;
    }
    w.into_inner().map_err(|e| io(e.into_error()))?;
    Ok(())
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
fn merge(spill: &Spill, survey: &Survey, output: &Path, curvature: bool) -> Result<(), String> {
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

/// What a tiled run reports.
pub struct TiledOutcome {
    pub count: usize,
    pub failures: usize,
    pub tiles: usize,
    pub mean_displacement: f64,
    pub project_seconds: f64,
    pub stages: String,
}

/// `pss project` (or, with [`Job::in_place`], `pss curvature`) on `input`, streamed
/// through tiles that fit `budget` bytes, into `output` (PLY or XYZ).
pub fn project(
    input: &Path,
    output: &Path,
    args: &MlsArgs,
    job: Job,
    budget: u64,
    quiet: bool,
) -> Result<TiledOutcome, String> {
    let clock = Instant::now();
    let survey = survey(input)?;
    if survey.dropped > 0 {
        super::progress::warn_dropped(input, survey.dropped)?;
    }
    let read_seconds = clock.elapsed().as_secs_f64();
    let given_h = args.h.map(mls_params::checked_h).transpose()?;
    let max_points = (budget / TILE_BYTES_PER_POINT).clamp(1, MAX_TILE_POINTS);
    let mut halo = mls_params::support_radius(
        args,
        match given_h {
            Some(h) => h,
            None => guess_h(&survey, args)?,
        },
    )?;
    if given_h.is_none() {
        // Room for the exact h to come out larger than the guess.
        halo *= 1.5;
    }
    let clock = Instant::now();
    let (spill, h) = loop {
        let plan = TilePlan::new(
            &survey.bounds,
            &survey.sample,
            survey.count as u64,
            max_points,
            halo,
        )
        .map_err(|e| e.to_string())?;
        let spill = spill(input, plan, output, &survey.attributes)?;
        let h = match given_h {
            Some(h) => h,
            None => {
                let spacing = exact_spacing(&spill, survey.count)?;
                mls_params::h_from_spacing(Some(spacing), args.weight, survey.count, quiet)?
            }
        };
        let needed = mls_params::support_radius(args, h)?;
        if needed <= spill.plan.halo() {
            break (spill, h);
        }
        halo = needed * 1.25;
    };
    let spill_seconds = clock.elapsed().as_secs_f64();
    if !quiet {
        eprintln!(
            "streaming {} points in {} tiles (budget {} MiB, at most {} points a tile with its halo of {:.4})",
            survey.count,
            spill.plan.tiles().len(),
            budget >> 20,
            spill.plan.largest_estimate(),
            spill.plan.halo()
        );
    }
    let first = spill.plan.tile_of(&survey.top);
    let mut seams = Seams::new(spill.plan.tiles().len());
    let mut totals = Totals::default();
    let run = Run {
        spill: &spill,
        args,
        h,
        job,
        given_normals: survey.normals,
    };
    let bar = mls_params::Bar::new(spill.plan.tiles().len(), "tiles", quiet);
    let mut done = 0;
    while let Some(tile) = seams.next(&spill.plan, first) {
        run_tile(&run, tile, &mut seams, &mut totals)?;
        done += 1;
        bar.set(done);
    }
    bar.finish();
    mls_params::require_share(
        totals.failures,
        survey.count,
        "projections",
        "those points keep their input position",
        totals.first_failure.as_ref().map(|(_, e)| e.as_str()),
    )?;
    let clock = Instant::now();
    merge(&spill, &survey, output, job.curvature)?;
    let write_seconds = clock.elapsed().as_secs_f64();
    Ok(TiledOutcome {
        count: survey.count,
        failures: totals.failures,
        tiles: spill.plan.tiles().len(),
        mean_displacement: totals.moved / (survey.count - totals.failures).max(1) as f64,
        project_seconds: totals.project_seconds,
        stages: format!(
            "stages: read {read_seconds:.2} s, plan, spill and h {spill_seconds:.2} s, project {:.2} s, orient {:.2} s, merge and write {write_seconds:.2} s",
            totals.project_seconds, totals.orient_seconds
        ),
    })
}
