//! The build-time half of vkshade's shader compiler: which glslang its
//! build script links, and the link lines that make the system's packages
//! usable.
//!
//! `shaderc-sys` (the `shaderc` crate's bindings) either finds a
//! `libshaderc_combined.a` on the system or compiles shaderc, glslang and
//! SPIRV-Tools from source, which takes a quarter of an hour on two cores.
//! Debian's and Ubuntu's `libshaderc_combined.a` holds shaderc's own
//! objects only: glslang and SPIRV-Tools are separate static archives (the
//! `glslang-dev` and `spirv-tools` packages), and `shaderc-sys` does not
//! link them. This crate's build script finds the library `shaderc-sys`
//! will pick, by the same search, and
//!
//! * where it is complete (the Vulkan SDK's), adds nothing;
//! * where it is shaderc alone, adds the glslang and SPIRV-Tools archives
//!   beside it, after checking that a small program linked from them
//!   compiles a shader; where they are missing or do not link, stops the
//!   build at once with one message naming the packages to install and
//!   the `build-from-source` feature, rather than letting a link error of
//!   hundreds of undefined symbols reach the user;
//! * where there is none, adds nothing: `shaderc-sys` builds it from
//!   source by itself.
//!
//! A crate links these lines only where it refers to this crate, so a
//! build script that uses `shaderc` refers to [`GLSLANG`] (and can print
//! it).

/// Which glslang the build links, and why, in a few words: `system
/// (…)`, or `source (…)`.
pub const GLSLANG: &str = env!("VKSHADE_GLSLANG");
