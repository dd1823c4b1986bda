//! The example scenes in `examples/`: each loads, and shades on the GPU as
//! the oracle does (procedural ones at a reduced size); the README shows
//! pictures that exist. (That the Blender-style G-buffer is what `vkshade
//! gbuffer` makes is checked through the command line, in
//! crates/cli/tests/examples.rs.)

mod common;

use std::path::{Path, PathBuf};

use common::*;
use vkshade::{GBufferSource, Scene};

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples")
}

/// Every scene file in `examples/` and its subfolders.
fn example_scenes() -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut folders = vec![examples()];
    while let Some(dir) = folders.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                folders.push(path);
            } else if path.extension().is_some_and(|e| e == "json") {
                found.push(path);
            }
        }
    }
    found.sort();
    found
}

#[test]
fn every_example_matches_the_oracle() {
    let scenes = example_scenes();
    assert!(scenes.len() >= 4, "{scenes:?}");
    for path in scenes {
        let mut s = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        if let GBufferSource::Procedural(p) = &mut s.gbuffer {
            let (w, h) = (p.width, p.height);
            p.width = w.min(160);
            p.height = (h * p.width / w).max(1);
        }
        let name = path.strip_prefix(examples()).unwrap().display().to_string();
        assert_gpu_matches_oracle(&name.replace('/', "-"), &s);
    }
}

#[test]
fn the_many_light_example_uses_light_sets_and_sees_many_lights_per_pixel() {
    let file = std::fs::read_to_string(examples().join("many-lights.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&file).unwrap();
    assert!(!json["light_sets"].as_array().unwrap().is_empty());
    let mut s = Scene::load(&examples().join("many-lights.json")).unwrap();
    assert!(s.lights.len() >= 1000, "{} lights", s.lights.len());
    if let GBufferSource::Procedural(p) = &mut s.gbuffer {
        (p.width, p.height) = (96, 54);
    }
    let g = gbuffer_of(&s);
    let img = vkshade::render_oracle(&s, &g, true).unwrap();
    let counts = &img.aovs.unwrap().lightcount;
    assert!(counts.iter().copied().max().unwrap() >= 10);
}

#[test]
fn the_readme_shows_each_example_and_its_pictures_exist() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let mut pictures = 0;
    for (i, _) in readme.match_indices("](examples/") {
        let rest = &readme[i + 2..];
        let link = &rest[..rest.find(')').unwrap()];
        assert!(root.join(link).exists(), "README links to missing {link}");
        pictures += usize::from(link.ends_with(".png"));
    }
    assert!(pictures >= 4, "{pictures} example pictures in the README");
    for scene in example_scenes() {
        let rel = scene.strip_prefix(root).unwrap().display().to_string();
        assert!(readme.contains(&rel), "the README does not show {rel}");
    }
}

/// `cargo test` builds the examples beside the test binaries
/// (`target/<profile>/examples/`); the relight program must run there,
/// match the oracle and write its two files.
#[test]
fn the_relight_example_runs_and_matches_the_oracle() {
    let deps = std::env::current_exe().unwrap();
    let binary = deps
        .parent()
        .and_then(Path::parent)
        .unwrap()
        .join("examples")
        .join(format!("relight{}", std::env::consts::EXE_SUFFIX));
    assert!(
        binary.exists(),
        "{} is missing: `cargo test` builds it, `cargo test --test examples` alone does not",
        binary.display()
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("relit.exr");
    let o = std::process::Command::new(&binary)
        .arg(examples().join("blender/gbuffer.exr"))
        .arg(&out)
        .env("VKSHADE_VALIDATION", "1")
        .output()
        .unwrap();
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let (stdout, _) = text(&o);
    assert!(stdout.contains("lit by 25 lights"), "{stdout}");
    assert!(stdout.contains(": match"), "{stdout}");
    let image = vkshade::Rendered::read_exr(&out).unwrap();
    let gbuffer =
        vkshade::GBuffer::read_exr(&examples().join("blender/gbuffer.exr"), Some("ViewLayer"))
            .unwrap();
    assert_eq!((image.width, image.height), (gbuffer.width, gbuffer.height));
    assert!(peak(&image) > 0.05, "the ring lights the scene");
    assert!(dir.path().join("relit.png").exists());
}

/// The cluster recipes the docs show: the Slurm script is what
/// tests/slurm.rs submits; the Kubernetes Job is checked for what
/// `--shard auto` relies on (JOB_COMPLETION_INDEX comes with
/// `completionMode: Indexed`, the count must equal `completions`).
#[test]
fn the_cluster_recipes_give_vkshade_what_it_reads() {
    let slurm = std::fs::read_to_string(examples().join("slurm/frames.sbatch")).unwrap();
    for needed in [
        "#SBATCH --array=",
        "#SBATCH --requeue",
        "#SBATCH --open-mode=append",
        "--shard auto --skip-existing",
    ] {
        assert!(slurm.contains(needed), "frames.sbatch lacks {needed:?}");
    }
    let k8s = std::fs::read_to_string(examples().join("kubernetes/indexed-job.yaml")).unwrap();
    let value = |key: &str| -> String {
        let line = k8s
            .lines()
            .find(|l| l.trim_start().starts_with(key))
            .unwrap_or_else(|| panic!("indexed-job.yaml has no {key}"));
        line.split_once(':')
            .unwrap()
            .1
            .trim()
            .trim_matches('"')
            .to_string()
    };
    assert_eq!(value("completionMode:"), "Indexed");
    let completions = value("completions:");
    let count_line = k8s
        .lines()
        .position(|l| l.contains("name: VKSHADE_SHARD_COUNT"))
        .expect("VKSHADE_SHARD_COUNT is set");
    let count = k8s.lines().nth(count_line + 1).unwrap();
    assert_eq!(
        count.split_once(':').unwrap().1.trim().trim_matches('"'),
        completions,
        "VKSHADE_SHARD_COUNT equals completions"
    );
    let args = value("args:");
    for needed in [r#""--shard", "auto""#, r#""--skip-existing""#] {
        assert!(args.contains(needed), "{args}");
    }
    let readme = std::fs::read_to_string(examples().join("../README.md")).unwrap();
    for recipe in [
        "examples/slurm/frames.sbatch",
        "examples/kubernetes/indexed-job.yaml",
    ] {
        assert!(readme.contains(recipe), "the README shows {recipe}");
    }
}
