//! `cargo bench`: the shading dispatch, culled frames, the CPU oracle and
//! EXR writing, on the benchmark scenes of `vkshade bench`
//! (`src/bench/scenes.rs`, the same file).
//!
//! Criterion measures wall time around each call; the GPU cases also
//! print the device time from timestamp queries. Sizes are small so a
//! full run stays within minutes on lavapipe.

#[path = "../src/bench/scenes.rs"]
#[allow(dead_code)] // the bench uses part of what `vkshade bench` does
mod scenes;

use criterion::{Criterion, criterion_group, criterion_main};
use scenes::{BenchCase, BenchKind};
use vkshade::{Context, ContextOptions, Culling, ExrOutput, GpuShader, HeaderInfo, RenderOptions};

fn case(lights: u32, ranged: bool) -> BenchCase {
    BenchCase {
        lights,
        width: 480,
        height: 270,
        kind: BenchKind::Point,
        ranged,
        specular: scenes::BenchSpecular::Phong,
    }
}

fn gpu(c: &mut Criterion) {
    let ctx = Context::new(&ContextOptions::from_env()).expect("a Vulkan device");
    let mut shader = GpuShader::new(&ctx).expect("the shading pipeline");
    let mut group = c.benchmark_group("gpu");
    group.sample_size(10);
    for (name, lights, ranged, culling) in [
        ("shade 256 unranged", 256, false, false),
        ("shade 4096 ranged unculled", 4096, true, false),
        ("shade 4096 ranged culled", 4096, true, true),
        ("shade 65536 ranged culled", 65536, true, true),
    ] {
        let (scene, g) = case(lights, ranged).build().expect("bench scene");
        let options = RenderOptions {
            culling: if culling { Culling::Host } else { Culling::Off },
            ..RenderOptions::default()
        };
        let (_, stats) = shader.render(&scene, &g, &options).expect("render");
        eprintln!(
            "{name}: device {:.2} ms (culling {:.2} ms), {} evaluations",
            stats.device_time_ns as f64 / 1e6,
            stats.cull_time_ns as f64 / 1e6,
            stats.light_evaluations
        );
        group.bench_function(name, |b| {
            b.iter(|| shader.render(&scene, &g, &options).expect("render"))
        });
    }
    group.finish();
}

fn culling(c: &mut Criterion) {
    // Culled 1920x1080 frames: the light grid and the tile lists are built
    // on the host each frame; the stats give their share.
    let ctx = Context::new(&ContextOptions::from_env()).expect("a Vulkan device");
    let mut shader = GpuShader::new(&ctx).expect("the shading pipeline");
    let mut group = c.benchmark_group("culling");
    group.sample_size(10);
    let options = RenderOptions {
        culling: Culling::Host,
        ..RenderOptions::default()
    };
    for lights in [4096, 65_536, 1_048_576] {
        let (scene, g) = BenchCase {
            width: 1920,
            height: 1080,
            ..case(lights, true)
        }
        .build()
        .expect("bench scene");
        let (_, stats) = shader.render(&scene, &g, &options).expect("render");
        eprintln!(
            "culled {lights} 1920x1080: host culling {:.2} ms, device {:.2} ms",
            stats.cull_time_ns as f64 / 1e6,
            stats.device_time_ns as f64 / 1e6,
        );
        group.bench_function(format!("culled frame {lights} 1920x1080"), |b| {
            b.iter(|| shader.render(&scene, &g, &options).expect("render"))
        });
    }
    group.finish();
}

fn oracle(c: &mut Criterion) {
    let (scene, g) = case(64, false).build().expect("bench scene");
    let mut group = c.benchmark_group("oracle");
    group.sample_size(10);
    group.bench_function("oracle 64 unranged 480x270", |b| {
        b.iter(|| vkshade::render_oracle(&scene, &g, false).unwrap())
    });
    group.finish();
}

fn exr(c: &mut Criterion) {
    let (scene, g) = case(16, false).build().expect("bench scene");
    let img = vkshade::render_oracle(&scene, &g, true).unwrap();
    let dir = tempfile::tempdir().expect("a temporary folder");
    let info = HeaderInfo::default();
    let mut group = c.benchmark_group("exr");
    group.sample_size(10);
    group.bench_function("write 480x270 float + aovs", |b| {
        b.iter(|| {
            img.write_exr(
                &dir.path().join("bench.exr"),
                &info,
                &ExrOutput {
                    half: false,
                    ..Default::default()
                },
            )
            .expect("write")
        })
    });
    group.bench_function("write 480x270 half", |b| {
        let mut plain = img.clone();
        plain.aovs = None;
        b.iter(|| {
            plain
                .write_exr(
                    &dir.path().join("bench-half.exr"),
                    &info,
                    &ExrOutput {
                        half: true,
                        ..Default::default()
                    },
                )
                .expect("write")
        })
    });
    group.finish();
}

criterion_group!(benches, gpu, culling, oracle, exr);
criterion_main!(benches);
