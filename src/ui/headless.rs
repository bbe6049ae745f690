//! Drawing the explorer without a window: egui frames run on a plain `egui::Context`, the
//! output is painted by egui-wgpu into an offscreen texture and read back (lavapipe is
//! fine), or, where no adapter opens, by the CPU painter of [`super::cpu_render`].
//! `ringsweep render`, every figure and the snapshot tests go through here.

use std::path::Path;

use egui::{Pos2, RawInput, Rect, Vec2, ViewportId, ViewportInfo};
use image::RgbaImage;

use super::cpu_render::CpuRenderer;
use super::state::ViewState;
use super::{Explorer, View, apply_style, view_ui};
use crate::gpu::GpuContext;

/// Drawing a view or figure offscreen, or writing or reading its PNG, failed.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// `RINGSWEEP_RENDERER` names no painter.
    #[error("{RENDERER_VARIABLE}={value:?}: expected \"cpu\" or \"wgpu\"")]
    RendererChoice {
        /// What it says.
        value: String,
    },
    /// `RINGSWEEP_RENDERER` cannot be read.
    #[error("{RENDERER_VARIABLE}")]
    RendererVariable(#[source] std::env::VarError),
    /// No GPU adapter opens (asked for with `RINGSWEEP_RENDERER=wgpu`).
    #[error("cannot open a GPU adapter for rendering")]
    NoAdapter(#[source] crate::gpu::context::GpuError),
    /// The device failed while rendering.
    #[error("rendering failed")]
    Device(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// The rendered pixels could not be read back.
    #[error("cannot read the rendered image back")]
    Readback(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// An image size outside 1..=8192 per side.
    #[error("image size {width}x{height} is outside 1..=8192 pixels per side")]
    Size {
        /// Width (px).
        width: u32,
        /// Height (px).
        height: u32,
    },
    /// No frame was rendered, or it came back with the wrong size.
    #[error("no image was rendered")]
    NoImage,
    /// PNG encoding failed.
    #[error("cannot encode {path}")]
    Encode {
        /// The file.
        path: String,
        /// The underlying error.
        #[source]
        source: png::EncodingError,
    },
    /// The folder of the file could not be made.
    #[error("cannot create folder {path}")]
    Folder {
        /// The folder.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Writing the file failed.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// A PNG could not be read.
    #[error("cannot read {path}")]
    Read {
        /// The file.
        path: String,
        /// The underlying error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// The colour format rendered to; egui's colours are already gamma-encoded, so a
/// non-sRGB target stores them as they are (eframe picks the same kind of surface).
pub const TARGET_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Frames run before the one that is painted: egui sizes panels and text in the first
/// passes and settles by the third.
pub const SETTLE_FRAMES: usize = 3;

/// `RINGSWEEP_RENDERER`: `cpu` or `wgpu` picks the painter; unset, wgpu where an adapter
/// opens and the CPU painter otherwise.
pub const RENDERER_VARIABLE: &str = "RINGSWEEP_RENDERER";

/// The painter of headless frames: egui-wgpu on a device, or the CPU painter.
pub enum HeadlessRenderer {
    /// egui-wgpu on a GPU (or lavapipe) device.
    Wgpu(Box<WgpuRenderer>),
    /// The CPU painter ([`CpuRenderer`]).
    Cpu(CpuRenderer),
}

impl HeadlessRenderer {
    /// The painter `RINGSWEEP_RENDERER` asks for; unset, egui-wgpu where an adapter opens
    /// and otherwise the CPU painter, announced by one warning line on stderr unless the
    /// process has already said that no adapter opens.
    pub fn new() -> Result<Self, RenderError> {
        match std::env::var(RENDERER_VARIABLE).as_deref() {
            Ok("cpu") => return Ok(Self::Cpu(CpuRenderer::new())),
            Ok("wgpu") => return Ok(Self::Wgpu(Box::new(WgpuRenderer::new()?))),
            Ok("") | Err(std::env::VarError::NotPresent) => {}
            Ok(other) => {
                return Err(RenderError::RendererChoice {
                    value: other.to_owned(),
                });
            }
            Err(e) => return Err(RenderError::RendererVariable(e.clone())),
        }
        match WgpuRenderer::new() {
            Ok(renderer) => Ok(Self::Wgpu(Box::new(renderer))),
            Err(reason) => {
                if crate::gpu::context::first_no_adapter_report() {
                    eprintln!(
                        "warning: {}; drawing with the CPU renderer instead",
                        crate::error_chain(&reason)
                    );
                }
                Ok(Self::Cpu(CpuRenderer::new()))
            }
        }
    }

    /// What paints, for reports.
    pub fn describe(&self) -> String {
        match self {
            Self::Wgpu(r) => format!("egui-wgpu on {}", r.adapter()),
            Self::Cpu(_) => "the CPU renderer".to_owned(),
        }
    }

    /// Applies the texture uploads of one frame (call for every frame, in order).
    pub fn set_textures(&mut self, delta: &egui::TexturesDelta) {
        match self {
            Self::Wgpu(r) => r.set_textures(delta),
            Self::Cpu(r) => r.set_textures(delta),
        }
    }

    /// Frees the textures a frame released (after painting it).
    pub fn free_textures(&mut self, delta: &egui::TexturesDelta) {
        match self {
            Self::Wgpu(r) => r.free_textures(delta),
            Self::Cpu(r) => r.free_textures(delta),
        }
    }

    /// Paints `output` of `ctx` at `size_px`.
    pub fn paint(
        &mut self,
        ctx: &egui::Context,
        output: &egui::FullOutput,
        size_px: [u32; 2],
    ) -> Result<RgbaImage, RenderError> {
        match self {
            Self::Wgpu(r) => r.paint(ctx, output, size_px),
            Self::Cpu(r) => {
                let primitives = ctx.tessellate(output.shapes.clone(), output.pixels_per_point);
                Ok(r.paint(&primitives, output.pixels_per_point, size_px))
            }
        }
    }
}

/// An egui-wgpu renderer on its own device.
pub struct WgpuRenderer {
    gpu: GpuContext,
    renderer: egui_wgpu::Renderer,
}

impl WgpuRenderer {
    /// Opens a device (the same adapter choice as the sweeps) and an egui renderer on it.
    pub fn new() -> Result<Self, RenderError> {
        let gpu = GpuContext::new().map_err(RenderError::NoAdapter)?;
        let renderer = egui_wgpu::Renderer::new(
            &gpu.device,
            TARGET_FORMAT,
            egui_wgpu::RendererOptions::PREDICTABLE,
        );
        Ok(Self { gpu, renderer })
    }

    /// The adapter, for reports.
    pub fn adapter(&self) -> String {
        self.gpu.describe()
    }

    /// Applies the texture uploads of one frame (call for every frame, in order).
    pub fn set_textures(&mut self, delta: &egui::TexturesDelta) {
        for (id, images) in &delta.set {
            for image in images {
                self.renderer
                    .update_texture(&self.gpu.device, &self.gpu.queue, *id, image);
            }
        }
    }

    /// Frees the textures a frame released (after painting it).
    pub fn free_textures(&mut self, delta: &egui::TexturesDelta) {
        for id in &delta.free {
            self.renderer.free_texture(id);
        }
    }

    /// Paints `output` of `ctx` at `size_px` and reads the pixels back.
    pub fn paint(
        &mut self,
        ctx: &egui::Context,
        output: &egui::FullOutput,
        size_px: [u32; 2],
    ) -> Result<RgbaImage, RenderError> {
        let device = &self.gpu.device;
        let queue = &self.gpu.queue;
        let ppp = output.pixels_per_point;
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: size_px,
            pixels_per_point: ppp,
        };
        let primitives = ctx.tessellate(output.shapes.clone(), ppp);
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("ringsweep-headless"),
            size: wgpu::Extent3d {
                width: size_px[0],
                height: size_px[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: TARGET_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        let mut encoder = device.create_command_encoder(&Default::default());
        let user_buffers =
            self.renderer
                .update_buffers(device, queue, &mut encoder, &primitives, &screen);
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("ringsweep-headless"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                            store: wgpu::StoreOp::Store,
                        },
                        depth_slice: None,
                    })],
                    ..Default::default()
                })
                .forget_lifetime();
            self.renderer.render(&mut pass, &primitives, &screen);
        }
        // Rows of a texture-to-buffer copy are padded to 256 bytes.
        let unpadded = size_px[0] * 4;
        let padded = unpadded.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ringsweep-headless-readback"),
            size: u64::from(padded) * u64::from(size_px[1]),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: None,
                },
            },
            texture.size(),
        );
        queue.submit(user_buffers.into_iter().chain([encoder.finish()]));
        let slice = buffer.slice(..);
        let (sender, receiver) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |result| {
            let _ = sender.send(result);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Device(Box::new(e)))?;
        receiver
            .recv()
            .map_err(|e| RenderError::Device(Box::new(e)))?
            .map_err(|e| RenderError::Readback(Box::new(e)))?;
        let data = slice
            .get_mapped_range()
            .map_err(|e| RenderError::Readback(Box::new(e)))?;
        let mut pixels = Vec::with_capacity((unpadded * size_px[1]) as usize);
        for row in data.chunks_exact(padded as usize) {
            pixels.extend_from_slice(&row[..unpadded as usize]);
        }
        RgbaImage::from_raw(size_px[0], size_px[1], pixels).ok_or(RenderError::NoImage)
    }
}

