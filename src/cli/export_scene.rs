//! `svdist export-scene`: a generated scene at one instant as a .glb, to look at in Blender or
//! any glTF viewer (each instance's node and its mesh carry its semantic class and instance id in
//! `extras`; trimesh keeps only the mesh's).

use std::path::PathBuf;

use anyhow::{Context, Result};
use svdist_scenes::export::MAX_EXPORT_TIME;
use svdist_scenes::{SceneConfig, SceneKind, SemanticClass, export_glb, generate};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Kind {
    ParkingLot,
    Street,
}

#[derive(clap::Args)]
pub struct ExportSceneArgs {
    /// Scene config (TOML). Without it, the embedded default for --kind.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Which embedded default to use when no --config is given.
    #[arg(long, value_enum, default_value = "parking-lot")]
    pub kind: Kind,
    /// Seed of the procedural generator.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Time in seconds at which instances are posed (|t| ≤ 1e6 s).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub time: f64,
    /// Output .glb file (written to a temporary file, then renamed).
    #[arg(long, value_name = "scene.glb")]
    pub out: PathBuf,
}

pub fn run(args: &ExportSceneArgs) -> Result<()> {
    if !args.time.is_finite() || args.time.abs() > MAX_EXPORT_TIME {
        anyhow::bail!(
            "--time: {} is not a finite number of seconds within ±{MAX_EXPORT_TIME} s",
            args.time
        );
    }
    let config = match &args.config {
        Some(path) => SceneConfig::from_file(path)?,
        None => SceneConfig::default_for(match args.kind {
            Kind::ParkingLot => SceneKind::ParkingLot,
            Kind::Street => SceneKind::Street,
        }),
    };
    let scene = generate(&config, args.seed)?;
    export_glb(&scene, args.time, &args.out)
        .with_context(|| format!("exporting the scene to {}", args.out.display()))?;
    let mut counts = [0usize; 10];
    for i in &scene.instances {
        counts[i.class.id() as usize] += 1;
    }
    let classes: Vec<String> = SemanticClass::ALL
        .iter()
        .filter(|c| counts[c.id() as usize] > 0)
        .map(|c| format!("{} {}", counts[c.id() as usize], c.name()))
        .collect();
    println!(
        "{}: {:?} seed {} at t = {} s: {} instances ({}), {} triangles",
        args.out.display(),
        config.kind,
        args.seed,
        args.time,
        scene.instances.len(),
        classes.join(", "),
        scene.triangle_count()
    );
    Ok(())
}
