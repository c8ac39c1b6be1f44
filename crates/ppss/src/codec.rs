//! The PPSS encoder and decoder (sections 3.3 and 3.4).
//!
//! Encoding: choose the base set P₀ ⊂ R ([`crate::base`]), code its positions through the
//! octree ([`crate::octree`]), correct each decoded base point along the normal of its own
//! model on S_{P₀} by a quantised displacement (the octree's cells leave a normal error that
//! costs fewer bits this way than in more octree levels), then refine level by level
//! ([`crate::refine`]): every kept sample a is projected on S_P, giving H_P(a) and g_P(a),
//! the reference polynomial g_R is fitted over the same plane, and the displacement
//! Δ = g_R(0, 0) − g_P(0, 0) (Eq. 3.4) is quantised with step 2·E·diagonal, so that its
//! error is at most E·diagonal. The level's new point is q + (g_P(0, 0) + Δ̂)·n (Eq. 3.6)
//! with the *dequantised* Δ̂, exactly what the decoder computes.
//!
//! Two encoder-side refinements of Δ, which the decoder never sees (it reads a scalar along
//! n either way), and one veto:
//!
//! - Δ is moved by Newton steps to where the line q + t·n meets S_R ([`displacements`]):
//!   over a tilted plane, g_R averages the two sides of a thin part.
//! - On the last level, Δ is moved so that the MLS surface of the whole decoded set, at
//!   pss's default radius for it, passes through S_R ([`compensate_last_level`]): points
//!   lying on S_R give back S_R smoothed once more, not S_R.
//! - A sample whose displacement exceeds ρ, or where R cannot be fitted, is vetoed (one
//!   adaptive bit a sample): S_P is wrong there, and no later level would move the point.
//!
//! Decoding runs the same code on the same points and reads Δ̂ where the encoder computed
//! Δ, so it regenerates the encoder's points bit for bit (see the crate docs).

use std::time::Instant;

use pss_core::prelude::KdTreeIndex;
use pss_core::{BoundingBox, Point3};
use pss_mls::{BuiltinDomain, DEFAULT_RADIUS_FACTOR, Degree, Weight};

use crate::base::{self, BaseOptions};
use crate::entropy::{BitModel, BitReader, BitWriter, IntegerModels, magnitude_class};
use crate::error::PpssError;
use crate::format::{Blocks, Fields, MAGIC, MAX_LEVELS, Payload, VERSION, write_block};
use crate::octree::{self, Grid, MAX_DEPTH};
use crate::refine::{LevelParams, refine, spacing_slack};
use crate::surface::{
    BATCH, LocalModel, Recipe, domain_code, domain_of_code, local_models, mean_spacing,
    project_onto, reference_heights,
};

/// The largest quantised displacement, in steps: larger ones are clamped (and the bound
/// reported as missed). 2³⁰ steps of 2·E·diagonal are far beyond any surface.
const MAX_STEPS: i64 = 1 << 30;
/// The neglect radius of the levels' surfaces S_P, in mean spacings of P: 2.5 (about 20
/// neighbours), smaller than pss's default of 3.6 for an input's surface, because the coarse
/// levels are sparse where the shape is thin (ears, fins): at 3.6 their surfaces blend the
/// two sides. Chosen on the tuning set (the kitten), see BENCHMARKS.md.
pub const LEVEL_RADIUS_FACTOR: f64 = 2.5;
/// Fixed-point steps of the last level's compensation ([`compensate_last_level`]); see
/// [`SNAP_STEPS`].
const COMPENSATION_STEPS: usize = 3;
/// Newton steps of the encoder's displacement toward S_R (see [`displacements`]): one, and
/// three steps of the compensation, chosen on the tuning set (the kitten, against two and
/// four, and two and two).
const SNAP_STEPS: usize = 1;
/// The encoder vetoes a sample whose displacement exceeds this many ρ of its level: S_P is
/// wrong there (two sheets blended, a thin part), and a point so far from its sample would
/// carry the error into every finer level.
const VETO_RHOS: f64 = 1.0;
/// The most points a file may describe, over all levels.
const MAX_POINTS: usize = 1 << 28;
/// Contexts of the displacement coder: by level and by the parent's magnitude class.
const CLASSES: usize = 17;

