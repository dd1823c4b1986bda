//! The data that crosses to the GPU, as the host uses it: the structs and
//! constants of the one table (`crate::interface`, which `build.rs` also
//! makes the shaders' `types.glsl` of), their sizes checked at compile
//! time, the records that pad a run, and the test that glslang lays the
//! structs out as `repr(C)` does. What fills them from the scene model is
//! in `pack/`.

use std::mem::{offset_of, size_of};

pub use crate::interface::*;

/// One RGBA32F texel.
pub type Texel = [f32; 4];
pub const TEXEL_BYTES: u64 = size_of::<Texel>() as u64;

const _: () = assert!(size_of::<GpuDirectional>() == 2 * TEXEL_BYTES as usize);
const _: () = assert!(size_of::<GpuPoint>() == 2 * TEXEL_BYTES as usize);
const _: () = assert!(size_of::<GpuSpot>() == 3 * TEXEL_BYTES as usize);
const _: () = assert!(size_of::<GpuPointPair>() == 3 * TEXEL_BYTES as usize);
const _: () = assert!(size_of::<GpuMaterial>() == 5 * TEXEL_BYTES as usize);
const _: () = assert!(size_of::<GpuPixel>() == 2 * TEXEL_BYTES as usize);
const _: () = assert!(offset_of!(GpuSpot, direction) == 32);
const _: () = assert!(offset_of!(GpuMaterial, ka_ambient) == 32);
// The shader's GGX cut-off is the scene's, rounded to f32.
const _: () = assert!(GGX_MIN_ALPHA_SQ == crate::scene::GGX_MIN_ALPHA_SQ as f32);
const _: () = assert!(
    GpuSpot::PADDING.cos_half_angle > 1.0,
    "padding: outside every cone"
);
const _: () = assert!(size_of::<GpuAov>() == 48);
const _: () = assert!(size_of::<ShadeConstants>() == 112);
const _: () = assert!(size_of::<GpuSums>() == 32);
const _: () = assert!(size_of::<TileInfo>() == 16);
const _: () = assert!(
    size_of::<ShadeConstants>() <= 128,
    "Vulkan guarantees 128 bytes of push constants"
);

/// The texels of a record type.
pub const fn texels_of<T>() -> u32 {
    (size_of::<T>() / size_of::<Texel>()) as u32
}

impl GpuDirectional {
    /// Adds nothing: `weight` 0.
    pub const PADDING: GpuDirectional = GpuDirectional {
        direction: [0.0; 3],
        weight: 0.0,
        color: [0.0; 3],
        pad0: 0.0,
    };
}

impl GpuPoint {
    /// Adds nothing: `code` 0.
    pub const PADDING: GpuPoint = GpuPoint {
        position: [0.0; 3],
        inv_range_sq: 0.0,
        color: [0.0; 3],
        code: 0.0,
    };
}

impl GpuSpot {
    /// Adds nothing: outside any cone. Read as a point or directional
    /// light it adds nothing either (code and weight 0), so one such
    /// record pads the tile lists of every kind.
    pub const PADDING: GpuSpot = GpuSpot {
        position: [0.0; 3],
        inv_range_sq: 0.0,
        color: [0.0; 3],
        code: 0.0,
        direction: [0.0; 3],
        cos_half_angle: 2.0,
    };
}

/// The shared memory a LIST workgroup declares (vec3s taken as 16 bytes):
/// the block's tiles (covered pixels, first boxes, runs of extra boxes),
/// the boxes being grouped and their groups, the queries, the walk's
/// rows, and the candidates with their tiles.
pub const CULL_SHARED_BYTES: u32 = {
    let tiles = CULL_BLOCK_TILES * CULL_BLOCK_TILES;
    let pixels = TILE * TILE;
    (4 * 4 + 2 * 16) * tiles
        + (4 * 16 + 4) * pixels
        + 2 * 16 * CULL_QUERIES
        + 2 * 4 * CULL_MAX_GROUP
        + 2 * 4 * CULL_CANDIDATES
};

