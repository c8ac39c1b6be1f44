//! The first look at a tiled run's input: count, bounds, precision, the highest point and
//! an even sample, the same whether the points stream from a file or lie in memory.

use std::path::Path;

use pss_core::prelude::KdTreeIndex;
use pss_core::{BoundingBox, Point3, PointCloud};
use pss_io::stream::PointChunks;
use pss_mls::surface::SPACING_NEIGHBOURS;

use super::super::surface_args::SurfaceArgs;
use super::{CHUNK, empty_like};

/// The most sample points kept for planning and the first guess at h.
const SAMPLE: usize = 1 << 18;

/// What the first look at the input found.
pub(super) struct Survey {
    pub count: usize,
    /// The input's attributes beyond positions and normals, on an empty cloud.
    pub attributes: PointCloud<f64>,
    pub bounds: BoundingBox<f64>,
    pub sample: Vec<Point3<f64>>,
    pub normals: bool,
    pub fits_f32: bool,
    /// The highest point (largest z, the smaller index on ties): the in-memory seed of the
    /// orientation, whose tile goes first.
    pub top: Point3<f64>,
    pub dropped: usize,
}

/// A survey under way, fed the points in input order.
struct Surveying {
    count: usize,
    stride: usize,
    bounds: Option<BoundingBox<f64>>,
    sample: Vec<Point3<f64>>,
    fits_f32: bool,
    top: Point3<f64>,
    attributes: Option<PointCloud<f64>>,
}

impl Surveying {
    fn new() -> Self {
        Surveying {
            count: 0,
            stride: 1,
            bounds: None,
            sample: Vec::new(),
            fits_f32: true,
            top: Point3::origin(),
            attributes: None,
        }
    }

    /// Adds the next points (every s-th goes to the sample, s doubling as it fills).
    fn add(&mut self, chunk: &PointCloud<f64>) -> Result<(), String> {
        self.fits_f32 &= chunk.fits_f32();
        if self.attributes.is_none() {
            self.attributes = Some(empty_like(chunk)?);
        }
        for p in chunk.positions() {
            match &mut self.bounds {
                Some(b) => b.grow(p),
                None => self.bounds = Some(BoundingBox { min: *p, max: *p }),
            }
            if self.count == 0 || p.z > self.top.z {
                self.top = *p;
            }
            if self.count % self.stride == 0 {
                self.sample.push(*p);
                if self.sample.len() == SAMPLE {
                    self.sample = std::mem::take(&mut self.sample)
                        .into_iter()
                        .step_by(2)
                        .collect();
                    self.stride *= 2;
                }
            }
            self.count += 1;
        }
        Ok(())
    }

    fn finish(self, normals: bool, dropped: usize, name: &Path) -> Result<Survey, String> {
        let bounds = self
            .bounds
            .ok_or_else(|| format!("{}: no points to project", name.display()))?;
        Ok(Survey {
            count: self.count,
            attributes: match self.attributes {
                Some(a) => a,
                None => PointCloud::new(Vec::new()).map_err(|e| e.to_string())?,
            },
            bounds,
            sample: self.sample,
            normals,
            fits_f32: self.fits_f32,
            top: self.top,
            dropped,
        })
    }
}

/// Reads the input once for its survey.
pub(super) fn survey(path: &Path) -> Result<Survey, String> {
    let mut chunks = PointChunks::<f64>::open(path).map_err(|e| e.to_string())?;
    let left_out = chunks.left_out();
    if !left_out.is_empty() {
        return Err(format!(
            "{}: streaming keeps positions and normals only, and this file also holds {} (give a --memory budget it fits in, or convert it without them)",
            path.display(),
            left_out.join(", ")
        ));
    }
    let mut surveying = Surveying::new();
    while let Some(chunk) = chunks.next_chunk(CHUNK).map_err(|e| e.to_string())? {
        surveying.add(&chunk)?;
    }
    surveying.finish(chunks.has_normals(), chunks.dropped_non_finite(), path)
}

/// The survey of a cloud in memory, read from `name`: what [`survey`] finds in its file.
pub(super) fn survey_of(cloud: &PointCloud<f64>, name: &Path) -> Result<Survey, String> {
    let mut surveying = Surveying::new();
    surveying.add(cloud)?;
    surveying.finish(cloud.normals().is_some(), 0, name)
}

/// A first guess at the default h, from the sample's mean spacing scaled to the whole
/// set's density (spacing ∝ 1/√density on a surface): it only sizes the spill's halo,
/// which is checked against the exact h and widened where it falls short.
pub(super) fn guess_h(survey: &Survey, args: &SurfaceArgs) -> Result<f64, String> {
    let index = KdTreeIndex::new(&survey.sample);
    let spacing = pss_core::mean_spacing_with(&survey.sample, &index, SPACING_NEIGHBOURS)
        .map(|s| s * (survey.sample.len() as f64 / survey.count as f64).sqrt());
    Ok(args.scale_with(|| Ok(spacing), survey.count, None, true)?.h)
}