/// How to encode. [`EncodeOptions::new`] gives the defaults for an error bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncodeOptions {
    /// The bound on each displacement's quantisation error, relative to the bounding box's
    /// diagonal (section 3.4's user-specified accuracy).
    pub error: f64,
    /// The refinement levels; `None`: refine until ρ falls to [`EncodeOptions::stop_ratio`]
    /// times the input's mean spacing.
    pub levels: Option<usize>,
    /// The seed of the base set's visiting order.
    pub seed: u64,
    /// The reference domain of every plane.
    pub domain: BuiltinDomain,
    /// The polynomial degree.
    pub degree: usize,
    /// The neglect radius of the input's own surface S_R (the reference fits g_R); `None`:
    /// 3.6 mean spacings, as everywhere in pss.
    pub radius: Option<f64>,
    /// The base set's weight radius, in units of S_R's radius: its h is the radius of the
    /// neighbourhood each base point removes (Eq. 3.5), so it sets P₀'s spacing.
    pub base_scale: f64,
    /// The largest angle between H_R(r) and H_Q(r) of a base point, in degrees.
    pub max_deviation_deg: f64,
    /// The base grid's cell, in units of the base spacing h.
    pub base_cell: f64,
    /// Where refinement stops without `levels`: ρ below this many input spacings.
    pub stop_ratio: f64,
}

impl EncodeOptions {
    /// The defaults for error bound `error` (relative to the diagonal). The constants were
    /// chosen on the tuning set of BENCHMARKS.md (kitten, spot), never on the meshes it
    /// reports as measured.
    pub fn new(error: f64) -> Self {
        EncodeOptions {
            error,
            levels: None,
            seed: 0,
            domain: BuiltinDomain::Thesis,
            degree: 2,
            radius: None,
            base_scale: 2.0,
            max_deviation_deg: 10.0,
            base_cell: 0.25,
            stop_ratio: 0.4,
        }
    }
}

/// What one level (0 for the base set) cost and gave.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelReport {
    /// The level: 0 for P₀.
    pub level: usize,
    /// Points added at this level.
    pub inserted: usize,
    /// Points after this level.
    pub total: usize,
    /// Bytes of this level's block.
    pub bytes: usize,
    /// Bits of the level's displacements per inserted point (for level 0: position bits
    /// and correction together).
    pub bits_per_point: f64,
    /// The file's bits so far over the points so far.
    pub cumulative_bits_per_point: f64,
    /// ρ of the level (0 for the base set).
    pub rho: f64,
    /// The radius of the surface the level refines (for level 0, of S_{P₀}).
    pub radius: f64,
    /// Displacements clamped at the largest code (their bound is not met).
    pub clamped: usize,
    /// Seconds the level took.
    pub seconds: f64,
}

/// An encoded PPSS: the file's bytes and a report per level.
#[derive(Clone, Debug)]
pub struct Encoded {
    /// The `.ppss` file.
    pub bytes: Vec<u8>,
    /// One report a level, base first.
    pub levels: Vec<LevelReport>,
    /// The points the decoder regenerates, base first (the encoder's final set).
    pub points: Vec<Point3<f64>>,
}

/// The parameters a file records in its HEAD block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Header {
    /// The reference domain.
    pub domain: BuiltinDomain,
    /// The polynomial degree.
    pub degree: Degree,
    /// Refinement levels the encoder wrote.
    pub levels: usize,
    /// Points of the encoded input R.
    pub input_count: u64,
    /// The error bound relative to the diagonal.
    pub error: f64,
    /// The input's bounding-box diagonal.
    pub diagonal: f64,
    /// The quantisation step of the displacements: 2·error·diagonal.
    pub step: f64,
    /// The base set's grid.
    pub grid: Grid,
    /// Points of P₀.
    pub base_count: usize,
    /// The radius of S_{P₀} for the base corrections.
    pub base_radius: f64,
}

impl Header {
    fn recipe(&self) -> Recipe {
        Recipe {
            domain: self.domain,
            degree: self.degree,
        }
    }

    fn write(&self) -> Vec<u8> {
        let mut p = Payload::default();
        p.u8(domain_code(self.domain))
            .u8(self.degree.get() as u8)
            .u8(self.levels as u8)
            .u64(self.input_count)
            .f64(self.error)
            .f64(self.diagonal)
            .f64(self.step);
        for c in self.grid.min {
            p.f64(c);
        }
        p.f64(self.grid.cell)
            .u8(self.grid.depth)
            .u32(self.base_count as u32)
            .f64(self.base_radius);
        p.0
    }

