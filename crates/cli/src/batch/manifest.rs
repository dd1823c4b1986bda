//! Batch manifests: a JSON array of `{"scene": PATH, "output": PATH}`
//! (paths relative to the manifest's folder), or a folder of scene files
//! (`*.json`, in sorted order, each rendered to `NAME.exr` beside it).
//!
//! A frame's index is its position in the whole manifest, never in a
//! shard's part of it, so every shard of a cluster job agrees on it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use vkshade::{Error, Result};

/// One frame of a batch.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameEntry {
    /// The position in the manifest, from 0.
    pub index: usize,
    pub scene: PathBuf,
    pub output: PathBuf,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EntryFile {
    scene: PathBuf,
    output: PathBuf,
}

/// The frames `path` lists: a JSON manifest or a folder of scenes.
pub fn load_manifest(path: &Path) -> Result<Vec<FrameEntry>> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    let frames = if meta.is_dir() {
        from_folder(path)?
    } else {
        from_json(path)?
    };
    check_outputs(path, &frames)?;
    Ok(frames)
}

fn from_json(path: &Path) -> Result<Vec<FrameEntry>> {
    let label = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let entries: Vec<EntryFile> = vkshade::parse_json(&text, &label)?;
    let base = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Ok(entries
        .into_iter()
        .enumerate()
        .map(|(index, e)| FrameEntry {
            index,
            scene: base.join(e.scene),
            output: base.join(e.output),
        })
        .collect())
}

fn from_folder(dir: &Path) -> Result<Vec<FrameEntry>> {
    let mut scenes = Vec::new();
    for item in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let item = item.map_err(|e| Error::io(dir, e))?;
        let path = item.path();
        let is_json = path.extension().is_some_and(|x| x == "json");
        let hidden = item.file_name().to_string_lossy().starts_with('.');
        if is_json && !hidden && path.is_file() {
            scenes.push(path);
        }
    }
    scenes.sort();
    Ok(scenes
        .into_iter()
        .enumerate()
        .map(|(index, scene)| FrameEntry {
            index,
            output: scene.with_extension("exr"),
            scene,
        })
        .collect())
}

/// Two frames writing one file would race, and would make `--skip-existing`
/// skip a frame that was never rendered.
fn check_outputs(manifest: &Path, frames: &[FrameEntry]) -> Result<()> {
    let mut seen: HashMap<&Path, usize> = HashMap::new();
    for f in frames {
        if let Some(first) = seen.insert(&f.output, f.index) {
            return Err(Error::input(
                manifest.display().to_string(),
                format!("[{}].output", f.index),
                format!(
                    "{} is also the output of frame {first}; every frame needs its own output",
                    f.output.display()
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_paths_are_relative_to_the_manifest() {
        let dir = tempfile::tempdir().unwrap();
        let m = dir.path().join("frames.json");
        std::fs::write(
            &m,
            r#"[{"scene": "a.json", "output": "out/a.exr"}, {"scene": "/abs/b.json", "output": "b.exr"}]"#,
        )
        .unwrap();
        let frames = load_manifest(&m).unwrap();
        assert_eq!(frames.len(), 2);
        assert_eq!(frames[0].scene, dir.path().join("a.json"));
        assert_eq!(frames[0].output, dir.path().join("out/a.exr"));
        assert_eq!(frames[1].scene, PathBuf::from("/abs/b.json"));
        assert_eq!(frames[1].index, 1);
    }

    #[test]
    fn a_folder_lists_its_scenes_in_name_order() {
        let dir = tempfile::tempdir().unwrap();
        for name in [
            "f2.json",
            "f10.json",
            "f1.json",
            "notes.txt",
            ".hidden.json",
        ] {
            std::fs::write(dir.path().join(name), "{}").unwrap();
        }
        let frames = load_manifest(dir.path()).unwrap();
        let names: Vec<_> = frames
            .iter()
            .map(|f| f.scene.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["f1.json", "f10.json", "f2.json"]);
        assert_eq!(frames[2].output, dir.path().join("f2.exr"));
    }

    #[test]
    fn bad_manifests_name_the_place() {
        let dir = tempfile::tempdir().unwrap();
        let m = dir.path().join("m.json");
        std::fs::write(
            &m,
            r#"[{"scene": "a.json", "output": "a.exr", "outptu": 1}]"#,
        )
        .unwrap();
        let e = load_manifest(&m).unwrap_err().to_string();
        assert!(
            e.contains("m.json") && e.contains("[0]") && e.contains("outptu"),
            "{e}"
        );

        std::fs::write(
            &m,
            r#"[{"scene": "a.json", "output": "x.exr"}, {"scene": "b.json", "output": "x.exr"}]"#,
        )
        .unwrap();
        let e = load_manifest(&m).unwrap_err().to_string();
        assert!(e.contains("[1].output") && e.contains("frame 0"), "{e}");
    }
}
