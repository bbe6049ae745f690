//! The desktop window: eframe with the wgpu renderer around [`Explorer::ui`].

use std::io::Write;
use std::path::PathBuf;

use super::jobs::SharedBackend;
use super::{Explorer, Startup};

/// Frames the window draws with nothing pending before it reports ready.
const READY_FRAMES: u32 = 5;

/// How the window opens.
#[derive(Clone, Debug)]
pub struct WindowOptions {
    /// Inner size in pixels.
    pub size_px: [u32; 2],
    /// Written once the window has shown its finished state (no job pending) for a few
    /// frames, for tests and screenshot scripts.
    pub ready_file: Option<PathBuf>,
}

/// The window could not be opened or failed while running.
#[derive(Debug, thiserror::Error)]
#[error("cannot open the explorer window: {message}")]
pub struct WindowError {
    /// What eframe or the start-up reported.
    pub message: String,
}

struct App {
    explorer: Explorer,
    ready_file: Option<PathBuf>,
    idle_frames: u32,
}

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.explorer.ui(ui);
        if let Some(path) = &self.ready_file {
            if self.explorer.is_busy() {
                self.idle_frames = 0;
            } else {
                self.idle_frames += 1;
            }
            if self.idle_frames >= READY_FRAMES {
                if let Err(error) = std::fs::write(path, b"ready\n") {
                    // Best effort: a full stderr must not panic the window.
                    let _ = writeln!(
                        std::io::stderr(),
                        "error: cannot write {}: {error}",
                        path.display()
                    );
                }
                self.ready_file = None;
            } else {
                ui.ctx().request_repaint();
            }
        }
    }
}

/// Opens the explorer window on `startup` and runs until it is closed.
pub fn run_window(startup: Startup, options: WindowOptions) -> Result<(), WindowError> {
    let Some(first) = startup.presets.first().cloned() else {
        return Err(WindowError {
            message: "no preset given".to_owned(),
        });
    };
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title(format!("ringsweep — {}", first.name))
            .with_inner_size([options.size_px[0] as f32, options.size_px[1] as f32])
            .with_position([0.0, 0.0]),
        // Same pixels as the headless renderer: no dithering noise.
        dithering: false,
        ..Default::default()
    };
    let ready_file = options.ready_file;
    eframe::run_native(
        "ringsweep",
        native,
        Box::new(move |cc| {
            let mut explorer = Explorer::new(first, SharedBackend::default());
            explorer.start(&startup, &cc.egui_ctx);
            Ok(Box::new(App {
                explorer,
                ready_file,
                idle_frames: 0,
            }))
        }),
    )
    .map_err(|e| WindowError {
        message: e.to_string(),
    })
}