    fn read(payload: &[u8]) -> Result<Header, PpssError> {
        let what = "header";
        let bad = |reason: String| PpssError::Corrupt { what, reason };
        let mut f = Fields::new(payload, what);
        let code = f.u8()?;
        let domain =
            domain_of_code(code).ok_or_else(|| bad(format!("unknown domain code {code}")))?;
        let d = f.u8()?;
        let degree =
            Degree::new(d as usize).map_err(|_| bad(format!("degree {d} is not 0 to 4")))?;
        let levels = f.u8()? as usize;
        if levels > MAX_LEVELS {
            return Err(bad(format!(
                "{levels} levels, more than the {MAX_LEVELS} allowed"
            )));
        }
        let input_count = f.u64()?;
        let error = f.f64("the error bound")?;
        let diagonal = f.f64("the diagonal")?;
        let step = f.f64("the step")?;
        let min = [
            f.f64("the grid corner")?,
            f.f64("the grid corner")?,
            f.f64("the grid corner")?,
        ];
        let cell = f.f64("the grid cell")?;
        let depth = f.u8()?;
        let base_count = f.u32()? as usize;
        let base_radius = f.f64("the base radius")?;
        f.finish()?;
        if !(error > 0.0 && diagonal > 0.0 && step > 0.0 && cell > 0.0 && base_radius > 0.0) {
            return Err(bad(
                "a scale (error, diagonal, step, cell or radius) is not positive".into(),
            ));
        }
        if depth == 0 || depth > MAX_DEPTH {
            return Err(bad(format!(
                "base grid depth {depth} is not 1 to {MAX_DEPTH}"
            )));
        }
        if base_count == 0 || base_count > MAX_POINTS {
            return Err(bad(format!(
                "base count {base_count} is not 1 to {MAX_POINTS}"
            )));
        }
        Ok(Header {
            domain,
            degree,
            levels,
            input_count,
            error,
            diagonal,
            step,
            grid: Grid { min, cell, depth },
            base_count,
            base_radius,
        })
    }
}

/// The displacement coder's adaptive models, one set a context (level, parent's class),
/// made on first use.
struct Contexts {
    models: Vec<Option<Box<IntegerModels>>>,
    /// The encoder's veto of a sample, by level.
    vetoes: Vec<BitModel>,
}

impl Contexts {
    fn new() -> Self {
        Contexts {
            models: (0..(MAX_LEVELS + 1) * CLASSES).map(|_| None).collect(),
            vetoes: vec![BitModel::default(); MAX_LEVELS + 1],
        }
    }

    fn veto(&mut self, level: usize) -> &mut BitModel {
        &mut self.vetoes[level.min(MAX_LEVELS)]
    }

    fn at(&mut self, level: usize, parent: i32) -> &mut IntegerModels {
        let class = magnitude_class(parent).min(CLASSES - 1);
        let slot = level.min(MAX_LEVELS) * CLASSES + class;
        self.models[slot].get_or_insert_with(Default::default)
    }
}

/// Δ quantised to steps, clamped to ±[`MAX_STEPS`]; and whether it was clamped.
fn quantise(delta: f64, step: f64) -> (i32, bool) {
    let k = (delta / step).round();
    if k.abs() > MAX_STEPS as f64 || !k.is_finite() {
        let s = if k < 0.0 { -MAX_STEPS } else { MAX_STEPS };
        return (s as i32, true);
    }
    (k as i32, false)
}

/// The neglect radius of a level's surface: [`LEVEL_RADIUS_FACTOR`] mean spacings.
fn level_radius(points: &[Point3<f64>], index: &KdTreeIndex<f64>) -> Result<f64, PpssError> {
    Ok(LEVEL_RADIUS_FACTOR * mean_spacing(points, index)?)
}

/// The base grid's depth for cells of at most `cell` over a cube of side `side`.
fn grid_depth(side: f64, cell: f64) -> u8 {
    let levels = (side / cell).log2().ceil();
    levels.clamp(1.0, f64::from(MAX_DEPTH)) as u8
}

