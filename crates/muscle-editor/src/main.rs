//! `muscle-editor`: opens the Muscle Editor's window.

fn main() -> anyhow::Result<()> {
    let (backend, backend_notice) = muscle_editor::backend_from_env();
    let setup = muscle_editor::EditorSetup::default_face(backend, backend_notice)?;
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_title("Muscle Editor").with_inner_size([1400.0, 900.0]),
        ..Default::default()
    };
    eframe::run_native(
        "Muscle Editor",
        options,
        Box::new(|cc| {
            let ctx = cc.egui_ctx.clone();
            let mut app = muscle_editor::EditorApp::new(setup, move || ctx.request_repaint())
                .with_file_dialog(Box::new(muscle_editor::file_dialog::SystemDialog));
            if let Some(render_state) = &cc.wgpu_render_state {
                let info = render_state.adapter.get_info();
                app.set_view_adapter(format!("{} ({:?})", info.name, info.backend));
            }
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window could not be opened: {e}"))
}
