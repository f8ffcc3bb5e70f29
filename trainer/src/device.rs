//! The device a network runs on, as the command-line tools name it.

use burn::prelude::Device;

/// The device the network runs on: the CPU backend (flex) unless built with a GPU feature and asked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DeviceKind {
    Cpu,
    #[cfg(feature = "wgpu")]
    Wgpu,
    #[cfg(feature = "cuda")]
    Cuda,
}

impl DeviceKind {
    pub fn device(self) -> Device {
        match self {
            DeviceKind::Cpu => Device::flex(),
            #[cfg(feature = "wgpu")]
            DeviceKind::Wgpu => Device::wgpu(Default::default()),
            #[cfg(feature = "cuda")]
            DeviceKind::Cuda => Device::cuda(0),
        }
    }
}
