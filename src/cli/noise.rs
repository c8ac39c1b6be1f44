//! `pss noise IN -o OUT --sigma F`: the benchmarks' noise protocol — seeded Gaussian noise
//! along the vertex normals (or in random directions), σ = F × the mean edge length.

use std::path::PathBuf;

use pss_denoise::{NoiseDirection, NoiseParams, add_noise};
use pss_io::WriteOptions;

use super::denoise::{mesh_of, model_of};
use super::output;
use super::progress;

/// Directions of `pss noise`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Direction {
    /// Along the area-weighted vertex normals.
    Normal,
    /// Uniformly random directions.
    Random,
}

/// Arguments of `pss noise`.
#[derive(clap::Args, Debug)]
pub struct NoiseArgs {
    /// The clean mesh to read.
    pub input: PathBuf,
    /// Where to write the noisy mesh.
    #[arg(short, long)]
    pub output: PathBuf,
    /// σ as a fraction of the mean edge length (the protocol uses 0.1 to 0.7).
    #[arg(long, allow_negative_numbers = true)]
    pub sigma: f64,
    /// The seed of the generator: the same seed gives the same noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Along the normals or in random directions.
    #[arg(long, value_enum, default_value_t = Direction::Normal)]
    pub direction: Direction,
}

/// `pss noise`.
pub fn run(args: &NoiseArgs, quiet: bool) -> Result<(), String> {
    let loaded = progress::read::<f64>(&args.input, quiet).map_err(|e| e.to_string())?;
    if loaded.model.faces.is_empty() {
        return Err(format!(
            "{}: the noise protocol needs faces (normals and the mean edge length)",
            args.input.display()
        ));
    }
    let mut mesh = mesh_of(&loaded.model, quiet)?;
    let edge = mesh.mean_edge_length();
    let params = NoiseParams {
        sigma: args.sigma,
        seed: args.seed,
        direction: match args.direction {
            Direction::Normal => NoiseDirection::Normal,
            Direction::Random => NoiseDirection::Random,
        },
    };
    if !quiet {
        eprintln!(
            "noise: sigma = {} x mean edge {edge:.6} = {:.6}, {:?} directions, seed {}",
            args.sigma,
            args.sigma * edge,
            args.direction,
            args.seed
        );
    }
    let positions = add_noise(mesh.positions(), &mesh.vertex_normals(), edge, &params)
        .map_err(|e| e.to_string())?;
    mesh.set_positions(positions).map_err(|e| e.to_string())?;
    output::save(&args.output, &model_of(&mesh)?, &WriteOptions::default())
        .map_err(|e| e.to_string())
}
