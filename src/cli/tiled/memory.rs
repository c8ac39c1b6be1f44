//! The tiles of a run whose input lies in memory: each tile's data gathered from the
//! input by index, its results scattered into the output arrays. The same tiles, in the
//! same order, as a streamed run of the same file, so the output is the same to the bit;
//! only the working memory of one tile at a time is held beside the input and output.

use pss_core::tiles::TilePlan;
use pss_core::{Point3, PointCloud, Vector3};

use super::work::{TileData, TileResults, TileStore};

pub(super) struct InMemory<'a> {
    cloud: &'a PointCloud<f64>,
    plan: TilePlan,
    /// The input indices of each tile's data, in input order.
    members: Vec<Vec<u32>>,
    /// The output, by input index.
    pub positions: Vec<Point3<f64>>,
    pub normals: Vec<Vector3<f64>>,
    /// The four curvatures of each point, where asked for (0 where its projection failed).
    pub curvature: Option<Vec<[f64; 4]>>,
    /// Whether each point's projection failed.
    pub failed: Vec<bool>,
}

impl<'a> InMemory<'a> {
    /// The tiles of `plan` over `cloud`, which has fewer than 2^32 points.
    pub fn new(cloud: &'a PointCloud<f64>, plan: TilePlan, curvature: bool) -> Self {
        let mut members = vec![Vec::new(); plan.tiles().len()];
        let mut near = Vec::new();
        for (i, p) in cloud.positions().iter().enumerate() {
            plan.tiles_near(p, &mut near);
            for &t in &near {
                members[t].push(i as u32);
            }
        }
        let n = cloud.len();
        InMemory {
            cloud,
            plan,
            members,
            positions: cloud.positions().to_vec(),
            normals: vec![Vector3::z(); n],
            curvature: curvature.then(|| vec![[0.0; 4]; n]),
            failed: vec![false; n],
        }
    }
}

impl TileStore for InMemory<'_> {
    fn plan(&self) -> &TilePlan {
        &self.plan
    }

    fn load(&self, tile: usize) -> Result<TileData, String> {
        let members = &self.members[tile];
        let positions: Vec<Point3<f64>> = members
            .iter()
            .map(|&i| self.cloud.positions()[i as usize])
            .collect();
        let normals = match self.cloud.normals() {
            Some(n) => members.iter().map(|&i| n[i as usize]).collect(),
            None => vec![Vector3::zeros(); members.len()],
        };
        Ok(TileData {
            indices: members.iter().map(|&i| u64::from(i)).collect(),
            core: positions
                .iter()
                .map(|p| self.plan.tile_of(p) == tile)
                .collect(),
            positions,
            normals,
        })
    }

    fn keep(&mut self, _tile: usize, results: TileResults<'_>) -> Result<(), String> {
        for (k, &index) in results.indices.iter().enumerate() {
            let i = index as usize;
            self.positions[i] = results.positions[k];
            self.normals[i] = results.normals[k];
            self.failed[i] = results.projections[k].is_err();
            if let Some(c) = &mut self.curvature {
                c[i] = results.projections[k]
                    .as_ref()
                    .map_or([0.0; 4], |p| p.curvature);
            }
        }
        Ok(())
    }
}