/// Encodes `points` (the reference set R) as a progressive point set surface.
/// `progress` hears of each level as it is finished.
pub fn encode(
    points: &[Point3<f64>],
    options: &EncodeOptions,
    progress: &mut dyn FnMut(&LevelReport),
) -> Result<Encoded, PpssError> {
    check_options(options)?;
    if points.len() < 16 {
        return Err(PpssError::Input(format!(
            "{} points; PPSS needs at least 16",
            points.len()
        )));
    }
    if let Some(i) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(PpssError::Input(format!("point {i} is not finite")));
    }
    let bbox = BoundingBox::of_points(points.iter())
        .ok_or_else(|| PpssError::Input("no points".into()))?;
    let diagonal = bbox.diagonal();
    if diagonal.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(PpssError::Input("every point is the same".into()));
    }
    let degree = Degree::new(options.degree).map_err(|_| PpssError::InvalidParameter {
        name: "degree",
        value: options.degree.to_string(),
        reason: "must be 0 to 4",
    })?;
    let recipe = Recipe {
        domain: options.domain,
        degree,
    };
    let step = 2.0 * options.error * diagonal;
    let started = Instant::now();
    let r_index = KdTreeIndex::new(points);
    let r_spacing = mean_spacing(points, &r_index)?;
    let r_radius = options.radius.unwrap_or(DEFAULT_RADIUS_FACTOR * r_spacing);

    // The base set and its positions through the octree.
    let base_options = BaseOptions {
        radius: options.base_scale * r_radius,
        max_deviation: options.max_deviation_deg.to_radians(),
        seed: options.seed,
        domain: options.domain,
    };
    let chosen = base::select(points, &r_index, &base_options)?;
    let base: Vec<Point3<f64>> = chosen.iter().map(|&i| points[i]).collect();
    let hole = pss_mls::Gaussian::from_radius(base_options.radius)?.h();
    let side = (bbox.max - bbox.min).max();
    let depth = grid_depth(side, options.base_cell * hole);
    let grid = Grid::covering(&base, depth)?;
    let (octree_bytes, base) = octree::encode(&base, &grid);
    if base.len() < 8 {
        return Err(PpssError::Input(format!(
            "the base set has only {} points; the input is too small or too sparse for its radius",
            base.len()
        )));
    }
    let b_index = KdTreeIndex::new(&base);
    let base_radius = level_radius(&base, &b_index)?;
    let header = Header {
        domain: options.domain,
        degree,
        levels: 0,
        input_count: points.len() as u64,
        error: options.error,
        diagonal,
        step,
        grid,
        base_count: base.len(),
        base_radius,
    };

    // The base corrections along the normals of S_{P₀}.
    let mut contexts = Contexts::new();
    let mut clamped = 0;
    let models = local_models(&base, &b_index, base_radius, recipe, &base)?;
    let deltas = displacements(points, &r_index, r_radius, recipe, &models, f64::INFINITY)?;
    let mut writer = BitWriter::default();
    let mut level_points = base.clone();
    let mut steps = vec![0i32; base.len()];
    for (i, (model, k)) in models.iter().zip(&deltas).enumerate() {
        if let (Some(model), Some(delta)) = (model, k) {
            let k = &delta.map_or(0, |d| {
                let (k, clamp) = quantise(d, step);
                clamped += usize::from(clamp);
                k
            });
            writer.integer(contexts.at(0, 0), *k);
            level_points[i] = model.lift(0.0, 0.0, f64::from(*k) * step);
            steps[i] = *k;
        }
    }
    let corrections = writer.finish();
    let mut base_payload = Payload::default();
    base_payload
        .u32(octree_bytes.len() as u32)
        .bytes(&octree_bytes)
        .bytes(&corrections);

    let mut bytes = MAGIC.to_vec();
    bytes.push(VERSION);
    // The header's level count is patched in once the levels are known.
    let header_at = bytes.len();
    write_block(&mut bytes, b"HEAD", &header.write());
    write_block(&mut bytes, b"BASE", &base_payload.0);
    let mut reports = vec![LevelReport {
        level: 0,
        inserted: base.len(),
        total: base.len(),
        bytes: bytes.len(),
        bits_per_point: (8 + base_payload.0.len() + 4) as f64 * 8.0 / base.len() as f64,
        cumulative_bits_per_point: bytes.len() as f64 * 8.0 / base.len() as f64,
        rho: 0.0,
        radius: base_radius,
        clamped,
        seconds: started.elapsed().as_secs_f64(),
    }];
    progress(&reports[0]);

    // The levels.
    let mut level = 1;
    let mut rho = 0.5 * mean_spacing(&level_points, &KdTreeIndex::new(&level_points))?;
    // The last level: the one whose points the final surface is compensated with.
    let last_level = match options.levels {
        Some(l) => l.min(MAX_LEVELS),
        None => (1..=MAX_LEVELS)
            .take_while(|&k| rho / f64::from(1u32 << (k - 1)) >= options.stop_ratio * r_spacing)
            .last()
            .unwrap_or(0),
    };
    loop {
        let wanted = match options.levels {
            Some(l) => level <= l,
            None => rho >= options.stop_ratio * r_spacing,
        };
        if !wanted || level > MAX_LEVELS {
            break;
        }
        let started = Instant::now();
        let p_index = KdTreeIndex::new(&level_points);
        let params = LevelParams {
            rho,
            radius: level_radius(&level_points, &p_index)?,
            slack: spacing_slack(rho, &header.grid),
        };
        let samples = refine(&level_points, &p_index, recipe, &params, usize::MAX)?;
        let mut clamped = 0;
        let veto_beyond = VETO_RHOS * rho;
        // Every sample's plane, g_P(0, 0) and displacement (`None`: vetoed), in blocks,
        // so that only one block's full local models are held at a time.
        let mut planned: Vec<Planned> = Vec::with_capacity(samples.len());
        for chunk in samples.chunks(BATCH) {
            let positions: Vec<Point3<f64>> = chunk.iter().map(|s| s.position).collect();
            let models = local_models(&level_points, &p_index, params.radius, recipe, &positions)?;
            let deltas = displacements(points, &r_index, r_radius, recipe, &models, veto_beyond)?;
            for ((sample, model), delta) in chunk.iter().zip(&models).zip(deltas) {
                let (Some(model), Some(delta)) = (model, delta) else {
                    continue;
                };
                planned.push(Planned {
                    parent: sample.parent,
                    origin: model.frame.origin,
                    normal: model.frame.normal,
                    g_p: model.polynomial.value(0.0, 0.0),
                    delta,
                });
            }
        }
        let found = planned.len();
        // The samples and P's tree are done with: the compensation's buffers take their room.
        drop(samples);
        drop(p_index);
        if level == last_level {
            compensate_last_level(
                points,
                &r_index,
                r_radius,
                recipe,
                &level_points,
                &mut planned,
            )?;
        }
        let mut writer = BitWriter::default();
        let mut inserted = Vec::new();
        let mut new_steps = Vec::new();
        for plan in &planned {
            writer.bit(contexts.veto(level), plan.delta.is_none());
            let Some(delta) = plan.delta else { continue };
            let (k, clamp) = quantise(delta, step);
            clamped += usize::from(clamp);
            writer.integer(contexts.at(level, steps[plan.parent]), k);
            inserted.push(plan.landing(f64::from(k) * step));
            new_steps.push(k);
        }
        if inserted.is_empty() {
            break;
        }
        let coded = writer.finish();
        let mut payload = Payload::default();
        payload
            .u8(level as u8)
            .f64(params.rho)
            .f64(params.radius)
            .u32(found as u32)
            .bytes(&coded);
        let before = bytes.len();
        write_block(&mut bytes, b"LEVL", &payload.0);
        level_points.extend_from_slice(&inserted);
        steps.extend_from_slice(&new_steps);
        let report = LevelReport {
            level,
            inserted: inserted.len(),
            total: level_points.len(),
            bytes: bytes.len() - before,
            bits_per_point: coded.len() as f64 * 8.0 / inserted.len() as f64,
            cumulative_bits_per_point: bytes.len() as f64 * 8.0 / level_points.len() as f64,
            rho,
            radius: params.radius,
            clamped,
            seconds: started.elapsed().as_secs_f64(),
        };
        progress(&report);
        reports.push(report);
        level += 1;
        rho *= 0.5;
    }
    // Patch the level count into the header block, and its checksum.
    let mut header = header;
    header.levels = reports.len() - 1;
    let mut head = Vec::new();
    write_block(&mut head, b"HEAD", &header.write());
    bytes.splice(header_at..header_at + head.len(), head);
    Ok(Encoded {
        bytes,
        levels: reports,
        points: level_points,
    })
}

