//! A headless wgpu device: a real GPU when there is one, otherwise a CPU adapter such as
//! Mesa's lavapipe.

/// Why the GPU backend cannot run.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter at all.
    #[error(
        "no GPU adapter found ({reason}); on Debian install mesa-vulkan-drivers for the lavapipe CPU adapter, or use --backend cpu"
    )]
    NoAdapter {
        /// What wgpu said.
        reason: String,
    },
    /// The adapter refused a device.
    #[error("the adapter `{adapter}` refused a device: {source}")]
    RequestDevice {
        /// Adapter name.
        adapter: String,
        /// wgpu's error.
        source: wgpu::RequestDeviceError,
    },
    /// A shader or pipeline failed validation.
    #[error("kernel `{kernel}` failed to build: {message}")]
    Pipeline {
        /// Kernel name.
        kernel: String,
        /// wgpu's message.
        message: String,
    },
    /// A readback failed.
    #[error("reading results back from the GPU failed: {message}")]
    Readback {
        /// What failed.
        message: String,
    },
    /// A sweep does not fit the device.
    #[error("the sweep does not fit the device: {message}")]
    TooLarge {
        /// What does not fit.
        message: String,
    },
    /// The driver cut a kernel's loops short: llvmpipe (lavapipe) ends every loop of a
    /// group of 8 invocations once the group has run 65 535 loop passes in all.
    #[error(
        "{adapter} cut the loops of {what} short (llvmpipe ends every loop of a group of 8 invocations after 65 535 passes in all), so its results would be wrong; {hint}; or run it with --backend cpu, or on a GPU"
    )]
    LoopsCut {
        /// The adapter.
        adapter: String,
        /// What was cut, with a count.
        what: String,
        /// What takes so many passes.
        hint: String,
    },
}

/// Whether this process has already told its user that no GPU adapter opens.
static NO_ADAPTER_REPORTED: std::sync::atomic::AtomicBool =
    std::sync::atomic::AtomicBool::new(false);

/// Records that the user has been told no GPU adapter opens (the backend's fallback
/// warning was printed), so that later fallbacks (the figures' renderer) stay quiet.
pub fn mark_no_adapter_reported() {
    NO_ADAPTER_REPORTED.store(true, std::sync::atomic::Ordering::Relaxed);
}

/// True the first time it is called unless [`mark_no_adapter_reported`] was: whether a
/// fallback should print its own warning.
pub fn first_no_adapter_report() -> bool {
    !NO_ADAPTER_REPORTED.swap(true, std::sync::atomic::Ordering::Relaxed)
}

/// A device and queue with the adapter's description.
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// Adapter name, driver and type.
    pub adapter_info: wgpu::AdapterInfo,
    /// The limits the device was created with (the adapter's own).
    pub limits: wgpu::Limits,
}

impl GpuContext {
    /// Opens the best adapter: a high-performance GPU if any, else whatever exists (a CPU
    /// adapter such as lavapipe).
    pub fn new() -> Result<Self, GpuError> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Self, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::VULKAN,
            ..wgpu::InstanceDescriptor::new_without_display_handle_from_env()
        });
        let mut adapters = instance.enumerate_adapters(wgpu::Backends::VULKAN).await;
        // Prefer real GPUs, discrete first; the CPU adapter last.
        adapters.sort_by_key(|a| match a.get_info().device_type {
            wgpu::DeviceType::DiscreteGpu => 0,
            wgpu::DeviceType::IntegratedGpu => 1,
            wgpu::DeviceType::VirtualGpu => 2,
            wgpu::DeviceType::Other => 3,
            wgpu::DeviceType::Cpu => 4,
        });
        let Some(adapter) = adapters.into_iter().next() else {
            return Err(GpuError::NoAdapter {
                reason: "the Vulkan loader lists no devices".to_owned(),
            });
        };
        let adapter_info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("ringsweep"),
                required_features: wgpu::Features::empty(),
                required_limits: limits.clone(),
                ..Default::default()
            })
            .await
            .map_err(|source| GpuError::RequestDevice {
                adapter: adapter_info.name.clone(),
                source,
            })?;
        Ok(Self {
            device,
            queue,
            adapter_info,
            limits,
        })
    }

    /// Whether this is llvmpipe (lavapipe), whose loops stop after 65 535 passes per
    /// SIMD vector (`GpuError::LoopsCut`).
    pub fn is_llvmpipe(&self) -> bool {
        self.adapter_info.name.contains("llvmpipe")
    }

    /// "name (driver, type)" for reports.
    pub fn describe(&self) -> String {
        let info = &self.adapter_info;
        format!(
            "{} ({} {}, {:?})",
            info.name, info.driver, info.driver_info, info.device_type
        )
    }

    /// Builds a compute pipeline from assembled WGSL, turning validation errors into
    /// [`GpuError::Pipeline`].
    pub fn compute_pipeline(
        &self,
        kernel: &str,
        source: &str,
    ) -> Result<wgpu::ComputePipeline, GpuError> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(kernel),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        let pipeline = self
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(kernel),
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                cache: None,
            });
        match pollster::block_on(scope.pop()) {
            None => Ok(pipeline),
            Some(error) => Err(GpuError::Pipeline {
                kernel: kernel.to_owned(),
                message: error.to_string().replace('\n', " "),
            }),
        }
    }
}
