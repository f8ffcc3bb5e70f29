use std::time::Duration;

/// What one camera saw, row-major, one entry per pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// sRGB, 3 bytes per pixel. Black outside the lens's field of view, sky colour where nothing is hit.
    pub rgb: Vec<u8>,
    /// Euclidean distance from the optical centre, metres; 0 where not valid.
    pub distance: Vec<f32>,
    /// WoodScape class id; 0 (void) where not valid.
    pub class: Vec<u8>,
    /// Instance id; 0 where not valid.
    pub instance: Vec<u16>,
    /// Inside the lens's field of view and a surface was hit.
    pub valid: Vec<bool>,
    pub timings: Timings,
}

/// Wall time of each stage of one camera's frame (the GPU waited on after each).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timings {
    /// Uploading this view's instance table and rasterising the cube's visibility buffer.
    pub raster: Duration,
    /// The exact per-pixel resolve.
    pub resolve: Duration,
    /// Copying the outputs back and unpacking them.
    pub readback: Duration,
}

impl Timings {
    pub fn total(&self) -> Duration {
        self.raster + self.resolve + self.readback
    }
}

impl Frame {
    pub fn index(&self, u: u32, v: u32) -> usize {
        (v * self.width + u) as usize
    }

    pub fn valid_count(&self) -> usize {
        self.valid.iter().filter(|&&v| v).count()
    }
}
