use thiserror::Error;

#[derive(Debug, Error)]
pub enum RenderError {
    #[error(
        "no graphics adapter found ({0}). svdist renders with Vulkan, Metal or DirectX 12: install a GPU \
         driver, or on a machine without a GPU install Mesa's software Vulkan device \
         (`apt-get install mesa-vulkan-drivers`)"
    )]
    NoAdapter(String),
    #[error("the graphics adapter refused to create a device: {0}")]
    Device(String),
    #[error("the scene is not valid for rendering: {0}")]
    Scene(String),
    #[error("camera {name}: {problem}")]
    Camera { name: String, problem: String },
    #[error("invalid render settings: {0}")]
    Settings(String),
    #[error("the GPU failed: {0}")]
    Gpu(String),
}
