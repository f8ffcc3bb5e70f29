use thiserror::Error;

#[derive(Debug, Error)]
pub enum RenderError {
    #[error(
        "no graphics adapter found ({0}). svdist renders with Vulkan, Metal or DirectX 12: install a GPU \
         driver, or on a machine without a GPU install Mesa's software Vulkan device \
         (`apt-get install mesa-vulkan-drivers`)"
    )]
    NoAdapter(String),
    #[error(
        "no graphics adapter here renders correctly: each failed svdist's start-up self-check, which \
         renders a known scene and compares every pixel with its exact answer.\n{0}\nsvdist renders \
         with Vulkan, Metal or DirectX 12: install a GPU driver, or on a machine without a GPU install \
         Mesa's software Vulkan device (`apt-get install mesa-vulkan-drivers`). If WGPU_BACKEND is set, \
         unset it or set it to vulkan"
    )]
    NoWorkingAdapter(String),
    #[error("{what} needs {needed} {unit}, more than this adapter's {limit} ({adapter})")]
    TooLarge {
        what: String,
        needed: u64,
        /// What is counted: "bytes in one GPU buffer", "workgroups in one dispatch".
        unit: &'static str,
        limit: u64,
        adapter: String,
    },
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