impl EncodeOptions {
    /// Checks every option's range; [`encode`] does too.
    pub fn validate(&self) -> Result<(), PpssError> {
        check_options(self)
    }
}

fn check_options(o: &EncodeOptions) -> Result<(), PpssError> {
    let bad = |name, value: f64, reason| {
        Err(PpssError::InvalidParameter {
            name,
            value: value.to_string(),
            reason,
        })
    };
    if !(o.error > 0.0 && o.error < 1.0) {
        return bad(
            "error bound",
            o.error,
            "must be between 0 and 1 (a fraction of the diagonal)",
        );
    }
    if !(o.base_scale >= 1.0 && o.base_scale <= 8.0) {
        return bad("base scale", o.base_scale, "must be 1 to 8");
    }
    if !(o.max_deviation_deg > 0.0 && o.max_deviation_deg <= 90.0) {
        return bad(
            "base deviation",
            o.max_deviation_deg,
            "must be above 0 and at most 90 degrees",
        );
    }
    if !(o.base_cell > 0.0 && o.base_cell <= 1.0) {
        return bad("base cell", o.base_cell, "must be above 0 and at most 1");
    }
    if !(o.stop_ratio > 0.0 && o.stop_ratio.is_finite()) {
        return bad("stop ratio", o.stop_ratio, "must be positive");
    }
    if let Some(r) = o.radius
        && !(r > 0.0 && r.is_finite())
    {
        return bad("radius", r, "must be positive");
    }
    if let Some(l) = o.levels
        && l > MAX_LEVELS
    {
        return bad("levels", l as f64, "must be at most 16");
    }
    Ok(())
}