/// The input of a headless frame: a screen of `size_px` pixels at `pixels_per_point`.
pub fn raw_input(size_px: [u32; 2], pixels_per_point: f32, frame: usize) -> RawInput {
    let size_pt = Vec2::new(size_px[0] as f32, size_px[1] as f32) / pixels_per_point;
    let mut input = RawInput {
        screen_rect: Some(Rect::from_min_size(Pos2::ZERO, size_pt)),
        time: Some(frame as f64 / 60.0),
        predicted_dt: 1.0 / 60.0,
        ..Default::default()
    };
    input.viewports.insert(
        ViewportId::ROOT,
        ViewportInfo {
            native_pixels_per_point: Some(pixels_per_point),
            ..Default::default()
        },
    );
    input
}

/// Runs [`SETTLE_FRAMES`] frames of `draw` and paints the last one.
pub fn render_frames(
    renderer: &mut HeadlessRenderer,
    size_px: [u32; 2],
    pixels_per_point: f32,
    mut draw: impl FnMut(&mut egui::Ui),
) -> Result<RgbaImage, RenderError> {
    if size_px[0] == 0 || size_px[1] == 0 || size_px[0] > 8192 || size_px[1] > 8192 {
        return Err(RenderError::Size {
            width: size_px[0],
            height: size_px[1],
        });
    }
    let ctx = egui::Context::default();
    apply_style(&ctx);
    let mut image = None;
    for frame in 0..SETTLE_FRAMES {
        let output = ctx.run_ui(raw_input(size_px, pixels_per_point, frame), &mut draw);
        renderer.set_textures(&output.textures_delta);
        if frame + 1 == SETTLE_FRAMES {
            image = Some(renderer.paint(&ctx, &output, size_px)?);
        }
        renderer.free_textures(&output.textures_delta);
    }
    image.ok_or(RenderError::NoImage)
}

