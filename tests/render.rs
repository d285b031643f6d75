//! GPU tests of the 3D renderer and the headless egui renderer.
//!
//! They need a graphics adapter: on a machine without GPU install the software Vulkan driver
//! (`apt-get install mesa-vulkan-drivers libvulkan1`). Without one each says it is skipped and
//! passes, unless `QUADSIM_REQUIRE_GPU=1` (as in CI) makes that a failure ([`common::gpu_or_skip`]).
//! Images are written to `$CARGO_TARGET_TMPDIR/render-tests/` for inspection.
//! `UPDATE_GOLDEN=1 cargo test --test render` rewrites `tests/golden/*.png`.
#![cfg(feature = "gui")]

use std::path::PathBuf;
use std::sync::Arc;

use eframe::egui;
use eframe::wgpu;
use quadsim::plots::{self, PlotOptions};
use quadsim::render::{
    self, Bounds3, EguiOffscreen, GpuContext, Marker, OrbitCamera, RenderError, RgbaImage,
    SceneFrame, VehiclePose,
};
use quadsim::telemetry::{CriticChannels, ObserverEstimates, Recording, Sample};

mod common;

fn out_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("render-tests");
    std::fs::create_dir_all(&dir).expect("create the test output folder");
    dir
}

fn save(name: &str, image: &RgbaImage) {
    render::write_png(out_dir().join(name), image).expect("write png");
}

/// P = [0.5 cos 0.5t, 0.5 sin 0.5t, 0.05t + 0.5], t in [0, 40].
fn helix(n: usize) -> Vec<[f32; 3]> {
    (0..n)
        .map(|i| {
            let t = 40.0 * i as f32 / (n - 1) as f32;
            [0.5 * (0.5 * t).cos(), 0.5 * (0.5 * t).sin(), 0.05 * t + 0.5]
        })
        .collect()
}

fn helix_frame() -> SceneFrame {
    let path = helix(4001);
    let n = path.len();
    SceneFrame {
        flown_error: (0..n).map(|i| i as f32 / n as f32 * 0.2).collect(),
        flown_path: path,
        error_range: [0.0, 0.2],
        ..Default::default()
    }
}

fn color_distance(a: [u8; 4], b: [f32; 4]) -> f32 {
    (0..3)
        .map(|k| (f32::from(a[k]) - b[k] * 255.0).powi(2))
        .sum::<f32>()
        .sqrt()
}

fn is_path_color(p: [u8; 4]) -> bool {
    (0..=256).any(|k| color_distance(p, render::error_colormap(k as f32 / 256.0)) < 30.0)
}

#[test]
fn helix_pixels_are_path_colours_and_background_is_background() {
    let Some(gpu) = common::gpu_or_skip() else {
        return;
    };
    let frame = helix_frame();
    let camera = OrbitCamera::fitted(&frame.bounds());
    let (w, h) = (640u32, 480u32);
    let image = render::render_scene(&gpu, &frame, &camera, w, h).expect("render");
    save("helix.png", &image);
    let mut checked = 0;
    for i in (0..frame.flown_path.len()).step_by(97) {
        let px = camera
            .pixel_from_world(frame.flown_path[i], [w, h])
            .expect("the fitted helix lies in front of the camera");
        let (x, y) = (px[0].floor() as u32, px[1].floor() as u32);
        let p = image
            .pixel(x, y)
            .expect("the fitted helix projects inside the image");
        // Where turns cross, the centre pixel may be an anti-aliased blend of two path colours:
        // accept a path colour anywhere in the 3x3 neighbourhood.
        let near = (-1i32..=1)
            .flat_map(|dy| (-1i32..=1).map(move |dx| (dx, dy)))
            .any(|(dx, dy)| {
                image
                    .pixel((x as i32 + dx) as u32, (y as i32 + dy) as u32)
                    .is_some_and(is_path_color)
            });
        assert!(
            near,
            "point {i} at ({x}, {y}) has colour {p:?}, not a path colour"
        );
        checked += 1;
    }
    assert!(checked > 30);
    let bg = frame.style.background;
    for (x, y) in [(3, 3), (w - 4, 3), (w / 4, 2), (3, h / 4), (w - 4, h / 2)] {
        let p = image.pixel(x, y).expect("inside");
        assert!(
            color_distance(p, bg) < 3.0,
            "({x}, {y}) should be background, is {p:?}"
        );
    }
}

