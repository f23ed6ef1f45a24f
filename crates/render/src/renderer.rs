//! The renderer: one entry point over the two backends.

use crate::cpu::CpuRenderer;
use crate::gpu_renderer::GpuRenderer;
use crate::{Camera, RenderedImage, Scene};

/// Errors of a render.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// The scene is inconsistent (an index out of range, a length mismatch, a non-finite value).
    #[error("invalid scene: {0}")]
    Scene(String),
    /// The image or the texture is larger than the GPU allows.
    #[error("{width} × {height} px is larger than the GPU's {max_side} px per side")]
    TooLarge {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// The device's largest texture side in pixels.
        max_side: u32,
    },
    /// The GPU failed to finish or read back the frame.
    #[error("GPU render failed: {0}")]
    Gpu(String),
}

#[derive(Debug)]
enum Inner {
    Cpu(CpuRenderer),
    // Boxed: the GPU renderer holds many handles, the CPU one a few vectors.
    Gpu(Box<GpuRenderer>),
}

/// Renders scenes on the backend it was built for; keeps its buffers (and on the GPU its
/// pipelines and targets) from frame to frame. Both backends give the same image up to
/// rounding and the odd pixel on a triangle's edge.
#[derive(Debug)]
pub struct Renderer {
    inner: Inner,
    backend: gpu::Backend,
}

impl Renderer {
    /// A renderer for `backend`; on the GPU this compiles the pipelines.
    pub fn new(backend: gpu::Backend) -> Self {
        let inner = match backend {
            gpu::Backend::Cpu => Inner::Cpu(CpuRenderer::default()),
            gpu::Backend::Gpu(context) => Inner::Gpu(Box::new(GpuRenderer::new(context))),
        };
        Self { inner, backend }
    }

    /// The backend it renders on.
    pub fn backend(&self) -> gpu::Backend {
        self.backend
    }

    /// Renders `scene` as `camera` sees it into a new image.
    pub fn render(&mut self, camera: &Camera, scene: &Scene<'_>) -> Result<RenderedImage, RenderError> {
        let mut image = RenderedImage::default();
        self.render_into(camera, scene, &mut image)?;
        Ok(image)
    }

    /// Renders into `image`, reusing its allocation; `image` is resized to the camera's size.
    pub fn render_into(
        &mut self,
        camera: &Camera,
        scene: &Scene<'_>,
        image: &mut RenderedImage,
    ) -> Result<(), RenderError> {
        scene.validate()?;
        match &mut self.inner {
            Inner::Cpu(cpu) => {
                cpu.render(camera, scene, image);
                Ok(())
            }
            Inner::Gpu(gpu) => gpu.render(camera, scene, image),
        }
    }
}
