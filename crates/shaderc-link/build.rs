//! Decides how glslang is linked into whatever uses `shaderc-sys` (see the
//! crate's documentation), checks that it links and works, and says which
//! it chose in `VKSHADE_GLSLANG`.
//!
//! The search below mirrors `shaderc-sys` 0.10's own (`build/build.rs`):
//! `SHADERC_LIB_DIR`, then `VULKAN_SDK/lib`, then pkg-config's `shaderc`,
//! then the platform's library folder; there a `libshaderc_combined.a` is
//! taken before a shared `libshaderc` (the `prefer-static-linking`
//! feature), and where neither is found `shaderc-sys` builds from source.
//! Setting `SHADERC_LIB_DIR` to an empty folder therefore hides the
//! system's libraries from both crates: that is how CI tests the source
//! path.

use std::path::{Path, PathBuf};
use std::process::Command;

/// glslang's archives in link order (a library before those it needs), as
/// glslang's and SPIRV-Tools' pkg-config files list them. glslang 11-15
/// split itself differently: the optional ones are linked where present.
const GLSLANG_ARCHIVES: &[(&str, bool)] = &[
    ("SPIRV", true),
    ("glslang", true),
    ("MachineIndependent", false),
    ("OSDependent", false),
    ("HLSL", false),
    ("OGLCompiler", false),
    ("GenericCodeGen", false),
    ("glslang-default-resource-limits", false),
    ("SPIRV-Tools-opt", true),
    ("SPIRV-Tools", true),
];

/// What to install where the system's shaderc is incomplete.
const PACKAGES: &str =
    "on Debian and Ubuntu: apt-get install libshaderc-dev glslang-dev spirv-tools";

fn main() {
    for var in ["SHADERC_LIB_DIR", "VULKAN_SDK", "PKG_CONFIG_PATH", "CXX"] {
        println!("cargo:rerun-if-env-changed={var}");
    }
    println!("cargo:rerun-if-changed=build.rs");
    let path = choose();
    println!("cargo:rustc-env=VKSHADE_GLSLANG={path}");
}

fn choose() -> String {
    if std::env::var_os("CARGO_FEATURE_BUILD_FROM_SOURCE").is_some() {
        return "source (the build-from-source feature)".into();
    }
    if std::env::var_os("DOCS_RS").is_some() {
        return "none (docs.rs)".into();
    }
    let target_os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if target_os != "linux" && target_os != "macos" {
        return format!("as shaderc-sys finds it (no system search on {target_os})");
    }
    let Some(dir) = search_dir(&target_os) else {
        return "source (no shaderc library on this system)".into();
    };
    let combined = dir.join("libshaderc_combined.a");
    let shared = ["libshaderc.so", "libshaderc_shared.so", "libshaderc.dylib"]
        .iter()
        .map(|name| dir.join(name))
        .find(|p| p.exists());

    if combined.exists() {
        if archive_has_member(&combined, "ShaderLang") {
            // The Vulkan SDK's: shaderc, glslang and SPIRV-Tools in one.
            probe(std::slice::from_ref(&dir), &["shaderc_combined"]);
            return format!("system (a complete {})", combined.display());
        }
        let mut libs = vec!["shaderc_combined"];
        let mut dirs = vec![dir.clone()];
        let mut missing = Vec::new();
        for (name, required) in GLSLANG_ARCHIVES {
            match find_archive(&dir, name) {
                Some(found) => {
                    if !dirs.contains(&found) {
                        dirs.push(found);
                    }
                    libs.push(name);
                }
                None if *required => missing.push(format!("lib{name}.a")),
                None => {}
            }
        }
        if !missing.is_empty() {
            fail(&format!(
                "{} holds shaderc alone, and glslang's and SPIRV-Tools' static libraries \
                 ({}) are not installed beside it",
                combined.display(),
                missing.join(", ")
            ));
        }
        probe(&dirs, &libs);
        // shaderc_combined again, first, so that glslang's archives follow
        // it on the link line whatever order the crates are linked in.
        for dir in &dirs {
            println!("cargo:rustc-link-search=native={}", dir.display());
        }
        for lib in &libs {
            println!("cargo:rustc-link-lib=static={lib}");
        }
        println!("cargo:rustc-link-lib=dylib={}", cxx_runtime(&target_os));
        return format!(
            "system ({} with glslang and SPIRV-Tools from {})",
            combined.display(),
            dir.display()
        );
    }
    if let Some(shared) = shared {
        probe(std::slice::from_ref(&dir), &["shaderc"]);
        return format!("system ({})", shared.display());
    }
    "source (no shaderc library in the searched folder)".into()
}

