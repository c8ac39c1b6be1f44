//! The options of the MLS surface, one set for every command that builds one (`pss project`,
//! `curvature`, `downsample`, `upsample`, `distance`, `render`, `view`; `pss normals` takes
//! its `--h` and `--radius`), and the one computation of the weight's scale from them:
//! [`choose_scale`] gives the weight, its h and its radius, from `--h`, from `--radius`, or
//! from the data, and says on stderr what it chose from the data.

use pss_core::prelude::KdTreeIndex;
use pss_core::{Point3, SpatialIndex, mean_spacing_with};
use pss_mls::surface::SPACING_NEIGHBOURS;
use pss_mls::weight::DEFAULT_NEGLECT_THRESHOLD;
use pss_mls::{
    CompactCubic, DEFAULT_RADIUS_FACTOR, Degree, Epsilon, FixedPlane, Gaussian, Interpolating,
    MlsError, PcaPlane, ThesisSolver, Weight,
};

/// The weight functions θ of the MLS sums (`--weight`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum WeightKind {
    /// θ(d) = exp(−d²/h²) (Eq. 2.4), neglected beyond 2.63·h, where θ < 10⁻³.
    Gaussian,
    /// θ = 2x³ − 3x² + 1 with x = d/h (Eq. 2.8): zero beyond h.
    Cubic,
    /// θ = e^{−d²/h²}/(1 − e^{−d²/h²} + ε) (Eq. 2.9), neglected beyond 2.63·h.
    Interpolating,
}

impl WeightKind {
    /// The weight's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            WeightKind::Gaussian => "gaussian",
            WeightKind::Cubic => "cubic",
            WeightKind::Interpolating => "interpolating",
        }
    }
}

/// The reference domains of every command that works on an MLS surface (`--domain`):
/// how the local plane H is found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Domain {
    /// The thesis's non-linear minimisation of Eq. 2.2 (section 2.2.3) in its
    /// exact-projection mode (Eqs. 2.5–2.7): a true projection. (`full` is an old spelling
    /// of it, kept until 0.2.)
    #[value(alias = "full")]
    Thesis,
    /// The plane through the point itself (the fast trade-off of section 2.2.4): fastest.
    Fixed,
    /// One weighted-PCA plane at the point (as PCL's MLS): fast.
    Pca,
}

impl From<Domain> for pss_mls::BuiltinDomain {
    fn from(d: Domain) -> Self {
        match d {
            Domain::Thesis => Self::Thesis,
            Domain::Fixed => Self::Fixed,
            Domain::Pca => Self::Pca,
        }
    }
}

impl Domain {
    /// The domain's name on the command line.
    pub fn name(self) -> &'static str {
        pss_mls::BuiltinDomain::from(self).name()
    }
}

/// ε of the interpolating weight where `--epsilon` is not given.
pub const DEFAULT_EPSILON: f64 = 0.5;

/// The weight's scale: `--h` or `--radius` (at most one of them), or neither, for the
/// default from the data. Part of [`SurfaceArgs`]; `pss normals` takes it alone.
#[derive(clap::Args, Debug, Clone, Copy, Default, PartialEq)]
pub struct ScaleArgs {
    /// The weight's scale h, in the units of the input (or give --radius).
    ///
    /// For the Gaussian and the interpolating weight θ = exp(−d²/h²)…, and points farther
    /// than 2.63·h (where θ < 10⁻³) are neglected; for the cubic, h is the support radius.
    /// Default: from the data, a radius of 3.6 × the mean spacing (the mean distance to the
    /// 6 nearest neighbours), about 40 neighbours; printed unless --quiet.
    #[arg(
        long,
        allow_negative_numbers = true,
        value_name = "H",
        conflicts_with = "radius"
    )]
    pub h: Option<f64>,
    /// The weight's radius, beyond which points are neglected (or give --h).
    ///
    /// It sets h through the weight: h = radius / √ln(1/τ) = radius / 2.628 for the Gaussian
    /// and the interpolating weight (τ = 10⁻³), h = radius for the cubic. Default: 3.6 × the
    /// mean spacing of the input (see --h).
    #[arg(long, allow_negative_numbers = true, value_name = "R")]
    pub radius: Option<f64>,
}

