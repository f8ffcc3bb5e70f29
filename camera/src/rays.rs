//! Per-pixel unit-ray tables: the renderer's exact rays and the trainer's back-projection.

use glam::DVec2;
use rayon::prelude::*;

use crate::camera::Camera;

/// One unit ray per pixel centre, row-major, in the camera frame: `[x, y, z, valid]`, where
/// `valid` is 1 inside the lens's field of view and 0 (with a zero ray) outside it. Four floats
/// so that the table uploads to a GPU storage buffer as it is.
#[derive(Clone, Debug, PartialEq)]
pub struct RayTable {
    pub width: u32,
    pub height: u32,
    pub rays: Vec<[f32; 4]>,
}

impl RayTable {
    pub fn new(camera: &Camera) -> RayTable {
        let (w, h) = camera.size();
        let rays = (0..w * h)
            .into_par_iter()
            .map(|i| {
                let px = DVec2::new((i % w) as f64, (i / w) as f64);
                match camera.unproject(px) {
                    Some(r) => [r.x as f32, r.y as f32, r.z as f32, 1.0],
                    None => [0.0; 4],
                }
            })
            .collect();
        RayTable {
            width: w,
            height: h,
            rays,
        }
    }

    pub fn get(&self, u: u32, v: u32) -> Option<[f32; 3]> {
        let r = self.rays[(v * self.width + u) as usize];
        (r[3] > 0.0).then_some([r[0], r[1], r[2]])
    }

    pub fn valid_count(&self) -> usize {
        self.rays.iter().filter(|r| r[3] > 0.0).count()
    }
}
