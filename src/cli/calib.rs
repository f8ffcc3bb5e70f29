//! `svdist calib`: what a calibration file says, for people debugging one.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use glam::{DVec2, DVec3};
use serde_json::json;
use svdist_camera::Calibration;

#[derive(clap::Args)]
pub struct CalibArgs {
    /// A WoodScape calibration JSON file (any supported model).
    pub file: PathBuf,
    /// Print the pixel of this camera-frame point (metres, x right, y down, z forward).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub project: Option<String>,
    /// Print the unit ray (camera frame) of this pixel (origin at the centre of the top-left pixel).
    #[arg(long, value_name = "U,V", allow_hyphen_values = true)]
    pub unproject: Option<String>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

fn numbers<const N: usize>(text: &str, flag: &str) -> Result<[f64; N]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != N {
        bail!("--{flag} takes {N} comma-separated numbers, got `{text}`");
    }
    let mut out = [0.0f64; N];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p.parse().with_context(|| format!("--{flag}: `{p}` is not a number"))?;
        if !o.is_finite() {
            bail!("--{flag}: `{p}` is not a finite number");
        }
    }
    Ok(out)
}

/// The camera's own centre (−0.0 included): no ray passes through it in any direction.
fn is_origin(p: [f64; 3]) -> bool {
    p.iter().all(|&x| x == 0.0)
}

pub fn run(args: &CalibArgs) -> Result<()> {
    let cal = Calibration::load(&args.file)?;
    let cam = &cal.camera;
    let (w, h) = cam.size();
    let pp = cam.principal_point();
    let fov = cam.field_of_view();
    let projected = match &args.project {
        Some(text) => {
            let p = numbers::<3>(text, "project")?;
            let v = DVec3::from(p);
            // Only the direction matters; scale points whose length overflows f64 (1e300, …).
            let scale = v.abs().max_element();
            let v = if v.length().is_finite() { v } else { v / scale };
            Some((p, cam.project(v)))
        }
        None => None,
    };
    let unprojected = match &args.unproject {
        Some(text) => {
            let px = numbers::<2>(text, "unproject")?;
            Some((px, cam.unproject(DVec2::from(px))))
        }
        None => None,
    };
    if args.json {
        let mut out = json!({
            "file": args.file.display().to_string(),
            "name": cal.name,
            "model": cam.model_name(),
            "width": w,
            "height": h,
            "principal_point": [pp.x, pp.y],
            "theta_max_deg": cam.theta_max().to_degrees(),
            "fov_deg": {
                "horizontal": fov.horizontal.to_degrees(),
                "vertical": fov.vertical.to_degrees(),
                "diagonal": fov.diagonal.to_degrees(),
            },
            "covers_image": cam.covers_image(),
        });
        if let Some((p, px)) = projected {
            out["project"] = json!({ "point": p, "pixel": px.map(|px| [px.x, px.y]), "in_image": px.is_some_and(|px| cam.in_image(px)) });
            if px.is_none() {
                out["project"]["why_no_pixel"] = json!(if is_origin(p) {
                    "the point is the optical centre: it has no direction"
                } else {
                    "beyond theta_max"
                });
            }
        }
        if let Some((px, ray)) = unprojected {
            out["unproject"] = json!({ "pixel": px, "ray": ray.map(|r| [r.x, r.y, r.z]) });
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!("{}  ({})", args.file.display(), cal.name);
    println!("  model            {}", cam.model_name());
    for (field, value) in cam.model().parameters() {
        println!("    {field:<14} {value}");
    }
    println!("  size             {w} × {h} px");
    println!("  principal point  ({:.3}, {:.3}) px", pp.x, pp.y);
    println!(
        "  θ_max            {:.3}°{}",
        cam.theta_max().to_degrees(),
        if cam.covers_image() {
            ""
        } else {
            "  (the lens ends inside the image)"
        }
    );
    println!(
        "  field of view    {:.2}° horizontal, {:.2}° vertical, {:.2}° diagonal",
        fov.horizontal.to_degrees(),
        fov.vertical.to_degrees(),
        fov.diagonal.to_degrees()
    );
    let pose = cal.extrinsic.pose();
    let axis = pose.transform_vector(DVec3::Z);
    println!(
        "  mounted at       ({:.4}, {:.4}, {:.4}) m, optical axis ({:.4}, {:.4}, {:.4}) in the vehicle frame",
        pose.translation.x, pose.translation.y, pose.translation.z, axis.x, axis.y, axis.z
    );
    if let Some((p, px)) = projected {
        match px {
            Some(px) => println!(
                "  project ({}, {}, {}) → pixel ({:.6}, {:.6}){}",
                p[0],
                p[1],
                p[2],
                px.x,
                px.y,
                if cam.in_image(px) { "" } else { "  (outside the image)" }
            ),
            None if is_origin(p) => println!(
                "  project ({}, {}, {}) → the optical centre itself: a point there has no direction, so no pixel",
                p[0], p[1], p[2]
            ),
            None => println!("  project ({}, {}, {}) → beyond θ_max: no pixel", p[0], p[1], p[2]),
        }
    }
    if let Some((px, ray)) = unprojected {
        match ray {
            Some(r) => println!(
                "  unproject ({}, {}) → ray ({:.9}, {:.9}, {:.9})",
                px[0], px[1], r.x, r.y, r.z
            ),
            None => println!("  unproject ({}, {}) → beyond θ_max: no ray", px[0], px[1]),
        }
    }
    Ok(())
}