fn small_scene() -> (SceneFrame, OrbitCamera) {
    let path: Vec<[f32; 3]> = (0..60)
        .map(|i| {
            let t = i as f32 / 59.0;
            [2.0 * t - 1.0, (3.0 * t).sin() * 0.6, 0.5 + t]
        })
        .collect();
    let reference: Vec<[f32; 3]> = path.iter().map(|p| [p[0], p[1] + 0.15, p[2]]).collect();
    let frame = SceneFrame {
        flown_error: (0..path.len()).map(|i| i as f32 / 59.0).collect(),
        error_range: [0.0, 1.0],
        vehicle: Some(VehiclePose {
            position: [0.2, 0.0, 1.0],
            euler: [0.3, -0.2, 0.6],
            pwm: [0.2, 0.5, 0.8, 1.0],
            ..Default::default()
        }),
        disturbance_force: Some([1.5, 1.0, 0.5]),
        markers: vec![Marker {
            position: path[0],
            color: render::scene::START_COLOR,
            radius: 0.06,
        }],
        flown_path: path,
        reference_path: reference,
        ..Default::default()
    };
    let mut camera = OrbitCamera::fitted(&frame.bounds());
    camera.distance *= 0.9;
    (frame, camera)
}

#[test]
fn small_scene_matches_golden_image() {
    let Some(gpu) = common::gpu_or_skip() else {
        return;
    };
    let (frame, camera) = small_scene();
    let image = render::render_scene(&gpu, &frame, &camera, 160, 120).expect("render");
    save("small_scene.png", &image);
    let golden = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/small_scene.png");
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        render::write_png(&golden, &image).expect("write golden");
        return;
    }
    let expected = render::read_png(&golden)
        .unwrap_or_else(|e| panic!("{e}; run with UPDATE_GOLDEN=1 to create it"));
    assert_eq!(
        (expected.width, expected.height),
        (image.width, image.height)
    );
    // Rasterisers differ slightly (lavapipe versions, MSAA patterns): allow small differences on
    // a few pixels, fail on anything that moves or recolours the scene.
    let mut bad = 0;
    for (a, b) in image.pixels.chunks(4).zip(expected.pixels.chunks(4)) {
        let d = (0..3).map(|k| a[k].abs_diff(b[k])).max().unwrap_or(0);
        if d > 24 {
            bad += 1;
        }
    }
    let allowed = (image.width * image.height) as usize / 100;
    assert!(
        bad <= allowed,
        "{bad} pixels differ from the golden image (allowed {allowed}); see {}",
        out_dir().display()
    );
}

#[test]
fn missing_backend_is_a_no_adapter_error_not_a_panic() {
    // DX12 does not exist on Linux (nor Metal): no adapter can be found.
    let backends = if cfg!(windows) {
        wgpu::Backends::METAL
    } else {
        wgpu::Backends::DX12
    };
    match GpuContext::with_backends(backends) {
        Err(e @ RenderError::NoAdapter { .. }) => {
            let message = e.to_string();
            assert!(message.contains("mesa-vulkan-drivers"), "{message}");
        }
        Err(e) => panic!("expected NoAdapter, got {e}"),
        Ok(_) => panic!("expected no adapter for {backends:?}"),
    }
}

