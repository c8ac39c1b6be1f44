//! Argument parsing and dispatch for the `pss` binary.

mod compare;
mod convert;
mod curvature;
mod demo;
mod demo_page;
mod demo_pictures;
mod denoise;
mod distance;
mod downsample;
mod info;
mod mls_params;
mod noise;
mod normals;
mod output;
mod ppss;
mod progress;
mod project;
mod render;
mod surface_args;
mod tiled;
mod upsample;
#[cfg(feature = "gpu")]
mod view;

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};

/// Geometry processing on point set surfaces.
#[derive(Parser, Debug)]
#[command(name = "pss", version, about, long_about = None)]
pub struct Args {
    /// Print nothing but results and errors: no progress bars, no defaults. Counts of failed
    /// projections and warnings about the input are still printed.
    #[arg(long, short, global = true)]
    pub quiet: bool,
    /// Write into a format that cannot hold all of the result (faces into XYZ or PCD,
    /// curvature or confidence into OFF or OBJ), dropping what it cannot hold; without it
    /// such a write is refused with the list of what would be lost.
    #[arg(long, global = true)]
    pub allow_loss: bool,
    /// The least share (0 to 1) of the points that must project onto the MLS surface (or get
    /// a normal of their own) for a command to succeed; below it the command fails and
    /// writes nothing. The count of failures is printed whenever there are any.
    #[arg(long, global = true, value_name = "SHARE", allow_negative_numbers = true, default_value_t = mls_params::DEFAULT_MIN_PROJECTED)]
    pub min_projected: f64,
    /// Refuse inputs that are read with a warning otherwise: data after what the header
    /// declares (a PLY that declares fewer vertices than it holds, bytes after a binary
    /// PLY, lines after an OFF's faces), points dropped for NaN or infinite values.
    #[arg(long, global = true)]
    pub strict: bool,
    #[command(subcommand)]
    pub command: Command,
}

/// The commands of `pss`.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Describe a point cloud or mesh: format, counts, attributes, extent, spacing, topology.
    Info {
        /// The file to describe (PLY, OFF, OBJ, XYZ, PCD, LAS/LAZ, or a Stanford .conf scan set).
        input: PathBuf,
        /// Print JSON instead of text, with counts as plain integers.
        #[arg(long)]
        json: bool,
    },
    /// Convert between formats, chosen by the output's extension.
    Convert {
        /// The file to read.
        input: PathBuf,
        /// The file to write.
        #[arg(short, long)]
        output: PathBuf,
        /// Encoding for PLY and PCD outputs.
        #[arg(long, value_enum, default_value_t = Encoding::Binary)]
        encoding: Encoding,
        #[command(flatten)]
        memory: tiled::MemoryArgs,
    },
    /// Bilateral mesh denoising (thesis chapter 4).
    Denoise(denoise::DenoiseArgs),
    /// Add seeded Gaussian noise to a mesh (its normals and mean edge length set the noise;
    /// a point set without faces is refused).
    Noise(noise::NoiseArgs),
    /// Compare a denoised mesh with its ground truth: normal error, distance, volume.
    Compare(compare::CompareArgs),
    /// Project every point onto the MLS surface (smoothing) and write normals, optionally
    /// curvature; or onto the surface of another point set (--onto).
    Project(project::ProjectArgs),
    /// Estimate normals by weighted PCA and orient them consistently (Hoppe's MST).
    Normals(normals::NormalsArgs),
    /// Write the MLS surface's curvature at each point (mean, Gaussian, k1, k2), or colours.
    Curvature(curvature::CurvatureArgs),
    /// Down-sample by least contribution to the MLS surface (thesis 2.4.1).
    Downsample(downsample::DownsampleArgs),
    /// Up-sample at the largest empty circles of local Voronoi diagrams (thesis 2.4.2).
    Upsample(upsample::UpsampleArgs),
    /// The sampled distance between two MLS surfaces: mean, RMS, max of the diagonal.
    Distance(distance::DistanceArgs),
    /// Progressive point set surfaces (thesis chapter 3): encode to and decode from .ppss.
    #[command(subcommand)]
    Ppss(ppss::PpssCommand),
    /// Draw points or a mesh with the thesis's renderer (2.5): patches, splats, points, mesh.
    Render(render::RenderArgs),
    /// Show a point set surface in a window (built with `--features gpu`): orbit, zoom,
    /// modes, level of detail while the camera moves.
    #[cfg(feature = "gpu")]
    View(view::ViewArgs),
    /// Run the project's main job on the bundled data and report on each stage.
    Demo {
        /// Where to write the demo's outputs.
        #[arg(short, long, default_value = "pss-demo")]
        output: PathBuf,
        /// The folder of bundled models (default: ./data, else the source tree's data/).
        #[arg(long)]
        data: Option<PathBuf>,
    },
}

