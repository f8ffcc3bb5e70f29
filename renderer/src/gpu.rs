//! The one owner of the wgpu device.

use std::sync::{Arc, Mutex};

use crate::error::RenderError;

pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// Errors wgpu raised outside any error scope. wgpu's default handler panics on them; here
    /// they become the next frame's error instead.
    uncaptured: Arc<Mutex<Vec<String>>>,
}

impl Gpu {
    /// Every adapter present (of `backends`, else as `WGPU_BACKEND` and friends allow), best first: the one wgpu
    /// itself would pick, then GPUs before software devices and Vulkan, Metal and DirectX 12
    /// before OpenGL. The renderer takes the first that passes its self-check.
    pub fn adapters(backends: Option<wgpu::Backends>) -> Result<Vec<wgpu::Adapter>, RenderError> {
        let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        if let Some(b) = backends {
            descriptor.backends = b;
        }
        let instance = wgpu::Instance::new(descriptor);
        let preferred = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        }));
        let mut all = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        all.sort_by_key(|a| rank(&a.get_info()));
        let mut adapters = Vec::with_capacity(all.len());
        let preferred = match preferred {
            Ok(a) => Some(a),
            Err(_) if !all.is_empty() => None,
            Err(e) => return Err(RenderError::NoAdapter(e.to_string())),
        };
        let same = |a: &wgpu::AdapterInfo, b: &wgpu::AdapterInfo| {
            a.name == b.name && a.backend == b.backend && a.device == b.device && a.vendor == b.vendor
        };
        if let Some(p) = preferred {
            let info = p.get_info();
            all.retain(|a| !same(&a.get_info(), &info));
            adapters.push(p);
        }
        adapters.extend(all);
        Ok(adapters)
    }

    /// Opens a device on the adapter, with all the limits it has: scenes and outputs need large
    /// storage buffers.
    pub fn open(adapter: &wgpu::Adapter) -> Result<Gpu, RenderError> {
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("svdist"),
            required_features: wgpu::Features::empty(),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;
        let uncaptured = Arc::new(Mutex::new(Vec::new()));
        let sink = uncaptured.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut errors) = sink.lock() {
                errors.push(e.to_string());
            }
        }));
        Ok(Gpu {
            device,
            queue,
            info,
            uncaptured,
        })
    }

    pub fn describe(&self) -> String {
        describe(&self.info)
    }

    /// Blocks until the GPU has finished everything submitted so far.
    pub fn wait(&self) -> Result<(), RenderError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        self.check()
    }

    /// Refuses a storage buffer larger than this adapter binds: wgpu would only panic.
    pub fn fits(&self, what: &str, bytes: u64) -> Result<(), RenderError> {
        let limits = self.device.limits();
        let limit = limits.max_storage_buffer_binding_size.min(limits.max_buffer_size);
        if bytes > limit {
            return Err(RenderError::TooLarge {
                what: what.to_string(),
                needed: bytes,
                unit: "bytes in one GPU buffer",
                limit,
                adapter: self.describe(),
            });
        }
        Ok(())
    }

    /// Opens validation and out-of-memory error scopes: what goes wrong on the GPU until
    /// [`Gpu::close`] becomes that call's error, never a blank image.
    pub fn open_scope(&self) -> ErrorScope {
        ErrorScope {
            memory: self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory),
            validation: self.device.push_error_scope(wgpu::ErrorFilter::Validation),
        }
    }

    pub fn close(&self, scope: ErrorScope) -> Result<(), RenderError> {
        let validation = pollster::block_on(scope.validation.pop());
        let memory = pollster::block_on(scope.memory.pop());
        if let Some(e) = validation.or(memory) {
            return Err(RenderError::Gpu(format!("{e} on {}", self.describe())));
        }
        self.check()
    }

    /// Runs `work` inside an error scope.
    pub fn scoped<T>(&self, work: impl FnOnce() -> Result<T, RenderError>) -> Result<T, RenderError> {
        let scope = self.open_scope();
        let result = work();
        self.close(scope)?;
        result
    }

    fn check(&self) -> Result<(), RenderError> {
        let mut errors = self.uncaptured.lock().map_err(|e| RenderError::Gpu(e.to_string()))?;
        if errors.is_empty() {
            return Ok(());
        }
        let all = std::mem::take(&mut *errors).join("; ");
        Err(RenderError::Gpu(format!("{all} on {}", self.describe())))
    }
}

/// Error scopes are a stack: the guards pop in reverse order of their push.
pub struct ErrorScope {
    memory: wgpu::ErrorScopeGuard,
    validation: wgpu::ErrorScopeGuard,
}

pub fn describe(info: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?}, {:?})", info.name, info.device_type, info.backend)
}

/// Sort key of an adapter: lower is preferred.
fn rank(info: &wgpu::AdapterInfo) -> (u8, u8) {
    let device = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    };
    let backend = match info.backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        wgpu::Backend::Gl => 1,
        _ => 2,
    };
    (device, backend)
}