fn synthetic_recording(seconds: f64, dt: f64) -> Recording {
    let n = (seconds / dt) as usize;
    Recording::from_samples(
        (0..n)
            .map(|i| {
                let t = i as f64 * dt;
                let decay = (-t / 5.0).exp();
                Sample {
                    t,
                    position: [0.5 * (0.5 * t).cos(), 0.5 * (0.5 * t).sin(), 0.05 * t + 0.5],
                    position_ref: [
                        0.5 * (0.5 * t).cos(),
                        0.5 * (0.5 * t).sin(),
                        0.05 * t + 0.5 + 0.05 * decay,
                    ],
                    attitude: [0.05 * (t).sin(), 0.04 * (t).cos(), 0.5 * t],
                    attitude_ref: [0.05 * (t).sin(), 0.04 * (t).cos(), 0.5 * t],
                    e1: [0.0, 0.0, -0.05 * decay, 0.0, 0.0, 0.01 * decay],
                    e2: [0.01 * decay, -0.01 * decay, 0.0, 0.0, 0.0, 0.0],
                    d_p: [0.3 * (0.2 * t).sin(), 0.2, 0.0],
                    d_a: [0.01, 0.0, 0.005 * (t).sin()],
                    observers: Some(ObserverEstimates {
                        d_p_hat: [
                            0.3 * (0.2 * t).sin() * (1.0 - decay),
                            0.2 * (1.0 - decay),
                            0.0,
                        ],
                        d_a_hat: [0.01 * (1.0 - decay), 0.0, 0.005 * (t).sin() * (1.0 - decay)],
                    }),
                    critics: Some(CriticChannels {
                        w_c1: std::array::from_fn(|k| (k as f64 + 1.0) * (1.0 - decay)),
                        w_c2: std::array::from_fn(|k| 0.1 * k as f64 * (1.0 - decay)),
                        hjb_residual: [decay, 0.5 * decay],
                        pi_flag: [false; 2],
                    }),
                    pwm: [0.5 + 0.05 * t.sin(), 0.5, 0.5 - 0.05 * t.sin(), 0.5],
                    ..Default::default()
                }
            })
            .collect(),
    )
}

fn distinct_colors(image: &RgbaImage) -> usize {
    let mut set = std::collections::HashSet::new();
    for p in image.pixels.chunks(4) {
        set.insert([p[0] >> 3, p[1] >> 3, p[2] >> 3]);
    }
    set.len()
}

#[test]
fn egui_offscreen_renders_a_plot_and_a_scene_callback() {
    let Some(gpu) = common::gpu_or_skip() else {
        return;
    };
    let rec = synthetic_recording(20.0, 0.01);
    let opts = PlotOptions {
        w_c1_optimal: Some(std::array::from_fn(|k| k as f64 + 1.0)),
        cursor_t: Some(12.0),
        ..Default::default()
    };
    let mut egui = EguiOffscreen::new(&gpu);
    let image = egui
        .render(&gpu, [640.0, 360.0], 1.0, |ui| {
            plots::position_critic_weights_plot_ui(ui, &rec, &opts)
        })
        .expect("render egui");
    save("egui_weights_plot.png", &image);
    assert!(distinct_colors(&image) > 12, "the plot image looks blank");

    let frame = Arc::new(SceneFrame::from_recording(&rec, Some(1500), &[]));
    let camera = OrbitCamera::fitted(&frame.bounds());
    let image = egui
        .render(&gpu, [320.0, 240.0], 1.0, |ui| {
            let size = ui.available_size();
            render::scene_ui(
                ui,
                egui::Id::unique("scene"),
                size,
                frame.clone(),
                camera,
                render::ScenePaint::EGUI_WGPU,
            );
        })
        .expect("render egui scene");
    save("egui_scene.png", &image);
    let path_pixels = image
        .pixels
        .chunks(4)
        .filter(|p| is_path_color([p[0], p[1], p[2], p[3]]))
        .count();
    assert!(
        path_pixels > 200,
        "the scene callback drew {path_pixels} path pixels"
    );
}

#[test]
fn all_plots_render_offscreen() {
    let Some(gpu) = common::gpu_or_skip() else {
        return;
    };
    let rec = synthetic_recording(30.0, 0.005);
    let ghost = synthetic_recording(25.0, 0.01);
    let opts = PlotOptions {
        ghost: Some(&ghost),
        window_s: Some(20.0),
        cursor_t: Some(25.0),
        w_c2_indices: vec![0, 5, 32],
        ..Default::default()
    };
    let image = render::render_egui_to_image(&gpu, [1200.0, 1400.0], 1.0, |ui| {
        plots::all_plots_ui(ui, &rec, &opts)
    })
    .expect("render");
    save("all_plots.png", &image);
    assert!(distinct_colors(&image) > 20);
}