#[cfg(test)]
mod tests {
    //! Reads the unoptimised SPIR-V (which keeps names) and checks every
    //! member offset and array stride of the shaders' structs, and every
    //! specialization constant's id, against the table's Rust side.

    use std::collections::HashMap;

    use super::*;

    const SPIRV: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/layout.debug.spv"));

    #[derive(Default)]
    struct Layout {
        /// struct name -> member name -> offset
        members: HashMap<String, HashMap<String, u32>>,
        /// struct name -> array stride of a runtime array of it
        strides: HashMap<String, u32>,
    }

    fn reflect() -> Layout {
        use crate::gpu::spirv::*;
        let (mut names, mut member_names, mut offsets) =
            (HashMap::new(), HashMap::new(), HashMap::new());
        let (mut strides, mut arrays) = (HashMap::new(), HashMap::new());
        for (op, ins) in instructions(SPIRV) {
            match op {
                OP_NAME => {
                    names.insert(ins[0], string(&ins[1..]));
                }
                OP_MEMBER_NAME => {
                    member_names.insert((ins[0], ins[1]), string(&ins[2..]));
                }
                OP_MEMBER_DECORATE if ins[2] == DECORATION_OFFSET => {
                    offsets.insert((ins[0], ins[1]), ins[3]);
                }
                OP_DECORATE if ins[1] == DECORATION_ARRAY_STRIDE => {
                    strides.insert(ins[0], ins[2]);
                }
                OP_TYPE_RUNTIME_ARRAY => {
                    arrays.insert(ins[0], ins[1]);
                }
                _ => {}
            }
        }
        let mut layout = Layout::default();
        for ((ty, member), offset) in offsets {
            let (Some(s), Some(m)) = (names.get(&ty), member_names.get(&(ty, member))) else {
                continue;
            };
            layout
                .members
                .entry(s.clone())
                .or_default()
                .insert(m.clone(), offset);
        }
        for (array, element) in arrays {
            if let (Some(stride), Some(name)) = (strides.get(&array), names.get(&element)) {
                layout.strides.insert(name.clone(), *stride);
            }
        }
        layout
    }

    /// glslang's std430 layout of each struct is the `repr(C)` one: every
    /// member's offset, and the array stride is the size.
    #[test]
    fn every_gpu_struct_matches_the_shader() {
        let l = reflect();
        assert!(
            STRUCTS.len() >= 12,
            "the table's structs: {}",
            STRUCTS.len()
        );
        for (name, size, fields) in STRUCTS {
            let members = l
                .members
                .get(*name)
                .unwrap_or_else(|| panic!("{name} is not in the shader"));
            assert_eq!(members.len(), fields.len(), "{name}: member count");
            for (field, offset) in *fields {
                assert_eq!(
                    members.get(*field).copied(),
                    Some(*offset as u32),
                    "{name}.{field}: offset differs from the GLSL block"
                );
            }
            assert_eq!(
                l.strides.get(*name).copied(),
                Some(*size as u32),
                "{name}: array stride"
            );
        }
    }

