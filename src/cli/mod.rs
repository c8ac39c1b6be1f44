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
mod upsample;
#[cfg(feature = "gpu")]
mod view;

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};

/// Geometry processing on point set surfaces.
#[derive(Parser, Debug)]
#[command(name = "pss", version, about, long_about = None)]
pub struct Args {
    /// Print nothing but results and errors: no progress bars, no defaults.
    #[arg(long, short, global = true)]
    pub quiet: bool,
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
    },
    /// Bilateral mesh denoising (thesis chapter 4).
    Denoise(denoise::DenoiseArgs),
    /// Add seeded Gaussian noise to a mesh or cloud.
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

/// Runs one parsed command line.
pub fn run(args: Args) -> Result<(), String> {
    let quiet = args.quiet;
    match args.command {
        Command::Info { input, json } => info::run(&input, json, quiet),
        Command::Convert {
            input,
            output,
            encoding,
        } => convert::run(&input, &output, encoding, quiet),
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