/// The folder `shaderc-sys` will search, found the way it finds it.
fn search_dir(target_os: &str) -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("SHADERC_LIB_DIR") {
        // shaderc-sys builds from source where this does not resolve.
        return std::fs::canonicalize(dir).ok();
    }
    if let Some(sdk) = std::env::var_os("VULKAN_SDK") {
        return std::fs::canonicalize(Path::new(&sdk).join("lib")).ok();
    }
    if let Ok(lib) = pkg_config::Config::new()
        .cargo_metadata(false)
        .env_metadata(false)
        .probe("shaderc")
    {
        if let Some(dir) = lib.link_paths.first() {
            return std::fs::canonicalize(dir).ok();
        }
    }
    let candidates: Vec<String> = if target_os == "macos" {
        vec!["/usr/local/lib/".into()]
    } else {
        let arch = std::env::var("CARGO_CFG_TARGET_ARCH").unwrap_or_default();
        let debian_arch = if arch == "x86" { "i386" } else { &arch };
        let debian = format!("/usr/lib/{debian_arch}-linux-gnu/");
        if Path::new(&debian).exists() {
            vec![debian]
        } else if arch == "x86_64" && Path::new("/usr/lib64/").exists() {
            vec!["/usr/lib64/".into()]
        } else {
            vec!["/usr/lib/".into()]
        }
    };
    candidates
        .into_iter()
        .find_map(|c| std::fs::canonicalize(c).ok())
}

/// `lib{name}.a` beside shaderc, or where pkg-config puts glslang and
/// SPIRV-Tools.
fn find_archive(dir: &Path, name: &str) -> Option<PathBuf> {
    let file = format!("lib{name}.a");
    if dir.join(&file).exists() {
        return Some(dir.to_path_buf());
    }
    ["glslang", "SPIRV-Tools"].iter().find_map(|package| {
        let lib = pkg_config::Config::new()
            .cargo_metadata(false)
            .env_metadata(false)
            .probe(package)
            .ok()?;
        lib.link_paths.into_iter().find(|p| p.join(&file).exists())
    })
}

/// Whether an `ar` archive has a member whose name contains `needle`
/// (GNU and BSD member names, and GNU's long-name table, are all read as
/// raw bytes, which is enough to find an object's name).
fn archive_has_member(archive: &Path, needle: &str) -> bool {
    let Ok(bytes) = std::fs::read(archive) else {
        return false;
    };
    if !bytes.starts_with(b"!<arch>\n") {
        return false;
    }
    let needle = needle.as_bytes();
    let mut at = 8;
    while at + 60 <= bytes.len() {
        let header = &bytes[at..at + 60];
        let size: usize = std::str::from_utf8(&header[48..58])
            .ok()
            .and_then(|s| s.trim().parse().ok())
            .unwrap_or(0);
        let name = &header[0..16];
        let body_start = at + 60;
        let body_end = (body_start + size).min(bytes.len());
        // "//" is GNU's long-name table; "#1/" puts a BSD long name in the body.
        let names: &[u8] = if name.starts_with(b"// ") || name.starts_with(b"#1/") {
            &bytes[body_start..body_end]
        } else {
            name
        };
        if names.windows(needle.len()).any(|w| w == needle) {
            return true;
        }
        at = body_start + size + (size & 1);
    }
    false
}

