//! `svdist predict`: distance for one image and its calibration, as an EXR and a colour-mapped PNG.

use std::path::PathBuf;

use anyhow::{Context, Result};
use svdist_trainer::DeviceKind;

#[derive(clap::Args)]
pub struct PredictArgs {
    #[arg(long)]
    pub run: PathBuf,
    /// An RGB PNG.
    #[arg(long)]
    pub image: PathBuf,
    /// Its WoodScape calibration JSON (same size as the image).
    #[arg(long)]
    pub calib: PathBuf,
    /// Output prefix: writes PREFIX.exr (metres) and PREFIX.png (colour-mapped, 0–40 m).
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: DeviceKind,
}

pub fn run(args: &PredictArgs) -> Result<()> {
    let p = svdist_trainer::inference::predict(&args.run, &args.image, &args.calib, &args.device.device())?;
    let valid = vec![true; p.distance.len()];
    let exr = args.out.with_extension("exr");
    let png = args.out.with_extension("png");
    let bytes = svdist_datasets::codec::encode_distance_exr(p.width, p.height, &p.distance, &valid);
    svdist_camera::write_atomic(&exr, &bytes).with_context(|| format!("writing {}", exr.display()))?;
    let rgb: Vec<u8> = p
        .distance
        .iter()
        .flat_map(|&d| svdist_datasets::preview::distance_colour(d, 40.0))
        .collect();
    let bytes = svdist_datasets::codec::encode_rgb_png(p.width, p.height, &rgb);
    svdist_camera::write_atomic(&png, &bytes).with_context(|| format!("writing {}", png.display()))?;
    println!("{} and {} ({}×{})", exr.display(), png.display(), p.width, p.height);
    Ok(())
}
