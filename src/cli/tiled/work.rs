//! The work on one tile, wherever the tiles are kept ([`TileStore`]): project its core
//! points, orient them across the seams of the tiles done before it, and hand the results
//! to the store.

use std::collections::HashMap;
use std::time::Instant;

use pss_core::spatial::LazyKdTree;
use pss_core::tiles::TilePlan;
use pss_core::{Point3, PointCloud, Vector3};
use pss_mls::normals::{DEFAULT_ORIENTATION_NEIGHBOURS, orient_normals_from};

use super::super::mls_params::{self, Projected};
use super::super::surface_args::SurfaceArgs;
use super::Job;

/// A tile's data, in input order: indices, positions, normals, and which are its core.
pub(super) struct TileData {
    pub indices: Vec<u64>,
    pub positions: Vec<Point3<f64>>,
    pub normals: Vec<Vector3<f64>>,
    pub core: Vec<bool>,
}

/// What a tile computed at its core points, in input order.
pub(super) struct TileResults<'a> {
    /// The input index of each core point.
    pub indices: Vec<u64>,
    pub positions: &'a [Point3<f64>],
    pub normals: &'a [Vector3<f64>],
    /// The projections, for their curvatures (where asked for).
    pub projections: &'a [Result<Projected, pss_mls::MlsError>],
}

/// Where a run's tiles are kept: spill files beside the output (a streamed run) or the
/// input in memory; the results go back to the store, which assembles the output.
pub(super) trait TileStore {
    fn plan(&self) -> &TilePlan;

    /// The data of `tile`: every point within the halo of its core, in input order.
    fn load(&self, tile: usize) -> Result<TileData, String>;

    /// Called once the data of `tile` are loaded for the last time.
    fn release(&self, _tile: usize) {}

    /// Keeps the results of `tile`.
    fn keep(&mut self, tile: usize, results: TileResults<'_>) -> Result<(), String>;
}

/// The seams: points oriented in a finished tile that lie in the data of another tile,
/// with their projected position and oriented normal, by input index; and how many of them
/// each tile's data holds, which picks the next tile.
pub(super) struct Seams {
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
pub(super) struct Totals {
    pub failures: usize,
    /// The failure of the point of least input index.
    pub first_failure: Option<(u64, String)>,
    pub moved: f64,
    pub project_seconds: f64,
    pub orient_seconds: f64,
}

/// What every tile of a run shares.
pub(super) struct Run<'a> {
    pub args: &'a SurfaceArgs,
    pub h: f64,
    pub job: Job,
    /// Whether the input has normals, which then orient the projected ones.
    pub given_normals: bool,
}

/// Runs every tile of `store`, starting with the tile of `top` (the highest point, the
/// in-memory seed of the orientation), then always the one that the seams of the tiles
/// done so far reach most ([`Seams::next`]).
pub(super) fn run_tiles<T: TileStore>(
    store: &mut T,
    run: &Run<'_>,
    top: &Point3<f64>,
    quiet: bool,
) -> Result<Totals, String> {
    let tiles = store.plan().tiles().len();
    let first = store.plan().tile_of(top);
    let mut seams = Seams::new(tiles);
    let mut totals = Totals::default();
    let bar = mls_params::Bar::new(tiles, "tiles", quiet);
    let mut done = 0;
    while let Some(tile) = seams.next(store.plan(), first) {
        run_tile(store, run, tile, &mut seams, &mut totals)?;
        done += 1;
        bar.set(done);
    }
    bar.finish();
    Ok(totals)
}

/// Projects and orients the core points of `tile`, hands their results to the store in
/// input order, and adds its border points to `seams`.
fn run_tile<T: TileStore>(
    store: &mut T,
    run: &Run<'_>,
    tile: usize,
    seams: &mut Seams,
    totals: &mut Totals,
) -> Result<(), String> {
    let Run {
        args,
        h,
        job,
        given_normals,
    } = *run;
    let data = store.load(tile)?;
    store.release(tile);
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
    // The batch path answers from its own grid; the tree is built only should it not.
    let index = LazyKdTree::new(cloud.positions());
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
    let plan = store.plan();
    let t = &plan.tiles()[tile];
    let halo = plan.halo();
    let mut near = Vec::new();
    for (k, &i) in core.iter().enumerate() {
        let p = &data.positions[i];
        let inner = (0..3).all(|a| p[a] - t.core.min[a] > halo && t.core.max[a] - p[a] > halo);
        if inner {
            continue;
        }
        plan.tiles_near(p, &mut near);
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
    store.keep(
        tile,
        TileResults {
            indices: core.iter().map(|&i| data.indices[i]).collect(),
            positions: &positions,
            normals: &normals,
            projections: &projections,
        },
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
    // The orientation asks its own grid, cell by cell; the tree is built only should it not.
    let index = LazyKdTree::new(&nodes);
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