/// The options of an MLS surface (section 2.2): its weight and scale, the degree of the
/// local polynomial and the reference domain. Every command that builds an MLS surface
/// flattens this; a command whose default domain is not `thesis` says so with
/// `#[command(mut_arg("domain", |a| a.default_value("pca")))]`, which `--help` shows.
#[derive(clap::Args, Debug, Clone, Copy, PartialEq)]
#[command(next_help_heading = "MLS surface")]
pub struct SurfaceArgs {
    #[command(flatten)]
    pub scale: ScaleArgs,
    /// The weight function θ.
    #[arg(long, value_enum, default_value_t = WeightKind::Gaussian)]
    pub weight: WeightKind,
    /// ε of the interpolating weight (Eq. 2.9), for --weight interpolating only.
    ///
    /// Smaller interpolates more closely. Default: 0.5. In `pss project` and `pss
    /// curvature` it is divided by each point's confidence where the input has positive
    /// confidences.
    #[arg(long, allow_negative_numbers = true, value_name = "E")]
    pub epsilon: Option<f64>,
    /// Total degree of the local polynomial (Eq. 2.3), 0 to 4.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(0..=4))]
    pub degree: u8,
    /// How the local reference plane H is found.
    ///
    /// `--frame`, and `full` for `thesis`, are old spellings, kept until 0.2.
    #[arg(long, alias = "frame", value_enum, default_value_t = Domain::Thesis)]
    pub domain: Domain,
}

impl Default for SurfaceArgs {
    /// The defaults of the command line (of the commands whose default domain is `thesis`).
    fn default() -> Self {
        SurfaceArgs {
            scale: ScaleArgs::default(),
            weight: WeightKind::Gaussian,
            epsilon: None,
            degree: 2,
            domain: Domain::Thesis,
        }
    }
}

/// The weight's scale as chosen: the weight, its h and the radius beyond which it
/// neglects points (its support, for the cubic), which are tied by the weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scale {
    /// The weight function.
    pub weight: WeightKind,
    /// Its h.
    pub h: f64,
    /// The radius of the weight of that h ([`Weight::radius`]).
    pub radius: f64,
}

/// √ln(1/τ): the neglect radius of the Gaussian-tailed weights in units of h (≈ 2.63).
fn neglect_factor() -> f64 {
    (1.0 / DEFAULT_NEGLECT_THRESHOLD).ln().sqrt()
}

/// The radius at which `weight` neglects points, in units of its h.
fn radius_per_h(weight: WeightKind) -> f64 {
    match weight {
        WeightKind::Cubic => 1.0,
        WeightKind::Gaussian | WeightKind::Interpolating => neglect_factor(),
    }
}

/// A value of `--name`, checked: positive and finite.
fn positive(name: &str, value: f64) -> Result<f64, String> {
    if !(value > 0.0 && value.is_finite()) {
        return Err(format!("--{name} must be positive and finite, not {value}"));
    }
    Ok(value)
}

impl Scale {
    /// The scale of `weight` (its ε `epsilon`, for the interpolating one) at `h`.
    fn at(weight: WeightKind, epsilon: f64, h: f64) -> Result<Self, String> {
        let e = |e: MlsError| e.to_string();
        let radius = match weight {
            WeightKind::Gaussian => Gaussian::new(h).map_err(e)?.radius(),
            WeightKind::Cubic => CompactCubic::new(h).map_err(e)?.radius(),
            WeightKind::Interpolating => Interpolating::new(h, Epsilon::Constant(epsilon))
                .map_err(e)?
                .radius(),
        };
        Ok(Scale { weight, h, radius })
    }
}

