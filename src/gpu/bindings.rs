//! Each pipeline's bindings, declared once.
//!
//! A table is a struct with one field per binding of set 0, in binding
//! order, named as the shader names it: a texel buffer by its variable, a
//! storage buffer by its block's one member. The pipeline's layout comes
//! from the table's [`Kind`]s and the descriptor writes from its fields, so
//! the order is written down in one place on the Rust side, and a unit test
//! reads each shader's debug SPIR-V and checks every name, binding number
//! and kind against the table.

use ash::vk;

use super::buffer::{DeviceBuffer, TexelBuffer, TexelView};
use crate::error::Result;

/// A binding's descriptor type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A storage buffer (`buffer Block { … }`).
    Storage,
    /// A uniform texel buffer (`samplerBuffer`, `usamplerBuffer`).
    Texels,
}

impl Kind {
    pub(super) fn descriptor_type(self) -> vk::DescriptorType {
        match self {
            Kind::Storage => vk::DescriptorType::STORAGE_BUFFER,
            Kind::Texels => vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
        }
    }
}

/// What a binding points at.
#[derive(Debug, Clone, Copy)]
pub enum Binding {
    /// A whole storage buffer.
    Storage(vk::Buffer, u64),
    /// A uniform texel buffer, through its view.
    Texels(vk::BufferView),
}

impl Binding {
    pub(super) fn kind(&self) -> Kind {
        match self {
            Binding::Storage(..) => Kind::Storage,
            Binding::Texels(_) => Kind::Texels,
        }
    }

    pub(super) fn storage(b: &DeviceBuffer) -> Binding {
        Binding::Storage(b.device.raw, b.size())
    }

    pub(super) fn texels(t: &TexelBuffer) -> Result<Binding> {
        Ok(Binding::Texels(t.view()?))
    }

    pub(super) fn view(v: &TexelView) -> Binding {
        Binding::Texels(v.raw)
    }
}

/// A pipeline's bindings, declared once (see the module's docs).
pub trait Table {
    /// Each binding's name and kind, in binding order.
    const DECLARED: &'static [(&'static str, Kind)];
    /// The targets, in binding order.
    fn targets(&self) -> Vec<Binding>;
}

/// Declares a binding table: `NAME { field: Kind, … }`.
macro_rules! table {
    ($(#[$doc:meta])* $name:ident { $($field:ident: $kind:ident),+ $(,)? }) => {
        $(#[$doc])*
        pub struct $name {
            $(pub $field: Binding,)+
        }

        impl Table for $name {
            const DECLARED: &'static [(&'static str, Kind)] =
                &[$((stringify!($field), Kind::$kind)),+];

            fn targets(&self) -> Vec<Binding> {
                vec![$(self.$field),+]
            }
        }
    };
}

table! {
    /// `shaders/shade.comp`.
    Shade {
        pixel_texels: Texels,
        light_texels: Texels,
        material_texels: Texels,
        color: Storage,
        aovs: Storage,
        tile_info: Texels,
        tile_lights: Texels,
        partial: Storage,
        occupied_tiles: Texels,
        pixel_colors: Texels,
        light_spectra: Texels,
        spectral_data: Texels,
        spectrum: Storage,
        partial_spectrum: Storage,
    }
}

table! {
    /// `shaders/cull.comp`.
    Cull {
        pixel_texels: Texels,
        light_texels: Texels,
        grid_spheres: Storage,
        grid_lights: Storage,
        light_spheres: Storage,
        cell_starts: Storage,
        levels: Storage,
        tile_info: Storage,
        tile_lights: Storage,
        tile_hits: Storage,
        hit_lights: Storage,
        totals: Storage,
        extra_boxes: Storage,
        grid_places: Storage,
        grid_sums: Storage,
    }
}

table! {
    /// `shaders/roofline_fma.comp`.
    RooflineFma {
        result: Storage,
    }
}

table! {
    /// `shaders/roofline_bandwidth.comp`.
    RooflineBandwidth {
        src: Storage,
        src_texels: Texels,
        dst: Storage,
    }
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;

    use super::*;

    /// Each binding of set 0 in a shader's debug SPIR-V: its number, its
    /// name (a variable's, or its block's one member's) and its kind.
    fn bindings_of(spirv: &[u8]) -> Vec<(u32, String, Kind)> {
        use crate::gpu::spirv::*;
        let mut names = HashMap::new();
        let mut first_member = HashMap::new();
        let mut binding = HashMap::new();
        let mut pointee = HashMap::new();
        let mut var_type = HashMap::new();
        let mut kinds = HashMap::new();
        for (op, ins) in instructions(spirv) {
            match op {
                OP_NAME => {
                    names.insert(ins[0], string(&ins[1..]));
                }
                OP_MEMBER_NAME if ins[1] == 0 => {
                    first_member.insert(ins[0], string(&ins[2..]));
                }
                OP_DECORATE if ins[1] == DECORATION_BINDING => {
                    binding.insert(ins[0], ins[2]);
                }
                OP_TYPE_POINTER => {
                    pointee.insert(ins[0], ins[2]);
                }
                OP_VARIABLE => {
                    var_type.insert(ins[1], ins[0]);
                }
                OP_TYPE_STRUCT => {
                    kinds.insert(ins[0], Kind::Storage);
                }
                OP_TYPE_IMAGE | OP_TYPE_SAMPLED_IMAGE => {
                    kinds.insert(ins[0], Kind::Texels);
                }
                _ => {}
            }
        }
        let mut out: Vec<(u32, String, Kind)> = binding
            .iter()
            .map(|(&var, &n)| {
                let ty = pointee[&var_type[&var]];
                let kind = kinds[&ty];
                let name = match kind {
                    Kind::Storage => first_member[&ty].clone(),
                    Kind::Texels => names[&var].clone(),
                };
                (n, name, kind)
            })
            .collect();
        out.sort_by_key(|b| b.0);
        out
    }

    fn check<T: Table>(shader: &str, spirv: &[u8]) {
        let found = bindings_of(spirv);
        let declared: Vec<(u32, String, Kind)> = T::DECLARED
            .iter()
            .enumerate()
            .map(|(i, &(name, kind))| (i as u32, name.to_string(), kind))
            .collect();
        assert_eq!(
            found, declared,
            "{shader}: the shader's bindings against the table"
        );
    }

    #[test]
    fn every_binding_table_matches_its_shader() {
        check::<Shade>(
            "shade.comp",
            include_bytes!(concat!(env!("OUT_DIR"), "/shade.debug.spv")),
        );
        check::<Cull>(
            "cull.comp",
            include_bytes!(concat!(env!("OUT_DIR"), "/cull.debug.spv")),
        );
        check::<RooflineFma>(
            "roofline_fma.comp",
            include_bytes!(concat!(env!("OUT_DIR"), "/roofline_fma.debug.spv")),
        );
        check::<RooflineBandwidth>(
            "roofline_bandwidth.comp",
            include_bytes!(concat!(env!("OUT_DIR"), "/roofline_bandwidth.debug.spv")),
        );
    }
}