#[test]
fn full_scene_from_recording_with_ghost() {
    let Some(gpu) = common::gpu_or_skip() else {
        return;
    };
    let rec = synthetic_recording(40.0, 0.01);
    let ghost = synthetic_recording(40.0, 0.02);
    let reference: Vec<[f64; 3]> = rec.samples.iter().map(|s| s.position_ref).collect();
    let upto = 2500;
    let mut ghost_rec = ghost;
    for s in &mut ghost_rec.samples {
        s.position[0] += 0.1;
    }
    let frame = SceneFrame::from_recording(&rec, Some(upto), &reference)
        .with_ghost(&ghost_rec, Some(rec.samples[upto].t));
    let mut camera = OrbitCamera::fitted(&frame.bounds());
    let image = render::render_scene(&gpu, &frame, &camera, 960, 640).expect("render");
    save("scene_full.png", &image);
    // A close-up of the vehicle.
    if let Some(v) = frame.vehicle {
        camera.target = v.position;
        camera.distance = 2.0;
        let image = render::render_scene(&gpu, &frame, &camera, 640, 480).expect("render");
        save("vehicle_closeup.png", &image);
    }
    assert!(!Bounds3::from_points(&frame.flown_path).is_empty());
}

/// The paper's tracking run, rendered as `quadsim screenshot` renders its 3D view: the flown path
/// shows where the camera projects it (in its error colours, or the reference's where the two
/// coincide) and the background is empty elsewhere.
#[test]
fn paper_scenario_screenshot_shows_the_path_where_the_camera_projects_it() {
    use quadsim::scenario::Scenario;
    use quadsim::sim::Simulation;
    let Some(gpu) = common::gpu_or_skip() else {
        return;
    };
    let s = Scenario::builtin("paper-tracking").expect("built-in scenario");
    let mut sim = Simulation::new(&s).expect("scenario");
    sim.run_until(20.0).expect("run");
    let reference = sim.reference_path(0.0, s.run.duration, 2000);
    let mut frame = SceneFrame::from_recording(sim.recording(), None, &reference);
    frame.vehicle = None; // keep the vehicle from hiding path points
    let camera = OrbitCamera::fitted(&frame.bounds());
    let (w, h) = (800u32, 600u32);
    let image = render::render_scene(&gpu, &frame, &camera, w, h).expect("render");
    save("paper_tracking_20s.png", &image);
    let reference_color = quadsim::render::scene::REFERENCE_COLOR;
    let mut on_path = 0;
    let mut checked = 0;
    for i in (0..frame.flown_path.len()).step_by(23) {
        let Some(px) = camera.pixel_from_world(frame.flown_path[i], [w, h]) else {
            continue;
        };
        let (x, y) = (px[0].floor() as i32, px[1].floor() as i32);
        checked += 1;
        let near = (-1i32..=1)
            .flat_map(|dy| (-1i32..=1).map(move |dx| (dx, dy)))
            .any(|(dx, dy)| {
                image
                    .pixel((x + dx) as u32, (y + dy) as u32)
                    .is_some_and(|p| is_path_color(p) || color_distance(p, reference_color) < 40.0)
            });
        on_path += near as usize;
    }
    assert!(checked > 50, "only {checked} path points checked");
    assert!(
        on_path * 10 >= checked * 9,
        "{on_path} of {checked} projected path points show a path colour"
    );
    let bg = frame.style.background;
    for (x, y) in [(3, 3), (w - 4, 3), (w / 5, 2), (3, h / 5)] {
        let p = image.pixel(x, y).expect("inside");
        assert!(
            color_distance(p, bg) < 3.0,
            "({x}, {y}) should be background, is {p:?}"
        );
    }
}

