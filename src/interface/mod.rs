//! The data that crosses to the GPU, defined once, in `table.rs`: this
//! module expands the table into the `#[repr(C)]` structs (`bytemuck`'s
//! `Pod`, std430 layout with explicit padding) and the constants, and
//! `build.rs` expands the same table into the GLSL every shader includes
//! (`types.glsl`: the structs, the constants and the `SPEC_*` ids of the
//! specialization constants). A field or constant is written once.
//!
//! What is checked rather than derived, by `gpu::types`'s tests on the
//! compiled SPIR-V: that glslang lays each struct out at the offsets and
//! array stride `repr(C)` gives it, and that `shade.comp`'s specialization
//! constants carry the ids named here. The module sits below every other
//! (it imports nothing of the crate), so that the G-buffer and spectral
//! code can take their constants from it too.

/// The Rust type of a GLSL field type in the table.
macro_rules! gpu_type {
    (vec3) => {
        [f32; 3]
    };
    (float) => {
        f32
    };
    (uint) => {
        u32
    };
}

/// Expands the table into items: see `table.rs`.
macro_rules! gpu_interface {
    (
        constants { $( $(#[doc = $cdoc:literal])* $cname:ident = $cval:literal; )* }
        floats { $( $(#[doc = $fdoc:literal])* $fname:ident = $fval:literal; )* }
        matrices { $( $(#[doc = $mdoc:literal])* $mname:ident = [$([$($m:literal),* $(,)?]),* $(,)?]; )* }
        specialization { $( $(#[doc = $sdoc:literal])* $sname:ident = $sval:literal; )* }
        structs { $(
            $(#[doc = $tdoc:literal])*
            struct $ty:ident { $( $(#[doc = $fielddoc:literal])* $field:ident : $fty:ident ),* $(,)? }
        )* }
    ) => {
        $( $(#[doc = $cdoc])* pub const $cname: u32 = $cval; )*
        $( $(#[doc = $fdoc])* pub const $fname: f32 = $fval; )*
        $( $(#[doc = $mdoc])* pub const $mname: [[f64; 3]; 3] = [$([$($m),*]),*]; )*
        $( $(#[doc = $sdoc])* pub const $sname: u32 = $sval; )*
        $(
            $(#[doc = $tdoc])*
            #[repr(C)]
            #[derive(Debug, Clone, Copy, PartialEq, Default, bytemuck::Pod, bytemuck::Zeroable)]
            pub struct $ty { $( $(#[doc = $fielddoc])* pub $field: gpu_type!($fty), )* }
        )*

        /// Every struct: its name, size, and each field's name and offset
        /// (what the layout test holds glslang's layout to).
        #[cfg(test)]
        pub const STRUCTS: &[(&str, usize, &[(&str, usize)])] = &[$(
            (
                stringify!($ty),
                std::mem::size_of::<$ty>(),
                &[$((stringify!($field), std::mem::offset_of!($ty, $field))),*],
            )
        ),*];

        /// Every specialization constant's name and id.
        #[cfg(test)]
        pub const SPECIALIZATION: &[(&str, u32)] = &[$((stringify!($sname), $sval)),*];
    };
}

include!("table.rs");