/// The displacements of the points whose model exists (`None` where there is
/// none), or `Some(None)`, a veto, where R cannot be fitted there or |Δ| exceeds
/// `veto_beyond` (S_P is wrong there: the sample is dropped).
///
/// Δ starts as Eq. 3.4's g_R(0, 0) − g_P(0, 0), the reference polynomial over H_P(a).
/// Where H_P(a) is tilted against the reference surface and R is thin (a bunny's ears),
/// that polynomial averages the two sides and its height lies off S_R; and no later level
/// moves a point once inserted. So the encoder then refines Δ by [`SNAP_STEPS`] Newton
/// steps toward the intersection of the line q + t·n with S_R: from x = q + (g_P + Δ)·n,
/// with P_R(x) and the normal n_R there, Δ += ⟨n_R, P_R(x) − x⟩ / ⟨n_R, n⟩ (skipped where
/// the line meets S_R at a grazing angle, |⟨n_R, n⟩| < 1/2). The decoder is unchanged: it
/// reads a scalar along n either way.
#[allow(clippy::too_many_arguments)]
fn displacements(
    reference: &[Point3<f64>],
    index: &KdTreeIndex<f64>,
    radius: f64,
    recipe: Recipe,
    models: &[Option<LocalModel>],
    veto_beyond: f64,
) -> Result<Vec<Option<Option<f64>>>, PpssError> {
    let frames: Vec<_> = models.iter().flatten().map(|m| m.frame).collect();
    let heights = reference_heights(reference, index, radius, recipe.degree, &frames)?;
    let mut heights = heights.into_iter();
    // Δ of each model, `None` where g_R does not exist.
    let mut deltas: Vec<Option<Option<f64>>> = models
        .iter()
        .map(|m| {
            let m = m.as_ref()?;
            Some(
                heights
                    .next()
                    .flatten()
                    .map(|g_r| g_r - m.polynomial.value(0.0, 0.0)),
            )
        })
        .collect();
    for _ in 0..SNAP_STEPS {
        let landing: Vec<Point3<f64>> = models
            .iter()
            .zip(&deltas)
            .filter_map(|(m, d)| Some(m.as_ref()?.lift(0.0, 0.0, (*d)??)))
            .collect();
        let projected = project_onto(reference, index, radius, recipe, &landing)?;
        let mut projected = projected.into_iter().zip(landing);
        for (m, d) in models.iter().zip(deltas.iter_mut()) {
            let (Some(m), Some(Some(d))) = (m, d) else {
                continue;
            };
            let Some((Some((p, n_r)), x)) = projected.next() else {
                continue;
            };
            let cos = n_r.dot(&m.frame.normal);
            if cos.abs() >= 0.5 {
                *d += n_r.dot(&(p - x)) / cos;
            }
        }
    }
    Ok(deltas
        .into_iter()
        .map(|d| Some(d?.filter(|delta| delta.abs() <= veto_beyond)))
        .collect())
}

/// A kept sample's plane H_P(a) (origin q, normal n), g_P(0, 0) and displacement
/// (`None`: vetoed), before quantisation.
struct Planned {
    parent: usize,
    origin: Point3<f64>,
    normal: pss_core::Vector3<f64>,
    g_p: f64,
    delta: Option<f64>,
}

impl Planned {
    /// q + (g_P(0, 0) + Δ)·n (Eq. 3.6): the operations of [`LocalModel::lift`] at the
    /// origin on the same frame (its tangents follow from n by the one rule), so the
    /// decoder's bits.
    fn landing(&self, delta: f64) -> Point3<f64> {
        pss_mls::Frame::new(self.origin, self.normal).to_world(0.0, 0.0, self.g_p + delta)
    }
}

/// The encoder's compensation of the last level (encoder only; the decoder reads Δ as
/// ever): the points of the last level are moved along their normals so that the MLS
/// surface of the whole decoded set, at pss's default radius for it (3.6 mean spacings,
/// what `pss distance` and every command take), passes through S_R at them. Points on S_R
/// alone do not give S_R back: their surface is S_R smoothed once more. With t = P_R(x₀)
/// at the first landings x₀, each of [`COMPENSATION_STEPS`] fixed-point steps adds
/// ⟨n, t − P_F(x)⟩ to Δ, where F is the decoded set with the current landings x.
fn compensate_last_level(
    reference: &[Point3<f64>],
    r_index: &KdTreeIndex<f64>,
    r_radius: f64,
    recipe: Recipe,
    level_points: &[Point3<f64>],
    planned: &mut [Planned],
) -> Result<(), PpssError> {
    let live: Vec<usize> = (0..planned.len())
        .filter(|&j| planned[j].delta.is_some())
        .collect();
    let landings = |planned: &[Planned]| -> Vec<Point3<f64>> {
        live.iter()
            .map(|&j| planned[j].landing(planned[j].delta.unwrap_or(0.0)))
            .collect()
    };
    // The targets on S_R, once: the landings move by a few steps of the bound only.
    let targets = project_onto(reference, r_index, r_radius, recipe, &landings(planned))?;
    // The decoded set's radius, once: its mean spacing moves by as little.
    let mut radius = None;
    for _ in 0..COMPENSATION_STEPS {
        let landing = landings(planned);
        let mut decoded = level_points.to_vec();
        decoded.extend_from_slice(&landing);
        let d_index = KdTreeIndex::new(&decoded);
        let d_radius = match radius {
            Some(r) => r,
            None => *radius.insert(DEFAULT_RADIUS_FACTOR * mean_spacing(&decoded, &d_index)?),
        };
        let on_decoded = project_onto(&decoded, &d_index, d_radius, recipe, &landing)?;
        for ((&j, f), t) in live.iter().zip(on_decoded).zip(&targets) {
            if let (Some((pf, _)), Some((t, _)), Some(d)) = (f, t, planned[j].delta.as_mut()) {
                *d += planned[j].normal.dot(&(t - pf));
            }
        }
    }
    Ok(())
}

