//! The 3-D view as an egui widget: the scene is drawn into the view's own MSAA target on eframe's
//! wgpu device, resolved into a texture registered with egui, and painted over the space the
//! widget takes. The orbit camera follows drags, scrolls and pinches; a button resets it.

use super::camera::OrbitCamera;
use super::gpu::{SceneRenderer, Targets};
use super::scene::Scene;
use egui_wgpu::RenderState;
use std::sync::Arc;

/// The widget's state: camera, renderer, targets and the egui texture they feed.
pub struct View3d {
    pub camera: OrbitCamera,
    renderer: SceneRenderer,
    targets: Option<Targets>,
    texture: Option<egui::TextureId>,
    /// egui's renderer, kept to free the texture when the view goes.
    egui_renderer: Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
}

/// Size of the "reset view" button [pt] and its inset from the view's top-right corner.
const BUTTON_SIZE: egui::Vec2 = egui::vec2(78.0, 20.0);
const BUTTON_INSET: f32 = 6.0;

impl View3d {
    pub fn new(rs: &RenderState) -> View3d {
        View3d {
            camera: OrbitCamera::default(),
            renderer: SceneRenderer::new(&rs.device),
            targets: None,
            texture: None,
            egui_renderer: rs.renderer.clone(),
        }
    }

    /// Takes all the space `ui` has left, draws `scene` into it and returns the view's response
    /// (drag, hover, double-click: the camera has already used them).
    pub fn show(&mut self, ui: &mut egui::Ui, rs: &RenderState, scene: &Scene) -> egui::Response {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        self.camera.handle(&response);

        let ppp = ui.ctx().pixels_per_point();
        let max = rs.device.limits().max_texture_dimension_2d;
        let px = |points: f32| ((points * ppp).round() as u32).clamp(1, max);
        let (w, h) = (px(rect.width()), px(rect.height()));
        if self.targets.as_ref().is_none_or(|t| (t.width, t.height) != (w, h)) {
            let targets = Targets::new(&rs.device, w, h);
            let mut egui_renderer = rs.renderer.write();
            match self.texture {
                None => {
                    self.texture = Some(egui_renderer.register_native_texture(
                        &rs.device,
                        &targets.resolved_view,
                        wgpu::FilterMode::Linear,
                    ))
                }
                Some(id) => egui_renderer.update_egui_texture_from_wgpu_texture(
                    &rs.device,
                    &targets.resolved_view,
                    wgpu::FilterMode::Linear,
                    id,
                ),
            }
            self.targets = Some(targets);
        }

        if let (Some(targets), Some(id)) = (self.targets.as_ref(), self.texture) {
            // Submitted now, before egui's own submission later in this frame samples the texture.
            let mut encoder =
                rs.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("view3d") });
            self.renderer.encode(&rs.queue, &mut encoder, targets, scene, &self.camera);
            rs.queue.submit(Some(encoder.finish()));
            let uv = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
            ui.painter_at(rect).image(id, rect, uv, egui::Color32::WHITE);
        }

        let button = egui::Rect::from_min_size(
            rect.right_top() + egui::vec2(-BUTTON_SIZE.x - BUTTON_INSET, BUTTON_INSET),
            BUTTON_SIZE,
        );
        if ui.put(button, egui::Button::new("reset view").small()).clicked() {
            self.camera.reset();
        }
        response
    }
}

impl Drop for View3d {
    fn drop(&mut self) {
        if let Some(id) = self.texture.take() {
            self.egui_renderer.write().free_texture(&id);
        }
    }
}