/// The one computation of the weight's scale: from `--h`, from `--radius` (h = radius /
/// √ln(1/τ) for the Gaussian-tailed weights, the radius itself for the cubic: the relation
/// of [`Gaussian::from_radius`]), or, given neither, from the data: a radius of
/// [`DEFAULT_RADIUS_FACTOR`] × the mean `spacing` of `count` points
/// ([`pss_mls::default_radius`]), said on stderr unless `quiet`, after `label` where one
/// command builds several surfaces. `spacing` is asked for only then.
pub fn choose_scale(
    given: &ScaleArgs,
    weight: WeightKind,
    epsilon: f64,
    spacing: impl FnOnce() -> Result<Option<f64>, String>,
    count: usize,
    label: Option<&str>,
    quiet: bool,
) -> Result<Scale, String> {
    if let Some(h) = given.h {
        return Scale::at(weight, epsilon, positive("h", h)?);
    }
    if let Some(radius) = given.radius {
        let h = positive("radius", radius)? / radius_per_h(weight);
        return Scale::at(weight, epsilon, h);
    }
    let spacing = spacing()?.filter(|s| *s > 0.0).ok_or_else(|| {
        format!(
            "cannot choose h from {count} points: the mean spacing needs at least two distinct points (give --h or --radius)"
        )
    })?;
    let radius = DEFAULT_RADIUS_FACTOR * spacing;
    let scale = Scale::at(weight, epsilon, radius / radius_per_h(weight))?;
    if !quiet {
        let label = label.map(|l| format!("{l}: ")).unwrap_or_default();
        let relation = match weight {
            WeightKind::Cubic => "h = radius".to_string(),
            _ => format!("h = radius / {:.3}", neglect_factor()),
        };
        eprintln!(
            "{label}h = {:.6}, radius = {radius:.6} (default: {DEFAULT_RADIUS_FACTOR} × mean spacing {spacing:.6}; {} weight: {relation})",
            scale.h,
            weight.name()
        );
    }
    Ok(scale)
}

impl ScaleArgs {
    /// The h or radius given, checked, as the scale of `weight`; `None` where neither is.
    pub fn given(&self, weight: WeightKind, epsilon: f64) -> Result<Option<Scale>, String> {
        if self.h.is_none() && self.radius.is_none() {
            return Ok(None);
        }
        choose_scale(self, weight, epsilon, || Ok(None), 0, None, true).map(Some)
    }
}

impl SurfaceArgs {
    /// ε of the interpolating weight: `--epsilon`, or [`DEFAULT_EPSILON`].
    pub fn epsilon(&self) -> f64 {
        self.epsilon.unwrap_or(DEFAULT_EPSILON)
    }

    /// The degree, as pss-mls takes it.
    pub fn degree(&self) -> Result<Degree, String> {
        Degree::new(self.degree.into()).map_err(|e| e.to_string())
    }

    /// Refuses options that do not apply: `--epsilon` without the interpolating weight.
    pub fn check(&self) -> Result<(), String> {
        if let Some(e) = self.epsilon
            && self.weight != WeightKind::Interpolating
        {
            return Err(format!(
                "--epsilon {e}: ε belongs to the interpolating weight; give --weight interpolating, or leave --epsilon out (the weight is {})",
                self.weight.name()
            ));
        }
        Ok(())
    }

    /// Refuses what the renderer's tree (pss-render's [`pss_render::SurfaceTree`], drawn by
    /// `pss render` and `pss view`) cannot build: another weight than the Gaussian, the
    /// PCA plane.
    pub fn check_renderer(&self) -> Result<(), String> {
        self.check()?;
        if self.weight != WeightKind::Gaussian {
            return Err(format!(
                "--weight {}: the renderer builds its surface with the Gaussian weight only",
                self.weight.name()
            ));
        }
        if self.domain == Domain::Pca {
            return Err(
                "--domain pca: the renderer finds its planes with the thesis's solver or the fixed plane only (--domain thesis or fixed)"
                    .into(),
            );
        }
        Ok(())
    }