/// One level of a file as [`read_info`] sees it, without decoding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelInfo {
    /// The level (0 for the base set).
    pub level: usize,
    /// ρ (0 for the base set).
    pub rho: f64,
    /// The radius of the surface the level refines.
    pub radius: f64,
    /// Points the level adds.
    pub count: usize,
    /// Bytes of its block.
    pub bytes: usize,
}

/// A file's header and levels.
#[derive(Clone, Debug, PartialEq)]
pub struct PpssInfo {
    /// The parameters.
    pub header: Header,
    /// The levels present, base first.
    pub levels: Vec<LevelInfo>,
    /// The file's size.
    pub bytes: usize,
}

/// Reads the header and the levels' sizes, checking every block's checksum.
pub fn read_info(bytes: &[u8]) -> Result<PpssInfo, PpssError> {
    let (header, base, levels) = split(bytes)?;
    let mut out = vec![LevelInfo {
        level: 0,
        rho: 0.0,
        radius: header.base_radius,
        count: header.base_count,
        bytes: base.len() + 12,
    }];
    for l in &levels {
        out.push(LevelInfo {
            level: l.level,
            rho: l.params.rho,
            radius: l.params.radius,
            count: l.count,
            bytes: l.block_bytes,
        });
    }
    Ok(PpssInfo {
        header,
        levels: out,
        bytes: bytes.len(),
    })
}

/// A level block, parsed.
struct LevelBlock<'a> {
    level: usize,
    params: LevelParams,
    count: usize,
    coded: &'a [u8],
    block_bytes: usize,
}

/// The header, the base payload and the level blocks of a file, every checksum checked.
fn split(bytes: &[u8]) -> Result<(Header, &[u8], Vec<LevelBlock<'_>>), PpssError> {
    let mut blocks = Blocks::new(bytes)?;
    let head = blocks.next("HEAD", "")?;
    expect_tag(&head.tag, b"HEAD", head.offset)?;
    let header = Header::read(head.payload)?;
    let base = blocks.next("BASE", "")?;
    expect_tag(&base.tag, b"BASE", base.offset)?;
    let mut levels = Vec::new();
    let mut total = header.base_count;
    while !blocks.at_end() {
        let level = levels.len() + 1;
        let hint = format!(
            "; levels 0..={} are complete (decode them with --level {})",
            level - 1,
            level - 1
        );
        let block = blocks.next(&format!("level {level}"), &hint)?;
        expect_tag(&block.tag, b"LEVL", block.offset)?;
        let mut f = Fields::new(block.payload, "level block");
        let stored = f.u8()? as usize;
        if stored != level || level > header.levels {
            return Err(PpssError::Corrupt {
                what: "level block",
                reason: format!(
                    "block at byte {} says level {stored} where level {level} of {} is due",
                    block.offset, header.levels
                ),
            });
        }
        let rho = f.f64("ρ")?;
        let radius = f.f64("the radius")?;
        let count = f.u32()? as usize;
        let coded = f.bytes(block.payload.len() - 1 - 8 - 8 - 4)?;
        let tiny = header.diagonal * 1e-9;
        if !(rho > tiny && radius > rho) {
            return Err(PpssError::Corrupt {
                what: "level block",
                reason: format!(
                    "level {level}: ρ = {rho} and radius {radius} are not a refinement's (ρ above 1e-9 of the diagonal, radius above ρ)"
                ),
            });
        }
        // A displacement costs at least the adaptive zero flag's floor: 1/2⁸ bit is far
        // below it, so a count beyond 2¹¹ a byte is a lie.
        if count == 0 || count > 2048 * coded.len().max(1) || total + count > MAX_POINTS {
            return Err(PpssError::Corrupt {
                what: "level block",
                reason: format!(
                    "level {level} claims {count} points in {} bytes",
                    coded.len()
                ),
            });
        }
        total += count;
        levels.push(LevelBlock {
            level,
            params: LevelParams {
                rho,
                radius,
                // Version 1's spacing test had no allowance.
                slack: if blocks.version >= 2 {
                    spacing_slack(rho, &header.grid)
                } else {
                    0.0
                },
            },
            count,
            coded,
            block_bytes: block.payload.len() + 12,
        });
    }
    Ok((header, base.payload, levels))
}

fn expect_tag(tag: &[u8; 4], want: &[u8; 4], offset: usize) -> Result<(), PpssError> {
    if tag != want {
        return Err(PpssError::Corrupt {
            what: "block tag",
            reason: format!(
                "byte {offset} starts a {:?} block where {:?} is due",
                String::from_utf8_lossy(tag),
                String::from_utf8_lossy(want)
            ),
        });
    }
    Ok(())
}

/// A decoded PPSS.
#[derive(Clone, Debug)]
pub struct Decoded {
    /// The file's parameters.
    pub header: Header,
    /// The points of levels 0..=k, base first, each level's in the encoder's order.
    pub points: Vec<Point3<f64>>,
    /// The level of each point.
    pub level_of: Vec<u8>,
    /// Points after each decoded level.
    pub totals: Vec<usize>,
}

