//! The wizard: an eframe app that walks a technician from connection to an exported calibration.
//! One file per step in `pages/`, each a page that reads the [`state::session::Session`] and
//! returns an action; [`state::wizard::next`] decides the steps and their effects, `app.rs`
//! carries them out. `state/` has no egui; `widgets/` is what the pages share.

pub mod app;
pub mod autopilot;
pub mod pages;
pub mod state;
pub mod widgets;

use crate::calib::plan::Plan;
pub use app::App;

/// Text for the screen: the built-in fonts have no superscript minus, arrow or superscript T,
/// which the engine's messages use.
pub fn plain(s: &str) -> String {
    s.replace('⁻', "^-").replace('→', "->").replace('ᵀ', "^T")
}

/// Open the window. `speed` runs the simulated unit faster than real time (1 for a bench);
/// `autopilot` makes the wizard drive itself on it; `plan` (its spec and the plan, checked) is
/// on the Plan page from the start.
pub fn run(speed: f64, autopilot: bool, plan: Option<(String, Plan)>) -> eframe::Result {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            // Within a 1280×800 screen with a title bar and a task bar: the status log at the
            // bottom stays on it.
            .with_inner_size([1280.0, 740.0])
            .with_title("memscal"),
        // Dithering costs the fragment shader a noise function per pixel, which under software
        // OpenGL (a lab PC without a GPU, a remote desktop) is most of a streaming page's cost;
        // the window has no gradients for it to smooth.
        dithering: false,
        ..Default::default()
    };
    eframe::run_native(
        "memscal",
        options,
        Box::new(move |cc| {
            // The demonstration starts from the defaults, whatever the last technician left.
            let settings = cc
                .storage
                .filter(|_| !autopilot)
                .and_then(|s| eframe::get_value(s, eframe::APP_KEY))
                .unwrap_or_default();
            if software_renderer(cc) {
                // Under software OpenGL every triangle costs the rasteriser's setup: the
                // feathering's extra ring of thin triangles around every line and shape was
                // the larger part of a streaming page's frame. A GPU keeps it.
                cc.egui_ctx
                    .tessellation_options_mut(|o| o.feathering = false);
            }
            let mut app = App::new(settings, speed);
            // Every calibration capture is recorded from its first sample (the demonstration's
            // out of the way, with its files).
            let root = if autopilot {
                Some(
                    std::env::temp_dir()
                        .join("memscal-autopilot")
                        .join("captures"),
                )
            } else {
                state::recovery::default_root()
            };
            if let Some(root) = root {
                app = app.with_recovery(root);
            }
            if let Some((spec, plan)) = &plan {
                // As the Plan page's Load does; a preset's name is not a path to show there.
                if !pages::plan_step::is_preset(spec) {
                    app.settings.plan_path = spec.clone();
                }
                app.settings.apply_plan(plan);
            }
            if autopilot {
                // The demonstration writes its files and its history out of the way, not into
                // the working folder or the bench's history of real units.
                let dir = std::env::temp_dir().join("memscal-autopilot");
                app.settings.export_dir = dir.display().to_string();
                app.settings.history_db = dir.join("history.sqlite").display().to_string();
                app.autopilot = Some(autopilot::Autopilot::new(std::time::Duration::from_secs(2)));
            }
            Ok(Box::new(app))
        }),
    )
}

/// Whether the window is drawn by a software rasteriser (Mesa's llvmpipe or softpipe, as on a
/// lab PC without a GPU or over a remote desktop), as OpenGL names its renderer.
fn software_renderer(cc: &eframe::CreationContext) -> bool {
    use eframe::glow::HasContext;
    cc.gl.as_ref().is_some_and(|gl| {
        // SAFETY: a plain query of a string on the context eframe made current for this call.
        let name = unsafe { gl.get_parameter_string(eframe::glow::RENDERER) };
        let name = name.to_ascii_lowercase();
        ["llvmpipe", "softpipe", "swrast", "software"]
            .iter()
            .any(|s| name.contains(s))
    })
}

#[cfg(test)]
mod tests;