/// The native window's painter (`EguiMeshPainter`, branch-free shader) paints the app's whole
/// layout, 3D view included, like egui_wgpu's painter does.
#[test]
fn mesh_painter_paints_the_app_layout_like_egui_wgpu() {
    use quadsim::app::{QuadsimApp, UiState};
    use quadsim::scenario::Scenario;
    let Some(gpu) = common::gpu_or_skip() else {
        return;
    };
    let scenario = Scenario::builtin("paper-tracking").expect("built-in scenario");
    let mut app = QuadsimApp::new(scenario, UiState::default());
    app.state.run_to(8.0);
    let size = [1280.0, 720.0];
    // Each painter hands the app its way of painting 3D views.
    let mut egui_wgpu = EguiOffscreen::new(&gpu);
    app.set_renderer(egui_wgpu.scene_paint(), "");
    let reference = egui_wgpu
        .render(&gpu, size, 1.0, |ui| app.layout_ui(ui))
        .expect("egui_wgpu render");
    let mut mesh_painter = EguiOffscreen::with_mesh_painter(&gpu);
    app.set_renderer(mesh_painter.scene_paint(), "");
    let mesh = mesh_painter
        .render(&gpu, size, 1.0, |ui| app.layout_ui(ui))
        .expect("mesh painter render");
    save("layout_egui_wgpu.png", &reference);
    save("layout_mesh_painter.png", &mesh);
    assert!(
        distinct_colors(&mesh) > 40,
        "the mesh painter's image looks blank"
    );
    // egui_wgpu filters textures by hand here (its "predictable" mode), the mesh painter with the
    // sampler: glyph edges may differ slightly, nothing else.
    let mut bad = 0;
    for (a, b) in mesh.pixels.chunks(4).zip(reference.pixels.chunks(4)) {
        if (0..3).any(|k| a[k].abs_diff(b[k]) > 40) {
            bad += 1;
        }
    }
    let allowed = mesh.pixels.len() / 4 / 200;
    assert!(
        bad <= allowed,
        "{bad} pixels differ (allowed {allowed}); see {}",
        out_dir().display()
    );
}

/// The native window's damage tracking (`EguiMeshPainter::set_retained`): while the run plays,
/// frame after frame, repainting only what changed gives exactly the picture of a full repaint,
/// and does skip part of the window (the top bar, the tuning panel; the plots between the
/// pixel steps of their time axis).
#[test]
fn repainting_only_what_changed_matches_a_full_repaint_while_the_run_plays() {
    use quadsim::app::{QuadsimApp, UiState};
    use quadsim::scenario::Scenario;
    let Some(gpu) = common::gpu_or_skip() else {
        return;
    };
    let app = || {
        let scenario = Scenario::builtin("paper-tracking").expect("built-in scenario");
        let mut app = QuadsimApp::new(scenario, UiState::default());
        app.set_renderer(quadsim::render::EguiMeshPainter::scene_paint(), "");
        app.state.run_to(8.0);
        app.state.controls.playing = true;
        app
    };
    let (mut full_app, mut retained_app) = (app(), app());
    let mut full = EguiOffscreen::with_mesh_painter(&gpu);
    let mut retained = EguiOffscreen::with_mesh_painter(&gpu);
    retained.set_retained(true, eframe::egui::Color32::BLACK);
    let size = [1280.0, 720.0];
    let mut shares = Vec::new();
    for i in 0..12 {
        let (t, time) = (8.0 + 0.02 * f64::from(i), f64::from(i) / 60.0);
        full_app.state.run_to(t);
        retained_app.state.run_to(t);
        full.frame(&gpu, size, time, |ui| full_app.layout_ui(ui))
            .expect("full frame");
        retained
            .frame(&gpu, size, time, |ui| retained_app.layout_ui(ui))
            .expect("retained frame");
        shares.push(retained.repainted_share());
        let a = full.read_last_frame(&gpu).expect("read back");
        let b = retained.read_last_frame(&gpu).expect("read back");
        let differ = a
            .pixels
            .chunks(4)
            .zip(b.pixels.chunks(4))
            .filter(|(p, q)| p != q)
            .count();
        if differ > 0 {
            save("retained_full.png", &a);
            save("retained_partial.png", &b);
        }
        assert_eq!(
            differ,
            0,
            "frame {i}: {differ} pixels differ from the full repaint (repainted {:.0} %); see {}",
            100.0 * shares[i as usize],
            out_dir().display()
        );
    }
    let least = shares.iter().copied().fold(1.0, f64::min);
    assert!(
        least < 0.7,
        "damage tracking repainted {shares:?} of the window: nothing was skipped"
    );
}