    /// A shader's specialization constants (each one's name, by
    /// `constant_id`), and its workgroup size: each dimension's spec id, or
    /// its constant.
    fn specialization_of(spirv: &[u8]) -> (HashMap<u32, String>, [Result<u32, u32>; 3]) {
        use crate::gpu::spirv::*;
        let (mut names, mut spec_ids, mut constants) =
            (HashMap::new(), HashMap::new(), HashMap::new());
        let mut workgroup = None;
        let mut composites = HashMap::new();
        for (op, ins) in instructions(spirv) {
            match op {
                OP_NAME => {
                    names.insert(ins[0], string(&ins[1..]));
                }
                OP_DECORATE if ins[1] == DECORATION_SPEC_ID => {
                    spec_ids.insert(ins[0], ins[2]);
                }
                OP_DECORATE
                    if ins[1] == DECORATION_BUILT_IN && ins[2] == BUILT_IN_WORKGROUP_SIZE =>
                {
                    workgroup = Some(ins[0]);
                }
                OP_CONSTANT => {
                    constants.insert(ins[1], ins[2]);
                }
                OP_SPEC_CONSTANT_COMPOSITE | OP_CONSTANT_COMPOSITE => {
                    composites.insert(ins[1], ins[2..].to_vec());
                }
                _ => {}
            }
        }
        let size = &composites[&workgroup.expect("the shader declares its workgroup size")];
        let dims = [0, 1, 2].map(|k| match spec_ids.get(&size[k]) {
            Some(&spec) => Ok(spec),
            None => Err(constants[&size[k]]),
        });
        let named = spec_ids
            .iter()
            .filter(|(id, _)| !size.contains(id))
            .map(|(id, &spec)| {
                let name = names
                    .get(id)
                    .unwrap_or_else(|| panic!("constant_id {spec} has no name"));
                (spec, name.clone())
            })
            .collect();
        (named, dims)
    }

    /// Each of a shader's specialization constants has the table's
    /// `SPEC_<name>` as its `constant_id`, and the shader has every one of
    /// `table` (the table's that are its, by name) but its workgroup's.
    fn check_specialization(shader: &str, named: &HashMap<u32, String>, table: &[(&str, u32)]) {
        for (spec, name) in named {
            let want = table
                .iter()
                .find(|(n, _)| n.strip_prefix("SPEC_") == Some(name.as_str()))
                .map(|(_, id)| *id);
            assert_eq!(
                want,
                Some(*spec),
                "{name}: its constant_id in {shader} against SPEC_{name}"
            );
        }
        assert_eq!(
            named.len(),
            table.len(),
            "every SPEC_ constant of {shader} is in it"
        );
    }

    /// shade.comp's specialization constants against the table's, and its
    /// workgroup: `TILE` wide, its rows the constant `SPEC_WORKGROUP_ROWS`;
    /// cull.comp's, and its workgroup `SPEC_CULL_GROUP` wide.
    #[test]
    fn specialization_ids_and_workgroup_match_the_shader() {
        let (named, dims) =
            specialization_of(include_bytes!(concat!(env!("OUT_DIR"), "/shade.debug.spv")));
        assert_eq!(dims, [Err(TILE), Ok(SPEC_WORKGROUP_ROWS), Err(1)]);
        let shade: Vec<(&str, u32)> = SPECIALIZATION
            .iter()
            .copied()
            .filter(|(n, id)| !n.starts_with("SPEC_CULL_") && *id != SPEC_WORKGROUP_ROWS)
            .collect();
        check_specialization("shade.comp", &named, &shade);

        let (named, dims) =
            specialization_of(include_bytes!(concat!(env!("OUT_DIR"), "/cull.debug.spv")));
        assert_eq!(dims, [Ok(SPEC_CULL_GROUP), Err(1), Err(1)]);
        let cull: Vec<(&str, u32)> = SPECIALIZATION
            .iter()
            .copied()
            .filter(|(n, id)| n.starts_with("SPEC_CULL_") && *id != SPEC_CULL_GROUP)
            .collect();
        check_specialization("cull.comp", &named, &cull);
    }

    #[test]
    fn padding_adds_nothing_as_any_kind() {
        let spot: [Texel; 3] = bytemuck::cast(GpuSpot::PADDING);
        let as_point: GpuPoint = bytemuck::cast([spot[0], spot[1]]);
        let as_directional: GpuDirectional = bytemuck::cast([spot[0], spot[1]]);
        assert_eq!(as_point.code, 0.0, "a point with code 0 weighs nothing");
        assert_eq!(as_directional.weight, 0.0);
    }
}