/// Output encodings of `pss convert`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Encoding {
    /// Text.
    Ascii,
    /// Binary, little-endian (PLY) or plain binary (PCD).
    Binary,
    /// Binary, big-endian (PLY only).
    BinaryBigEndian,
    /// LZF-compressed binary (PCD only).
    Compressed,
}

/// Checks every file a command will write, before it reads or computes anything
/// ([`output::check_target`]): a wrong `-o` is said at once, not after the work.
fn check_outputs(command: &Command) -> Result<(), String> {
    let models: Vec<&std::path::Path> = match command {
        Command::Convert { output, .. } => vec![output],
        Command::Denoise(a) => vec![&a.output],
        Command::Noise(a) => vec![&a.output],
        Command::Project(a) => vec![&a.output],
        Command::Normals(a) => vec![&a.output],
        Command::Curvature(a) => vec![&a.output],
        Command::Downsample(a) => vec![&a.output],
        Command::Upsample(a) => vec![&a.output],
        Command::Ppss(ppss::PpssCommand::Encode(a)) => {
            output::check_folder(&a.output)?;
            a.decoded.iter().map(|p| p.as_path()).collect()
        }
        Command::Ppss(ppss::PpssCommand::Decode(a)) => vec![&a.output],
        Command::Info { .. }
        | Command::Compare(_)
        | Command::Distance(_)
        | Command::Render(_)
        | Command::Demo { .. } => vec![],
        #[cfg(feature = "gpu")]
        Command::View(_) => vec![],
    };
    models.into_iter().try_for_each(output::check_target)
}

/// Runs one parsed command line.
pub fn run(args: Args) -> Result<(), String> {
    let quiet = args.quiet;
    output::set_allow_loss(args.allow_loss);
    progress::set_strict(args.strict);
    mls_params::set_min_projected(args.min_projected)?;
    check_outputs(&args.command)?;
    match args.command {
        Command::Info { input, json } => info::run(&input, json, quiet),
        Command::Convert {
            input,
            output,
            encoding,
            memory,
        } => convert::run(&input, &output, encoding, &memory, quiet),
        Command::Denoise(a) => denoise::run(&a, quiet),
        Command::Noise(a) => noise::run(&a, quiet),
        Command::Compare(a) => compare::run(&a, quiet),
        Command::Project(a) => project::run(&a, quiet),
        Command::Normals(a) => normals::run(&a, quiet),
        Command::Curvature(a) => curvature::run(&a, quiet),
        Command::Downsample(a) => downsample::run(&a, quiet),
        Command::Upsample(a) => upsample::run(&a, quiet),
        Command::Distance(a) => distance::run(&a, quiet),
        Command::Ppss(c) => ppss::run(&c, quiet),
        Command::Render(a) => render::run(&a, quiet),
        #[cfg(feature = "gpu")]
        Command::View(a) => view::run(&a, quiet),
        Command::Demo { output, data } => demo::run(&output, data.as_deref(), quiet),
    }
}
