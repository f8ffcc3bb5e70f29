//! Prints size and generation time of the default scenes: `cargo run -p svdist-scenes --example scene_stats [seed]`.

use std::time::Instant;

use svdist_scenes::{SceneConfig, SceneKind, SemanticClass, generate};

fn main() {
    let seed: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(0);
    for kind in [SceneKind::ParkingLot, SceneKind::Street] {
        let config = SceneConfig::default_for(kind);
        let t0 = Instant::now();
        let scene = match generate(&config, seed) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(1);
            }
        };
        let dt = t0.elapsed();
        let mut per_class = [0usize; 10];
        for i in &scene.instances {
            per_class[i.class.id() as usize] += 1;
        }
        let moving = scene.instances.iter().filter(|i| !i.motion.is_static()).count();
        println!(
            "{kind:?} seed {seed}: {} instances ({} moving), {} triangles, {} textures = {:.1} MiB, generated in {:.2} s",
            scene.instances.len(),
            moving,
            scene.triangle_count(),
            scene.textures.len(),
            scene.texture_bytes() as f64 / (1 << 20) as f64,
            dt.as_secs_f64()
        );
        for c in SemanticClass::ALL {
            print!("{}={} ", c.name(), per_class[c.id() as usize]);
        }
        println!();
        println!(
            "ego duration {:.2} s, hash {:016x}",
            scene.ego.trajectory.duration(),
            scene.content_hash()
        );
    }
}