/// The whole explorer window as the desktop shows it.
pub fn render_explorer(
    renderer: &mut HeadlessRenderer,
    explorer: &mut Explorer,
    size_px: [u32; 2],
    pixels_per_point: f32,
) -> Result<RgbaImage, RenderError> {
    render_frames(renderer, size_px, pixels_per_point, |ui| explorer.ui(ui))
}

/// One view alone, filling the image (a figure).
pub fn render_view(
    renderer: &mut HeadlessRenderer,
    state: &mut ViewState,
    view: View,
    size_px: [u32; 2],
    pixels_per_point: f32,
) -> Result<RgbaImage, RenderError> {
    render_frames(renderer, size_px, pixels_per_point, |ui| {
        let rect = ui.max_rect();
        let _ = view_ui(ui, rect, state, view);
    })
}

/// Pixels per point for a figure `width_px` wide: 1 up to 1600 px, then growing with the
/// width so that text keeps its share of the figure.
pub fn figure_pixels_per_point(width_px: u32) -> f32 {
    (width_px as f32 / 1600.0).max(1.0)
}

/// Renders `view` of `state` and writes it as PNG to `path` (atomically), with the
/// preset's hash and the version in its text.
pub fn render_view_png(
    state: &mut ViewState,
    view: View,
    size_px: [u32; 2],
    path: &Path,
) -> Result<(), RenderError> {
    let mut renderer = HeadlessRenderer::new()?;
    let image = render_view(
        &mut renderer,
        state,
        view,
        size_px,
        figure_pixels_per_point(size_px[0]),
    )?;
    let text = PngText::new(&format!(
        "ringsweep {} view, {}",
        view.name(),
        state.preset.name
    ))
    .with_preset(&state.preset.text);
    write_png_with_text(&image, path, &text)
}

