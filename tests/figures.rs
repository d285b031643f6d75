//! `quadsim figures` and `quadsim screenshot`: every paper figure is produced and non-trivial;
//! without an adapter the commands say what to install and exit with their own code. The tests
//! that render skip (and say so) on a machine without an adapter unless `QUADSIM_REQUIRE_GPU=1`
//! ([`common::gpu_or_skip`]).
#![cfg(feature = "gui")]

use std::collections::HashSet;
use std::process::Command;

use quadsim::figures::{paper_figures, paper_runs, write_figures};
use quadsim::render::offscreen::read_png;

mod common;

#[test]
fn every_paper_figure_is_written_and_non_trivial() {
    let Some(gpu) = common::gpu_or_skip() else {
        return;
    };
    let runs = paper_runs(|_, _| {}).expect("the paper's runs");
    let dir = std::env::temp_dir().join(format!("quadsim-figures-{}", std::process::id()));
    let written =
        write_figures(&gpu, &runs, &dir, eframe::egui::Theme::Dark, |_, _| {}).expect("figures");
    assert_eq!(written.len(), 14);
    let numbers: Vec<u32> = written.iter().map(|f| f.spec.number).collect();
    assert_eq!(numbers, (3..=16).collect::<Vec<_>>());
    for f in &written {
        let img = read_png(&f.path).expect("a PNG");
        assert!(
            img.width >= 960 && img.height >= 600,
            "{}: {}x{}",
            f.path.display(),
            img.width,
            img.height
        );
        let colours: HashSet<[u8; 4]> = img
            .pixels
            .chunks_exact(4)
            .map(|p| [p[0], p[1], p[2], p[3]])
            .collect();
        assert!(
            colours.len() > 50,
            "{} has only {} colours",
            f.path.display(),
            colours.len()
        );
        // The lower three quarters (the plot or 3D area) must not be plain background.
        let bg = img.pixel(img.width - 2, img.height - 2).expect("pixel");
        let mut differing = 0usize;
        for y in (img.height / 4..img.height).step_by(3) {
            for x in (0..img.width).step_by(3) {
                if img.pixel(x, y).is_some_and(|p| p != bg) {
                    differing += 1;
                }
            }
        }
        assert!(
            differing > 2000,
            "{}: only {differing} non-background pixels",
            f.path.display()
        );
    }
    let index = std::fs::read_to_string(dir.join("index.md")).expect("index");
    for spec in paper_figures() {
        assert!(index.contains(spec.file), "index lacks {}", spec.file);
    }
    assert!(index.contains("W_c1 within 1 %"));
}