    /// The h or radius given, checked; `None` where neither is.
    pub fn given_scale(&self) -> Result<Option<Scale>, String> {
        self.check()?;
        self.scale.given(self.weight, self.epsilon())
    }

    /// [`choose_scale`] with these options, the default from `spacing` of `count` points.
    pub fn scale_with(
        &self,
        spacing: impl FnOnce() -> Result<Option<f64>, String>,
        count: usize,
        label: Option<&str>,
        quiet: bool,
    ) -> Result<Scale, String> {
        self.check()?;
        choose_scale(
            &self.scale,
            self.weight,
            self.epsilon(),
            spacing,
            count,
            label,
            quiet,
        )
    }

    /// [`choose_scale`] for the surface of `points`, whose index is `index`.
    pub fn scale<I: SpatialIndex<f64> + ?Sized>(
        &self,
        points: &[Point3<f64>],
        index: &I,
        label: Option<&str>,
        quiet: bool,
    ) -> Result<Scale, String> {
        self.scale_with(
            || Ok(mean_spacing_with(points, index, SPACING_NEIGHBOURS)),
            points.len(),
            label,
            quiet,
        )
    }

    /// [`Self::scale`], building a kd-tree over `points` only where the default needs one.
    pub fn scale_of(
        &self,
        points: &[Point3<f64>],
        label: Option<&str>,
        quiet: bool,
    ) -> Result<Scale, String> {
        self.scale_with(
            || {
                let index = KdTreeIndex::new(points);
                Ok(mean_spacing_with(points, &index, SPACING_NEIGHBOURS))
            },
            points.len(),
            label,
            quiet,
        )
    }

    /// The radius around a query beyond which no point changes its projection under this
    /// weight and domain at scale `h` ([`pss_mls::surface::support_radius`]).
    pub fn support_radius(&self, h: f64) -> Result<f64, String> {
        fn of<W: Weight<f64>>(weight: W, domain: Domain) -> f64 {
            use pss_mls::surface::support_radius as radius;
            match domain {
                Domain::Thesis => radius(&weight, &ThesisSolver::default()),
                Domain::Fixed => radius(&weight, &FixedPlane),
                Domain::Pca => radius(&weight, &PcaPlane),
            }
        }
        let e = |e: MlsError| e.to_string();
        Ok(match self.weight {
            WeightKind::Gaussian => of(Gaussian::new(h).map_err(e)?, self.domain),
            WeightKind::Cubic => of(CompactCubic::new(h).map_err(e)?, self.domain),
            WeightKind::Interpolating => of(
                Interpolating::new(h, Epsilon::Constant(self.epsilon())).map_err(e)?,
                self.domain,
            ),
        })
    }
}

/// Runs `$body` with `$d` bound to the value of the domain `$choice` ([`Domain`]).
macro_rules! with_domain {
    ($choice:expr, |$d:ident| $body:expr) => {
        pss_mls::with_builtin_domain!(pss_mls::BuiltinDomain::from($choice), |$d| $body)
    };
}
pub(crate) use with_domain;