/// The text chunks of a PNG the tool writes (iTXt, UTF-8): what it shows, the software
/// and its version, and the hash of the preset it was computed from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PngText {
    /// (keyword, text) in order.
    pub entries: Vec<(String, String)>,
}

/// The PNG keyword of the preset's hash (FNV-1a 64 of the preset file's text, as in a
/// sweep's manifest).
pub const PRESET_HASH_KEYWORD: &str = "ringsweep preset_hash_fnv1a64";

impl PngText {
    /// `Title` and `Software` (ringsweep and its version).
    pub fn new(title: &str) -> Self {
        Self {
            entries: vec![
                ("Title".to_owned(), title.to_owned()),
                (
                    "Software".to_owned(),
                    format!("ringsweep {}", env!("CARGO_PKG_VERSION")),
                ),
            ],
        }
    }

    /// Adds the hash of a preset's text under [`PRESET_HASH_KEYWORD`].
    pub fn with_preset(mut self, preset_text: &str) -> Self {
        self.entries.push((
            PRESET_HASH_KEYWORD.to_owned(),
            crate::hash::fnv1a64_hex(preset_text.as_bytes()),
        ));
        self
    }

    /// Adds the hash of preset `name`'s text (figures of several presets), under
    /// "[`PRESET_HASH_KEYWORD`] name".
    pub fn with_preset_named(mut self, name: &str, preset_text: &str) -> Self {
        self.entries.push((
            format!("{PRESET_HASH_KEYWORD} {name}"),
            crate::hash::fnv1a64_hex(preset_text.as_bytes()),
        ));
        self
    }

    /// Adds one more entry.
    pub fn with(mut self, keyword: &str, text: &str) -> Self {
        self.entries.push((keyword.to_owned(), text.to_owned()));
        self
    }
}

/// Encodes `image` as PNG (RGBA, 8 bits) with `text` and writes it atomically: no
/// half-written file on failure.
pub fn write_png_with_text(
    image: &RgbaImage,
    path: &Path,
    text: &PngText,
) -> Result<(), RenderError> {
    let encode = || -> Result<Vec<u8>, png::EncodingError> {
        let mut bytes = Vec::new();
        let mut encoder = png::Encoder::new(&mut bytes, image.width(), image.height());
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        for (keyword, value) in &text.entries {
            encoder.add_itxt_chunk(keyword.clone(), value.clone())?;
        }
        let mut writer = encoder.write_header()?;
        writer.write_image_data(image.as_raw())?;
        writer.finish()?;
        Ok(bytes)
    };
    let bytes = encode().map_err(|source| RenderError::Encode {
        path: path.display().to_string(),
        source,
    })?;
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|source| RenderError::Folder {
            path: parent.display().to_string(),
            source,
        })?;
    }
    Ok(crate::output::write_atomically(path, &bytes)?)
}

/// The text chunks (tEXt, zTXt, iTXt) of the PNG file at `path`, for tests and checks.
pub fn read_png_text(path: &Path) -> Result<Vec<(String, String)>, RenderError> {
    let read_error = |source: Box<dyn std::error::Error + Send + Sync>| RenderError::Read {
        path: path.display().to_string(),
        source,
    };
    let file = std::fs::File::open(path).map_err(|e| read_error(Box::new(e)))?;
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_ignore_text_chunk(false);
    let reader = decoder.read_info().map_err(|e| read_error(Box::new(e)))?;
    let info = reader.info();
    let mut out: Vec<(String, String)> = info
        .uncompressed_latin1_text
        .iter()
        .map(|t| (t.keyword.clone(), t.text.clone()))
        .collect();
    for t in &info.utf8_text {
        let text = t.get_text().map_err(|e| read_error(Box::new(e)))?;
        out.push((t.keyword.clone(), text));
    }
    Ok(out)
}