#[test]
fn figures_without_an_adapter_name_the_package_and_exit_3() {
    let dir = std::env::temp_dir().join(format!("quadsim-noadapter-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args(["figures", "--quiet", "--out"])
        .arg(&dir)
        // No DX12 on Linux: wgpu finds no adapter, as on a machine without Vulkan drivers.
        .env("WGPU_BACKEND", "dx12")
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("mesa-vulkan-drivers"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!dir.join("fig03-weights.png").exists());
}

#[test]
fn screenshot_without_an_adapter_names_the_package_and_exits_3() {
    let out_png =
        std::env::temp_dir().join(format!("quadsim-noadapter-{}.png", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args(["screenshot", "--out"])
        .arg(&out_png)
        .env("WGPU_BACKEND", "dx12")
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("mesa-vulkan-drivers"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out_png.exists());
}

/// Without `XDG_RUNTIME_DIR` (CI runners, containers) Mesa's Vulkan device-select layer used to
/// make libwayland print "error: XDG_RUNTIME_DIR is invalid or not set" on every adapter request:
/// a headless render prints nothing on stderr but its own lines.
#[test]
fn a_headless_render_without_a_runtime_dir_prints_no_false_errors() {
    if common::gpu_or_skip().is_none() {
        return;
    }
    let out_png = std::env::temp_dir().join(format!("quadsim-no-xdg-{}.png", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args([
            "screenshot",
            "paper-tracking",
            "--at",
            "0.5",
            "--size",
            "320x200",
            "--out",
        ])
        .arg(&out_png)
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("NODEVICE_SELECT")
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(out_png.exists());
    let _ = std::fs::remove_file(&out_png);
    assert!(
        !err.contains("XDG_RUNTIME_DIR") && !err.lines().any(|l| l.starts_with("error")),
        "stderr: {err}"
    );
}

#[test]
fn screenshot_command_writes_the_app_layout_and_single_views() {
    // The command finds the adapter the same way (and `WGPU_BACKEND` reaches it too).
    if common::gpu_or_skip().is_none() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("quadsim-screenshot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    for view in ["all", "3d", "weights"] {
        let out = dir.join(format!("{view}.png"));
        let result = Command::new(env!("CARGO_BIN_EXE_quadsim"))
            .args([
                "screenshot",
                "paper-tracking",
                "--at",
                "3",
                "--size",
                "640x400",
                "--view",
                view,
                "--out",
            ])
            .arg(&out)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(0), "{view}: {err}");
        let img = read_png(&out).expect("a PNG");
        assert!(
            img.width >= 640 && img.height >= 400,
            "{view}: {}x{}",
            img.width,
            img.height
        );
        let colours: HashSet<[u8; 4]> = img
            .pixels
            .chunks_exact(4)
            .map(|p| [p[0], p[1], p[2], p[3]])
            .collect();
        assert!(colours.len() > 50, "{view}: only {} colours", colours.len());
    }
}

/// The mean luminance (0-255, Rec. 601 weights on the sRGB values) of `img`'s pixels, and the
/// share of its pixels darker than 100.
fn luminance(img: &quadsim::render::RgbaImage) -> (f64, f64) {
    let lum: Vec<f64> = img
        .pixels
        .chunks_exact(4)
        .map(|p| 0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2]))
        .collect();
    let n = lum.len().max(1) as f64;
    (
        lum.iter().sum::<f64>() / n,
        lum.iter().filter(|&&l| l < 100.0).count() as f64 / n,
    )
}

#[test]
fn light_figures_are_dark_lines_and_text_on_white() {
    use eframe::egui;
    use quadsim::figures::{FIGURE_SIZE, FigureKind, FigureRun, figure_ui};
    use quadsim::render::EguiOffscreen;
    let Some(gpu) = common::gpu_or_skip() else {
        return;
    };
    let scenario = quadsim::scenario::Scenario::builtin("paper-tracking").expect("built-in");
    let mut sim = quadsim::sim::Simulation::new(&scenario).expect("starts");
    sim.run_until(4.0).expect("runs");
    let run = FigureRun {
        name: scenario.name.clone(),
        recording: sim.recording().clone(),
        metrics: sim.metrics(),
        reference_path: sim.reference_path(0.0, scenario.run.duration, 500),
        riccati_w_c1: sim.riccati_w_c1(),
    };
    let specs: Vec<_> = paper_figures()
        .into_iter()
        .filter(|f| matches!(f.kind, FigureKind::PositionErrors | FigureKind::Path3d))
        .filter(|f| f.run == "tracking")
        .collect();
    assert_eq!(specs.len(), 2);
    for spec in &specs {
        let render = |theme| {
            let mut offscreen = EguiOffscreen::new(&gpu);
            offscreen.context().set_theme(theme);
            let paint = offscreen.scene_paint();
            offscreen
                .render(&gpu, FIGURE_SIZE, 1.0, |ui| {
                    figure_ui(ui, spec, &run, paint)
                })
                .expect("renders")
        };
        let (dark_mean, _) = luminance(&render(egui::Theme::Dark));
        let (light_mean, light_ink) = luminance(&render(egui::Theme::Light));
        assert!(
            dark_mean < 70.0,
            "{}: dark theme mean {dark_mean}",
            spec.file
        );
        // White paper (panels, the plot and the 3D view's background) with dark ink on it.
        assert!(
            light_mean > 215.0,
            "{}: light theme mean {light_mean}",
            spec.file
        );
        assert!(
            light_ink > 0.002,
            "{}: only {:.4} of the pixels are dark (text, axes, lines)",
            spec.file,
            light_ink
        );
    }
}

#[test]
fn screenshot_theme_light_paints_panels_and_3d_view_light() {
    if common::gpu_or_skip().is_none() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("quadsim-theme-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let shot = |view: &str, theme: &str| {
        let out = dir.join(format!("{view}-{theme}.png"));
        let result = Command::new(env!("CARGO_BIN_EXE_quadsim"))
            .args([
                "screenshot",
                "paper-tracking",
                "--at",
                "3",
                "--size",
                "640x400",
            ])
            .args(["--view", view, "--theme", theme, "--out"])
            .arg(&out)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(0), "{view} {theme}: {err}");
        read_png(&out).expect("a PNG")
    };
    let (dark, _) = luminance(&shot("all", "dark"));
    let (light, ink) = luminance(&shot("all", "light"));
    assert!(dark < 70.0 && light > 200.0, "dark {dark}, light {light}");
    assert!(ink > 0.005, "light layout: {ink} of its pixels dark");
    // The 3D view's own background (its bottom-left corner: grid and paths are elsewhere) is the
    // light scene style's clear colour, with dark lines (axes, paths) on it.
    let view = shot("3d", "light");
    let bg = quadsim::render::SceneStyle::default().light().background;
    let corner = view.pixel(2, view.height - 3).expect("pixel");
    for c in 0..3 {
        let want = (bg[c] * 255.0).round();
        assert!(
            (f64::from(corner[c]) - f64::from(want)).abs() <= 2.0,
            "corner {corner:?}, light background {bg:?}"
        );
    }
    let (_, line_ink) = luminance(&view);
    assert!(line_ink > 0.001, "the light 3D view has no dark lines");
    let _ = std::fs::remove_dir_all(&dir);
}
