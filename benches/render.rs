//! Offscreen render of a 1280x720 frame with the full 40 s helix (reference, flown path coloured
//! by error, ghost, vehicle): `cargo bench --bench render`. Prints ms/frame (render + readback).
//! Needs a graphics adapter (software Vulkan: `apt-get install mesa-vulkan-drivers`).

use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use quadsim::render::{GpuContext, OffscreenScene, OrbitCamera, SceneFrame};
use quadsim::telemetry::{Recording, Sample};

fn helix_recording(dt: f64) -> Recording {
    let n = (40.0 / dt) as usize + 1;
    Recording {
        samples: (0..n)
            .map(|i| {
                let t = i as f64 * dt;
                let p = [0.5 * (0.5 * t).cos(), 0.5 * (0.5 * t).sin(), 0.05 * t + 0.5];
                Sample {
                    t,
                    position: [p[0] + 0.02 * (3.0 * t).sin(), p[1], p[2]],
                    position_ref: p,
                    attitude: [0.05 * t.sin(), 0.04 * t.cos(), 0.5 * t],
                    e1: [0.02 * (3.0 * t).sin(), 0.0, 0.0, 0.0, 0.0, 0.0],
                    d_p: [0.3, 0.2, 0.0],
                    pwm: [0.5, 0.55, 0.5, 0.45],
                    ..Default::default()
                }
            })
            .collect(),
    }
}

fn bench(c: &mut Criterion) {
    let gpu = match GpuContext::new() {
        Ok(gpu) => gpu,
        Err(e) => panic!("the render benchmark needs a graphics adapter: {e}"),
    };
    // 1 ms steps: 40 001 samples per run, decimated by the frame builder.
    let rec = helix_recording(1e-3);
    let ghost = helix_recording(2e-3);
    let frame = SceneFrame::from_recording(&rec, None, &[]).with_ghost(&ghost, None);
    let camera = OrbitCamera::fitted(&frame.bounds());
    let (w, h) = (1280, 720);
    // The default (the adapter's policy: no MSAA on a software rasteriser), then 4x MSAA, timed in
    // the same run so that their ratio is meaningful; a plain timing that does not depend on
    // criterion's output format.
    let mut scene = OffscreenScene::new(&gpu);
    for mut s in [
        OffscreenScene::new(&gpu),
        OffscreenScene::with_sample_count(&gpu, 4),
    ] {
        // Warm-up.
        if let Err(e) = s.render(&gpu, &frame, &camera, w, h) {
            panic!("render failed: {e}");
        }
        let n = 20;
        let start = Instant::now();
        for _ in 0..n {
            if let Err(e) = s.render(&gpu, &frame, &camera, w, h) {
                panic!("render failed: {e}");
            }
        }
        let ms = start.elapsed().as_secs_f64() * 1e3 / f64::from(n);
        println!(
            "render 1280x720, 40 s helix (+ghost), {} MSAA x{}: {ms:.1} ms/frame (incl. readback)",
            gpu.adapter_summary(),
            s.sample_count()
        );
    }
    if let Err(e) = scene.render(&gpu, &frame, &camera, w, h) {
        panic!("render failed: {e}");
    }
    c.bench_function("render_1280x720_helix", |b| {
        b.iter(|| scene.render(&gpu, &frame, &camera, w, h))
    });
    c.bench_function("frame_from_recording_40k_samples", |b| {
        b.iter(|| SceneFrame::from_recording(&rec, Some(30_000), &[]))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