/// Links a small program against `libs` in `dirs` and runs it: it must
/// compile and optimise a compute shader, as vkshade's build does.
fn probe(dirs: &[PathBuf], libs: &[&str]) {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let source = out.join("shaderc_probe.cpp");
    let exe = out.join("shaderc_probe");
    std::fs::write(&source, PROBE).unwrap_or_else(|e| fail(&format!("{}: {e}", source.display())));
    let compiler = cc::Build::new()
        .cpp(true)
        .cargo_metadata(false)
        .cargo_warnings(false)
        .opt_level(0)
        .get_compiler();
    let mut command = compiler.to_command();
    command.arg(&source).arg("-o").arg(&exe);
    for dir in dirs {
        command.arg(format!("-L{}", dir.display()));
    }
    // The archives as rustc links them: static, even where a shared
    // library of the same name is beside them.
    let linux = std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux");
    if linux && libs != ["shaderc"] {
        command.arg("-Wl,-Bstatic");
    }
    for lib in libs {
        command.arg(format!("-l{lib}"));
    }
    if linux && libs != ["shaderc"] {
        command.arg("-Wl,-Bdynamic");
    }
    command.arg("-lpthread");
    let link = command.output().unwrap_or_else(|e| {
        fail(&format!(
            "cannot run the C++ compiler to check shaderc: {e}"
        ))
    });
    if !link.status.success() {
        let stderr = String::from_utf8_lossy(&link.stderr);
        let first: Vec<&str> = stderr.lines().take(3).collect();
        fail(&format!(
            "the system's shaderc in {} does not link (-l{}): {}",
            dirs[0].display(),
            libs.join(" -l"),
            first.join(" | ")
        ));
    }
    let run = Command::new(&exe)
        .output()
        .unwrap_or_else(|e| fail(&format!("{}: {e}", exe.display())));
    if !run.status.success() {
        fail(&format!(
            "the system's shaderc in {} links but cannot compile a shader: {}",
            dirs[0].display(),
            String::from_utf8_lossy(&run.stderr).trim()
        ));
    }
}

fn cxx_runtime(target_os: &str) -> &'static str {
    if target_os == "macos" {
        "c++"
    } else {
        "stdc++"
    }
}

fn fail(why: &str) -> ! {
    eprintln!(
        "error: vkshade cannot use the system's shader compiler: {why}.\n\
         Install the packages ({PACKAGES}), or build glslang from source with \
         `--features build-from-source` (about 13 minutes on two cores)."
    );
    std::process::exit(1);
}

/// shaderc's C API, declared here so that the check needs no header.
const PROBE: &str = r##"
#include <cstdio>
#include <cstring>
extern "C" {
typedef struct shaderc_compiler* shaderc_compiler_t;
typedef struct shaderc_compile_options* shaderc_compile_options_t;
typedef struct shaderc_compilation_result* shaderc_compilation_result_t;
shaderc_compiler_t shaderc_compiler_initialize(void);
void shaderc_compiler_release(shaderc_compiler_t);
shaderc_compile_options_t shaderc_compile_options_initialize(void);
void shaderc_compile_options_set_optimization_level(shaderc_compile_options_t, int);
void shaderc_compile_options_release(shaderc_compile_options_t);
shaderc_compilation_result_t shaderc_compile_into_spv(
    shaderc_compiler_t, const char*, size_t, int, const char*, const char*,
    shaderc_compile_options_t);
size_t shaderc_result_get_length(const shaderc_compilation_result_t);
int shaderc_result_get_compilation_status(const shaderc_compilation_result_t);
const char* shaderc_result_get_error_message(const shaderc_compilation_result_t);
void shaderc_result_release(shaderc_compilation_result_t);
}
int main() {
    const char* src = "#version 450\nlayout(local_size_x = 8) in;\n"
        "layout(std430, binding = 0) buffer B { float v[]; };\n"
        "void main() { v[gl_GlobalInvocationID.x] *= 2.0; }\n";
    shaderc_compiler_t compiler = shaderc_compiler_initialize();
    shaderc_compile_options_t options = shaderc_compile_options_initialize();
    shaderc_compile_options_set_optimization_level(options, 2 /* performance */);
    shaderc_compilation_result_t result = shaderc_compile_into_spv(
        compiler, src, std::strlen(src), 2 /* compute */, "probe.comp", "main", options);
    int ok = shaderc_result_get_compilation_status(result) == 0 && shaderc_result_get_length(result) > 0;
    if (!ok) std::fprintf(stderr, "%s\n", shaderc_result_get_error_message(result));
    shaderc_result_release(result);
    shaderc_compile_options_release(options);
    shaderc_compiler_release(compiler);
    return ok ? 0 : 1;
}
"##;
