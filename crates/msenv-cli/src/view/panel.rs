//! The egui panel and the keys: environment, material, layout, quality,
//! open; drags and scrolls on the 3-D view.

use super::ViewLayout;
use crate::common::QualityArg;
use msenv_core::render::material::{Brdf, ShininessSource};
use msenv_core::shininess::{PerceptualRoughness, Shininess};
use msenv_core::render::shade::FastModel;
use std::path::PathBuf;
use super::viewer::Viewer;

impl Viewer {
    /// The panel, the 3-D view's interaction; returns the view's size in pixels.
    pub(super) fn ui(&mut self, ctx: &egui::Context) -> (usize, usize) {
        let mut view_px = (self.scene.camera.width, self.scene.camera.height);
        let keys = ctx.input(|i| {
            let k = |key| i.key_pressed(key);
            [
                k(egui::Key::Questionmark) || k(egui::Key::F1),
                k(egui::Key::R),
                k(egui::Key::L),
                k(egui::Key::Q),
                k(egui::Key::T),
                k(egui::Key::Plus) || k(egui::Key::Equals),
                k(egui::Key::Minus),
                k(egui::Key::OpenBracket),
                k(egui::Key::CloseBracket),
                k(egui::Key::Space),
                k(egui::Key::ArrowRight),
                k(egui::Key::ArrowLeft),
                k(egui::Key::M),
                k(egui::Key::G),
            ]
        });
        let typing = ctx.egui_wants_keyboard_input();
        if !typing {
            let [help, reset, layout, quality, texture, brighter, darker, rot_l, rot_r, play, next, prev, model, brdf] = keys;
            if brdf {
                self.c.brdf = if self.c.brdf == Brdf::Phong { Brdf::Ggx } else { Brdf::Phong };
            }
            if model {
                self.c.model = match self.c.model {
                    FastModel::Prefiltered => FastModel::Phong,
                    FastModel::Phong => FastModel::Modified,
                    FastModel::Modified => FastModel::Prefiltered,
                };
            }
            if help {
                self.c.help = !self.c.help;
            }
            if reset {
                self.orbit = self.initial_orbit;
                self.moved = false;
            }
            if layout {
                self.c.layout = if self.c.layout == ViewLayout::Volume { ViewLayout::Cube } else { ViewLayout::Volume };
            }
            if quality {
                self.c.quality = match self.c.quality {
                    QualityArg::Draft => QualityArg::Default,
                    QualityArg::Default => QualityArg::High,
                    QualityArg::High => QualityArg::Draft,
                };
            }
            if texture {
                self.c.use_texture = !self.c.use_texture;
            }
            if brighter {
                self.c.exposure_stops += 0.5;
            }
            if darker {
                self.c.exposure_stops -= 0.5;
            }
            if rot_l {
                self.c.env_rotation -= 15.0;
            }
            if rot_r {
                self.c.env_rotation += 15.0;
            }
            if play && (self.seq.is_some() || self.video.is_some()) {
                self.c.playing = !self.c.playing;
            }
            if (next || prev) && self.seq.is_some() {
                let n = self.seq.as_ref().map_or(0, |s| {
                    let len = s.frames.len();
                    if next { (s.current + 1) % len } else { (s.current + len - 1) % len }
                });
                self.c.playing = false;
                self.request_frame(n);
            }
        }
        let gpu_name = self.gpu.info.name.clone();
        let map_desc = super::worker::describe(&self.map);
        let baking = self.baking.map(|(_, t)| t.elapsed().as_secs_f64());
        let mut open_now = None;
        ctx.root_ui(|ui| {
            egui::Panel::top("status").show(ui, |ui| {
                ui.horizontal(|ui| {
                    ui.label(format!("frame {:.1} ms ({:.0} fps)", self.frame_ms, if self.frame_ms > 0.0 { 1e3 / self.frame_ms } else { 0.0 }));
                    ui.separator();
                    match baking {
                        Some(t) => {
                            ui.spinner();
                            ui.label(format!("baking… {:.1} s (the view keeps the previous map)", t));
                        }
                        None => {
                            ui.label(&self.bake_note);
                        }
                    }
                    ui.separator();
                    ui.label(format!("{map_desc} · {}×{} ×{} · {gpu_name}", self.scene.camera.width, self.scene.camera.height, self.renderer.samples()));
                    if let Some(s) = &self.seq {
                        ui.separator();
                        ui.label(format!("sequence frame {}/{}{}", s.current + 1, s.frames.len(), if self.c.playing { " ▶" } else { " ⏸" }));
                    }
                    if let Some(v) = &self.video {
                        ui.separator();
                        let at = v.current.map_or(0, |c| c + 1);
                        ui.label(format!("video frame {at}/{}{} · {}", v.frames(), if self.c.playing { " ▶" } else { " ⏸" }, v.stats()));
                    }
                    ui.separator();
                    ui.label("? for keys");
                });
                if !self.status.is_empty() {
                    ui.label(&self.status);
                }
            });
            egui::Panel::left("controls").resizable(false).default_size(250.0).show(ui, |ui| {
                ui.heading("Environment");
                ui.add(egui::Slider::new(&mut self.c.env_rotation, -360.0..=360.0).text("rotation °"));
                ui.add(egui::Slider::new(&mut self.c.exposure_stops, -8.0..=8.0).step_by(0.1).text("exposure (stops)"));
                let frames = self.seq.as_ref().map(|s| s.frames.len()).or(self.video.as_ref().map(|v| v.frames()));
                if let Some(n) = frames {
                    let mut playing = self.c.playing;
                    ui.checkbox(&mut playing, format!("play ({n} frames)"));
                    self.c.playing = playing;
                }
                ui.separator();
                ui.heading("Map");
                ui.horizontal(|ui| {
                    ui.selectable_value(&mut self.c.layout, ViewLayout::Volume, "volume");
                    ui.selectable_value(&mut self.c.layout, ViewLayout::Cube, "cube");
                });
                ui.horizontal(|ui| {
                    ui.selectable_value(&mut self.c.quality, QualityArg::Draft, "draft");
                    ui.selectable_value(&mut self.c.quality, QualityArg::Default, "default");
                    ui.selectable_value(&mut self.c.quality, QualityArg::High, "high");
                });
                ui.separator();
                ui.heading("Material");
                let has_texture = self.original.iter().any(|m| !matches!(m.shininess, ShininessSource::Const(_)));
                ui.add_enabled(has_texture, egui::Checkbox::new(&mut self.c.use_texture, "shininess texture"));
                let ggx = self.c.brdf == Brdf::Ggx;
                if ggx {
                    // One parameter: the slider moves the roughness, the
                    // material keeps the shininess it stands for.
                    let mut r = Shininess(self.c.shininess).perceptual().0;
                    ui.add_enabled(!(self.c.use_texture && has_texture), egui::Slider::new(&mut r, 0.01..=1.0).text("roughness r"));
                    self.c.shininess = PerceptualRoughness(r).shininess().0;
                } else {
                    ui.add_enabled(
                        !(self.c.use_texture && has_texture),
                        egui::Slider::new(&mut self.c.shininess, 1.0..=4096.0).logarithmic(true).text("shininess s"),
                    );
                }
                ui.horizontal(|ui| {
                    ui.checkbox(&mut self.c.override_kd, if ggx { "c_diff" } else { "kd" });
                    ui.color_edit_button_rgb(&mut self.c.kd);
                });
                ui.horizontal(|ui| {
                    ui.checkbox(&mut self.c.override_ks, if ggx { "F0" } else { "ks" });
                    ui.color_edit_button_rgb(&mut self.c.ks);
                });
                ui.label("reflection model (G): re-bakes");
                ui.horizontal(|ui| {
                    ui.selectable_value(&mut self.c.brdf, Brdf::Phong, "Phong");
                    ui.selectable_value(&mut self.c.brdf, Brdf::Ggx, "GGX (split sum)");
                });
                ui.add_enabled_ui(self.c.brdf == Brdf::Phong, |ui| {
                    ui.label("Phong specular (M)");
                    ui.horizontal(|ui| {
                        ui.selectable_value(&mut self.c.model, FastModel::Prefiltered, "prefiltered");
                        ui.selectable_value(&mut self.c.model, FastModel::Phong, "phong");
                        ui.selectable_value(&mut self.c.model, FastModel::Modified, "modified");
                    });
                });
                ui.separator();
                ui.heading("Open");
                ui.label("a panorama, sequence, model or scene (or drop a file on the window)");
                ui.text_edit_singleline(&mut self.c.open_path);
                if ui.button("Open").clicked() && !self.c.open_path.trim().is_empty() {
                    open_now = Some(PathBuf::from(self.c.open_path.trim()));
                }
                ui.separator();
                if ui.button("Reset view (R)").clicked() {
                    self.orbit = self.initial_orbit;
                    self.moved = false;
                }
            });
            egui::CentralPanel::no_frame().show(ui, |ui| {
                let avail = ui.available_size();
                let ppp = ui.ctx().pixels_per_point();
                if self.fixed_size.is_none() {
                    view_px = (((avail.x * ppp) as usize).max(1), ((avail.y * ppp) as usize).max(1));
                }
                // The view at its own size, shrunk to fit when it is fixed and larger.
                let natural = egui::vec2(view_px.0 as f32 / ppp, view_px.1 as f32 / ppp);
                let fit = (avail.x / natural.x).min(avail.y / natural.y).clamp(0.01, 1.0);
                let size = natural * fit;
                let resp = ui
                    .centered_and_justified(|ui| ui.add(egui::Image::from_texture(egui::load::SizedTexture::new(self.view_tex, size)).sense(egui::Sense::click_and_drag())))
                    .inner;
                let d = resp.drag_delta();
                if resp.dragged_by(egui::PointerButton::Primary) && d != egui::Vec2::ZERO {
                    self.orbit.yaw -= 0.008 * d.x;
                    self.orbit.pitch = (self.orbit.pitch + 0.008 * d.y).clamp(-1.55, 1.55);
                    self.moved = true;
                }
                if (resp.dragged_by(egui::PointerButton::Secondary) || resp.dragged_by(egui::PointerButton::Middle)) && d != egui::Vec2::ZERO {
                    let cam = &self.scene.camera;
                    let (r, u, _) = cam.basis();
                    let k = self.orbit.distance * 0.002;
                    self.orbit.target += (-d.x * k) * r + (d.y * k) * u;
                    self.moved = true;
                }
                if resp.hovered() {
                    let scroll = ui.input(|i| i.smooth_scroll_delta.y);
                    if scroll != 0.0 {
                        self.orbit.distance = (self.orbit.distance * (-0.002 * scroll).exp()).clamp(1e-3, 1e4);
                        self.moved = true;
                    }
                }
            });
        });
        let mut help = self.c.help;
        egui::Window::new("Keys").open(&mut help).collapsible(false).show(ctx, |ui| {
            egui::Grid::new("keys").striped(true).show(ui, |ui| {
                for (k, what) in [
                    ("drag", "orbit"),
                    ("right / middle drag", "pan"),
                    ("scroll", "zoom"),
                    ("R", "reset the view"),
                    ("L", "switch layout (volume / cube): re-bakes"),
                    ("Q", "cycle bake quality: re-bakes"),
                    ("M", "cycle the Phong specular model: prefiltered, phong (horizon table), modified (cosine table)"),
                    ("G", "switch Phong / GGX (glTF metallic-roughness by the split sum): re-bakes"),
                    ("T", "shininess texture on / off"),
                    ("+ / −", "exposure ± ½ stop"),
                    ("[ / ]", "rotate the environment ∓ 15°"),
                    ("Space", "play / pause a sequence"),
                    ("← / →", "previous / next frame"),
                    ("? or F1", "this list"),
                    ("drop a file", "open a panorama, model, scene or sequence"),
                ] {
                    ui.label(k);
                    ui.label(what);
                    ui.end_row();
                }
            });
        });
        self.c.help = help;
        if let Some(p) = open_now {
            self.open(&p);
        }
        view_px
    }
}
