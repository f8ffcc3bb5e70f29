/// How a frame is rendered. Ground truth never depends on these: distance, class and instance
/// always come from the exact pixel-centre ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Cube-face texels per lens pixel, along the lens's finest angular pitch. Higher finds thin
    /// geometry more reliably; lower is faster.
    pub oversampling: f64,
    /// Largest cube face, texels per side.
    pub max_face_size: u32,
    /// Jittered rays per pixel for colour (1..=16); 1 shades the pixel-centre ray only.
    pub color_samples: u32,
    /// Nothing nearer than this (metres) is seen.
    pub near: f64,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            oversampling: 1.25,
            max_face_size: 4096,
            color_samples: 4,
            near: 0.01,
        }
    }
}
