//! Exact fisheye rendering with wgpu.
//!
//! A rasteriser cannot draw a fisheye image directly (straight edges become curves), so each view
//! is drawn in two steps: a *visibility buffer* (instance + triangle, depth-tested) on the faces of
//! a cube around the camera centre, then a compute pass that walks the fisheye image, takes each
//! pixel's exact ray from the lens's ray table, and intersects it exactly with the triangles the
//! cube shows around that direction. Distance, class and instance come from that exact hit, so
//! there are no seams and no interpolated depth. Nothing here knows about files.

mod cube;
mod error;
mod frame;
mod gpu;
mod mip;
mod renderer;
mod scene_gpu;
mod self_check;
mod settings;

pub use cube::{BACK_FACE_THETA, face_count, face_size};
pub use error::RenderError;
pub use frame::{Frame, Timings};
pub use gpu::Gpu;
pub use renderer::{Renderer, View};
pub use scene_gpu::GpuScene;
pub use settings::RenderSettings;
/// Which graphics APIs a renderer may use (`Renderer::on`).
pub use wgpu::Backends;