/// Decodes levels 0..=`up_to` (all the file holds where `None`). `progress` hears of each
/// level (index, points so far) as it is decoded.
pub fn decode(
    bytes: &[u8],
    up_to: Option<usize>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Decoded, PpssError> {
    // Only the blocks needed: a file cut after the last level asked for decodes.
    let (header, base_payload, levels) = match up_to {
        Some(k) => split_prefix(bytes, k)?,
        None => split(bytes)?,
    };
    if let Some(k) = up_to
        && k > levels.len()
    {
        return Err(PpssError::NoSuchLevel {
            asked: k,
            available: levels.len(),
        });
    }
    let recipe = header.recipe();
    let step = header.step;
    // The base set.
    let mut f = Fields::new(base_payload, "base block");
    let octree_len = f.u32()? as usize;
    let octree_bytes = f.bytes(octree_len)?;
    let corrections = f.bytes(base_payload.len() - 4 - octree_len)?;
    if header.base_count > 2048 * octree_len.max(1) {
        return Err(PpssError::Corrupt {
            what: "base block",
            reason: format!(
                "{} base points in {octree_len} octree bytes",
                header.base_count
            ),
        });
    }
    let base = octree::decode(octree_bytes, &header.grid, header.base_count)?;
    let b_index = KdTreeIndex::new(&base);
    let models = local_models(&base, &b_index, header.base_radius, recipe, &base)?;
    let mut reader = BitReader::new(corrections, "base corrections")?;
    let mut contexts = Contexts::new();
    let mut points = base.clone();
    let mut steps = vec![0i32; base.len()];
    for (i, model) in models.iter().enumerate() {
        if let Some(model) = model {
            let k = read_step(&mut reader, contexts.at(0, 0), 0)?;
            points[i] = model.lift(0.0, 0.0, f64::from(k) * step);
            steps[i] = k;
        }
    }
    let mut level_of = vec![0u8; points.len()];
    let mut totals = vec![points.len()];
    progress(0, points.len());
    for block in levels.iter().take(up_to.unwrap_or(usize::MAX)) {
        let p_index = KdTreeIndex::new(&points);
        let limit = 2 * block.count + 1024;
        let samples = refine(&points, &p_index, recipe, &block.params, limit)?;
        if samples.len() > limit {
            return Err(PpssError::OutOfStep {
                level: block.level,
                expected: block.count,
                found: samples.len(),
            });
        }
        let mut reader = BitReader::new(block.coded, "level displacements")?;
        let mut inserted = Vec::with_capacity(block.count);
        let mut new_steps = Vec::with_capacity(block.count);
        let mut found = 0;
        for chunk in samples.chunks(BATCH) {
            let positions: Vec<Point3<f64>> = chunk.iter().map(|s| s.position).collect();
            let models = local_models(&points, &p_index, block.params.radius, recipe, &positions)?;
            for (sample, model) in chunk.iter().zip(&models) {
                let Some(model) = model else { continue };
                found += 1;
                if found > block.count || reader.bit(contexts.veto(block.level)) {
                    continue;
                }
                let k = read_step(
                    &mut reader,
                    contexts.at(block.level, steps[sample.parent]),
                    block.level,
                )?;
                inserted.push(model.lift(0.0, 0.0, f64::from(k) * step));
                new_steps.push(k);
            }
        }
        if found != block.count {
            return Err(PpssError::OutOfStep {
                level: block.level,
                expected: block.count,
                found,
            });
        }
        points.extend_from_slice(&inserted);
        steps.extend_from_slice(&new_steps);
        level_of.extend(std::iter::repeat_n(block.level as u8, inserted.len()));
        totals.push(points.len());
        progress(block.level, points.len());
    }
    Ok(Decoded {
        header,
        points,
        level_of,
        totals,
    })
}

fn read_step(
    reader: &mut BitReader,
    models: &mut IntegerModels,
    level: usize,
) -> Result<i32, PpssError> {
    reader.integer(models).map_err(|_| PpssError::Corrupt {
        what: "displacements",
        reason: format!("level {level} codes a displacement beyond 2^31 steps"),
    })
}

/// [`split`] of the blocks up to level `k` only, ignoring what follows.
fn split_prefix(bytes: &[u8], k: usize) -> Result<(Header, &[u8], Vec<LevelBlock<'_>>), PpssError> {
    // Re-splitting a prefix: find the end of block k by walking the block lengths.
    let mut blocks = Blocks::new(bytes)?;
    let mut end = 5;
    for n in 0..k + 2 {
        if blocks.at_end() {
            break;
        }
        let what = match n {
            0 => "HEAD".to_string(),
            1 => "BASE".to_string(),
            l => format!("level {}", l - 1),
        };
        let b = blocks.next(&what, "")?;
        end = b.offset + b.payload.len() + 12;
    }
    split(&bytes[..end])
}
