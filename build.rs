//! Compiles every `shaders/*.comp` to SPIR-V with glslang (through the
//! `shaderc` crate) into `OUT_DIR`, where `src/gpu/shaders.rs` embeds it.
//!
//! Each shader is compiled twice: optimised for performance (what ships),
//! and unoptimised with debug names (`*.debug.spv`), which the layout tests
//! read to check that every Rust GPU struct matches its GLSL block. The
//! target is Vulkan 1.2 / SPIR-V 1.5, so glslang never emits `LocalSizeId`
//! (a SPIR-V 1.6 / maintenance4 feature).

use std::path::{Path, PathBuf};

fn main() {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap());
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").unwrap());
    let shader_dir = manifest.join("shaders");
    let include_dir = shader_dir.join("inc");
    git_commit(&manifest);
    // Which glslang compiles the shaders: the system's, or built from
    // source (crates/shaderc-link decides). Said once here, and kept for
    // `vkshade --version` and `devices --json`.
    let glslang = vkshade_shaderc_link::GLSLANG;
    println!("cargo:warning=glslang: {glslang}");
    println!("cargo:rustc-env=VKSHADE_GLSLANG={glslang}");
    println!("cargo:rerun-if-changed={}", shader_dir.display());
    println!("cargo:rerun-if-changed={}", include_dir.display());

    for entry in sorted_files(&include_dir) {
        println!("cargo:rerun-if-changed={}", entry.display());
    }

    let compiler = shaderc::Compiler::new().expect("shaderc: could not create a compiler");
    let mut failed = Vec::new();
    for source_path in sorted_files(&shader_dir) {
        if source_path.extension().and_then(|e| e.to_str()) != Some("comp") {
            continue;
        }
        println!("cargo:rerun-if-changed={}", source_path.display());
        let source = std::fs::read_to_string(&source_path)
            .unwrap_or_else(|e| panic!("{}: {e}", source_path.display()));
        let stem = source_path
            .file_stem()
            .unwrap()
            .to_str()
            .unwrap()
            .to_string();
        for (suffix, optimise) in [("spv", true), ("debug.spv", false)] {
            let options = options(&include_dir, optimise);
            match compiler.compile_into_spirv(
                &source,
                shaderc::ShaderKind::Compute,
                &source_path.display().to_string(),
                "main",
                Some(&options),
            ) {
                Ok(artifact) => {
                    if artifact.get_num_warnings() > 0 && optimise {
                        println!(
                            "cargo:warning={}",
                            artifact.get_warning_messages().replace('\n', " | ")
                        );
                    }
                    let out = out_dir.join(format!("{stem}.{suffix}"));
                    std::fs::write(&out, artifact.as_binary_u8())
                        .unwrap_or_else(|e| panic!("{}: {e}", out.display()));
                }
                Err(e) => {
                    // glslang's messages are `file:line: error: ...`.
                    failed.push(e.to_string());
                    break;
                }
            }
        }
    }
    if !failed.is_empty() {
        for message in &failed {
            eprintln!("{message}");
        }
        panic!("GLSL compilation failed:\n{}", failed.join("\n"));
    }
}

/// `VKSHADE_GIT_COMMIT`: the commit this build is from (`git rev-parse
/// --short=12 HEAD`), or `unknown` outside a git checkout (a packaged
/// crate), for `vkshade bench`'s records.
fn git_commit(manifest: &Path) {
    // Rebuilt when HEAD moves: HEAD itself, and the branch it names (a
    // loose ref, or packed-refs). Only files that exist are named, since
    // cargo reruns a build script every time for one that does not.
    if let Some((git_dir, common_dir)) = git_dirs(manifest) {
        let head = git_dir.join("HEAD");
        println!("cargo:rerun-if-changed={}", head.display());
        if let Ok(text) = std::fs::read_to_string(&head) {
            if let Some(reference) = text.trim().strip_prefix("ref: ") {
                let loose = common_dir.join(reference);
                let packed = common_dir.join("packed-refs");
                for file in [loose, packed].iter().filter(|f| f.exists()) {
                    println!("cargo:rerun-if-changed={}", file.display());
                }
            }
        }
    }
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .current_dir(manifest)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=VKSHADE_GIT_COMMIT={commit}");
}

/// The repository's git directory (where HEAD is) and its common
/// directory (where refs are): the same for a clone, apart in a worktree,
/// whose `.git` is a file naming its git directory.
fn git_dirs(manifest: &Path) -> Option<(PathBuf, PathBuf)> {
    let dot_git = manifest.join(".git");
    if dot_git.is_dir() {
        return Some((dot_git.clone(), dot_git));
    }
    let text = std::fs::read_to_string(&dot_git).ok()?;
    let git_dir = manifest.join(text.trim().strip_prefix("gitdir:")?.trim());
    let common_dir = match std::fs::read_to_string(git_dir.join("commondir")) {
        Ok(c) => git_dir.join(c.trim()),
        Err(_) => git_dir.clone(),
    };
    Some((git_dir, common_dir))
}

fn options(include_dir: &Path, optimise: bool) -> shaderc::CompileOptions<'static> {
    let mut o = shaderc::CompileOptions::new().expect("shaderc: could not create options");
    o.set_target_env(
        shaderc::TargetEnv::Vulkan,
        shaderc::EnvVersion::Vulkan1_2 as u32,
    );
    o.set_target_spirv(shaderc::SpirvVersion::V1_5);
    o.set_source_language(shaderc::SourceLanguage::GLSL);
    o.set_warnings_as_errors();
    if optimise {
        o.set_optimization_level(shaderc::OptimizationLevel::Performance);
    } else {
        o.set_optimization_level(shaderc::OptimizationLevel::Zero);
        o.set_generate_debug_info();
    }
    let include_dir = include_dir.to_path_buf();
    o.set_include_callback(move |name, _kind, from, _depth| {
        let path = include_dir.join(name);
        std::fs::read_to_string(&path)
            .map(|content| shaderc::ResolvedInclude {
                resolved_name: path.display().to_string(),
                content,
            })
            .map_err(|e| format!("{from}: cannot include {name:?} from shaders/inc/: {e}"))
    });
    o
}

fn sorted_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.is_file())
            .collect(),
        Err(_) => Vec::new(),
    };
    files.sort();
    files
}