/// Runs `$body` with `$w` bound to a function from h to the weight of the [`SurfaceArgs`]
/// `$args` at that h (`Result<W, String>`; the interpolating weight with its ε constant),
/// and `$d` to the value of its domain: the body is compiled for each weight and domain.
macro_rules! with_weight_and_domain {
    ($args:expr, |$w:ident, $d:ident| $body:expr) => {{
        let args: &$crate::cli::surface_args::SurfaceArgs = &$args;
        let epsilon = args.epsilon();
        match args.weight {
            $crate::cli::surface_args::WeightKind::Gaussian => {
                let $w = |h: f64| pss_mls::Gaussian::new(h).map_err(|e| e.to_string());
                $crate::cli::surface_args::with_domain!(args.domain, |$d| $body)
            }
            $crate::cli::surface_args::WeightKind::Cubic => {
                let $w = |h: f64| pss_mls::CompactCubic::new(h).map_err(|e| e.to_string());
                $crate::cli::surface_args::with_domain!(args.domain, |$d| $body)
            }
            $crate::cli::surface_args::WeightKind::Interpolating => {
                let $w = move |h: f64| {
                    pss_mls::Interpolating::new(h, pss_mls::Epsilon::Constant(epsilon))
                        .map_err(|e| e.to_string())
                };
                $crate::cli::surface_args::with_domain!(args.domain, |$d| $body)
            }
        }
    }};
}
pub(crate) use with_weight_and_domain;

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{Args, FromArgMatches};

    fn parse(args: &[&str]) -> Result<SurfaceArgs, clap::Error> {
        let command = SurfaceArgs::augment_args(clap::Command::new("pss"));
        let matches =
            command.try_get_matches_from(std::iter::once("pss").chain(args.iter().copied()))?;
        SurfaceArgs::from_arg_matches(&matches)
    }

    #[test]
    fn the_default_is_the_command_lines() {
        assert_eq!(parse(&[]).unwrap(), SurfaceArgs::default());
    }

    #[test]
    fn old_spellings_parse_as_the_new() {
        assert_eq!(
            parse(&["--frame", "full"]).unwrap(),
            parse(&["--domain", "thesis"]).unwrap()
        );
        assert_eq!(parse(&["--frame", "pca"]).unwrap().domain, Domain::Pca);
    }

    #[test]
    fn h_and_radius_exclude_each_other() {
        let e = parse(&["--h", "1", "--radius", "2"]).unwrap_err();
        assert_eq!(e.kind(), clap::error::ErrorKind::ArgumentConflict);
    }

    #[test]
    fn radius_and_h_reach_the_same_weight() {
        for weight in [
            WeightKind::Gaussian,
            WeightKind::Cubic,
            WeightKind::Interpolating,
        ] {
            let by_radius = ScaleArgs {
                h: None,
                radius: Some(0.07),
            };
            let s = by_radius.given(weight, 0.5).unwrap().unwrap();
            let by_h = ScaleArgs {
                h: Some(s.h),
                radius: None,
            };
            assert_eq!(by_h.given(weight, 0.5).unwrap(), Some(s));
            assert!((s.radius - 0.07).abs() < 1e-15, "{weight:?}: {}", s.radius);
        }
        // The Gaussian's relation is pss-mls's.
        let g = Gaussian::<f64>::from_radius(0.07).unwrap();
        let s = ScaleArgs {
            h: None,
            radius: Some(0.07),
        }
        .given(WeightKind::Gaussian, 0.5)
        .unwrap()
        .unwrap();
        assert_eq!((s.h, s.radius), (g.h(), g.radius()));
    }

    #[test]
    fn the_default_is_pss_mls_default_radius() {
        let points: Vec<Point3<f64>> = (0..100)
            .map(|i| Point3::new((i % 10) as f64 * 0.1, (i / 10) as f64 * 0.13, 0.0))
            .collect();
        let index = KdTreeIndex::new(&points);
        let s = SurfaceArgs::default()
            .scale(&points, &index, None, true)
            .unwrap();
        let g = Gaussian::from_radius(pss_mls::default_radius(&points, &index).unwrap()).unwrap();
        assert_eq!((s.h, s.radius), (g.h(), g.radius()));
        assert_eq!(
            s,
            SurfaceArgs::default()
                .scale_of(&points, None, true)
                .unwrap()
        );
    }

    #[test]
    fn epsilon_needs_the_interpolating_weight() {
        let args = parse(&["--epsilon", "0.1"]).unwrap();
        assert!(args.check().unwrap_err().contains("--weight interpolating"));
        parse(&["--epsilon", "0.1", "--weight", "interpolating"])
            .unwrap()
            .check()
            .unwrap();
    }
}
