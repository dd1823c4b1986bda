//! The data that crosses to the GPU, defined once.
//!
//! Each struct mirrors the GLSL block of the same name in
//! `shaders/inc/types.glsl`, field for field, in std430 layout, with
//! explicit padding, and each constant the GLSL constant of the same name.
//! The `const` assertions catch a size change at compile time; the unit
//! tests below read the shader's SPIR-V and check every offset, array
//! stride and constant against these definitions. What fills them from the
//! scene model is in `pack/`.

use std::mem::{offset_of, size_of};

use bytemuck::{Pod, Zeroable};

pub const CAMERA_PERSPECTIVE: u32 = 0;
pub const CAMERA_ORTHOGRAPHIC: u32 = 1;
pub const SPECULAR_PHONG: u32 = 0;
pub const SPECULAR_BLINN: u32 = 1;
/// The edge of a screen tile in pixels: a workgroup's tile, and culling's.
pub const TILE: u32 = 8;
/// How `shade.comp` spreads workgroups over a band's tiles.
pub const INTERLEAVE: u32 = 64;
pub const FLAG_FIRST_WINDOW: u32 = 1;
pub const FLAG_LAST_WINDOW: u32 = 2;
/// The band has per-pixel diffuse colours (texel `2i` of `pixel_colors`).
pub const FLAG_ALBEDO: u32 = 4;
/// The band has per-pixel specular colours (texel `2i + 1`).
pub const FLAG_GLOSS: u32 = 8;
pub const LOOP_DIRECTIONAL: u32 = 1;
pub const LOOP_PLAIN_POINTS: u32 = 2;
pub const LOOP_POINTS: u32 = 4;
pub const LOOP_PLAIN_SPOTS: u32 = 8;
pub const LOOP_SPOTS: u32 = 16;
pub const LOOP_LISTED_POINTS: u32 = 32;
pub const LOOP_LISTED_SPOTS: u32 = 64;
/// The rows of a spectral frame's constants, each a spectrum
/// (`pack::spectral::constants` writes them in this order).
pub const SD_CMF: u32 = 0;
pub const SD_SMITS: u32 = 3;
pub const SD_BACKGROUND: u32 = 10;
pub const SD_MATERIALS: u32 = 11;
pub const SD_ROWS_PER_MATERIAL: u32 = 3;
/// `cull.comp`'s passes (`CullConstants::pass`).
pub const CULL_PASS_COUNT: u32 = 0;
pub const CULL_PASS_ALLOCATE: u32 = 1;
pub const CULL_PASS_FILL: u32 = 2;
pub const CULL_PASS_RESET: u32 = 3;
pub const CULL_PASS_BLOCK: u32 = 4;
/// Tiles along each side of a device-culling block.
pub const CULL_BLOCK_TILES: u32 = 4;
/// The ranged lights one counting or filling dispatch of `cull.comp` tests.
pub const CULL_LIGHTS_PER_DISPATCH: u32 = 4096;

/// `shade.comp`'s specialization constants, by `constant_id` (the test
/// reads each id from the shader's SPIR-V by the constant's name).
pub const SPEC_SPECULAR_MODEL: u32 = 0;
pub const SPEC_PX: u32 = 1;
pub const SPEC_LOOPS: u32 = 2;
/// The workgroup's rows, `TILE / PX` (`local_size_y_id`).
pub const SPEC_WORKGROUP_ROWS: u32 = 3;
pub const SPEC_COUNT_LIGHTS: u32 = 4;
pub const SPEC_AOVS: u32 = 5;
pub const SPEC_SPECTRUM_TEXELS: u32 = 6;

/// A directional light: two texels.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuDirectional {
    pub direction: [f32; 3],
    /// 1; 0 for padding.
    pub weight: f32,
    pub color: [f32; 3],
    pub pad0: f32,
}

/// A point light: two texels. `code` is 1 for no falloff, -1 for
/// inverse-square falloff, 0 for padding.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuPoint {
    pub position: [f32; 3],
    pub inv_range_sq: f32,
    pub color: [f32; 3],
    pub code: f32,
}

/// Two plain point lights (no range, no falloff) in three texels. Plain
/// points only come in pairs (see `pack::lights::kind_groups`), so they
/// need no code.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuPointPair {
    pub position0: [f32; 3],
    pub color0_r: f32,
    pub color0_g: f32,
    pub color0_b: f32,
    pub position1_x: f32,
    pub position1_y: f32,
    pub position1_z: f32,
    pub color1_r: f32,
    pub color1_g: f32,
    pub color1_b: f32,
}

/// A spot light: three texels. `code` is `1 + n_L`, negated for
/// inverse-square falloff; padding has `cos_half_angle` 2.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuSpot {
    pub position: [f32; 3],
    pub inv_range_sq: f32,
    pub color: [f32; 3],
    pub code: f32,
    pub direction: [f32; 3],
    pub cos_half_angle: f32,
}

/// A material with its factors and colours multiplied out (three texels).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuMaterial {
    /// `k_d · c_m`
    pub kd_diffuse: [f32; 3],
    pub exponent: f32,
    /// `k_s · c_s`
    pub ks_specular: [f32; 3],
    /// `k_d`, for a pixel with its own diffuse colour.
    pub kd: f32,
    /// `k_a · (c_a ∘ c_am)`, with the scene's ambient light `c_a`.
    pub ka_ambient: [f32; 3],
    /// `k_s`, for a pixel with its own specular colour.
    pub ks: f32,
}

/// One G-buffer pixel: two texels.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuPixel {
    pub position: [f32; 3],
    pub material: u32,
    pub normal: [f32; 3],
    pub pad0: u32,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuAov {
    pub ambient: [f32; 3],
    pub lightcount: u32,
    pub diffuse: [f32; 3],
    pub pad0: u32,
    pub specular: [f32; 3],
    pub pad1: u32,
}

/// The push constants of one dispatch.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct ShadeConstants {
    pub camera: [f32; 3],
    pub camera_kind: u32,
    pub background: [f32; 3],
    pub flags: u32,
    pub width: u32,
    pub rows: u32,
    pub tiles_x: u32,
    pub tile_count: u32,
    pub tile_stride: u32,
    pub material_count: u32,
    pub window_begin: u32,
    pub window_end: u32,
    pub directional_texel: u32,
    pub directional_pairs: u32,
    pub plain_point_texel: u32,
    pub plain_point_pairs: u32,
    pub point_texel: u32,
    pub point_pairs: u32,
    pub plain_spot_texel: u32,
    pub plain_spot_pairs: u32,
    pub spot_texel: u32,
    pub spot_pairs: u32,
    pub pad0: u32,
    pub pad1: u32,
}

/// Partial sums of one pixel between the dispatches of a band.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Pod, Zeroable)]
pub struct GpuSums {
    pub diffuse: [f32; 3],
    pub count: u32,
    pub specular: [f32; 3],
    pub pad0: u32,
}

/// One tile's light list: from texel `first_texel` of the list buffer,
/// `point_pairs` pairs of point records, then `spot_pairs` pairs of spot
/// records.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Pod, Zeroable)]
pub struct TileInfo {
    pub first_texel: u32,
    pub point_pairs: u32,
    pub spot_pairs: u32,
    pub pad0: u32,
}

/// The push constants of one `cull.comp` dispatch.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct CullConstants {
    pub origin: [f32; 3],
    pub group_size: f32,
    pub pass: u32,
    pub width: u32,
    pub rows: u32,
    pub tiles_x: u32,
    pub tile_count: u32,
    pub light_begin: u32,
    pub light_end: u32,
    pub first_window: u32,
    pub ranged_points: u32,
    pub point_texel: u32,
    pub spot_texel: u32,
    pub padding_texel: u32,
    pub capacity_texels: u32,
    pub blocks_x: u32,
    pub block_capacity: u32,
    pub light_count: u32,
}

/// What `cull.comp` left for the host after one band.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Pod, Zeroable)]
pub struct CullTotals {
    pub texels: u32,
    pub overflowed_tiles: u32,
    pub longest_pairs: u32,
    pub pad0: u32,
}

/// One RGBA32F texel.
pub type Texel = [f32; 4];
pub const TEXEL_BYTES: u64 = size_of::<Texel>() as u64;

const _: () = assert!(size_of::<GpuDirectional>() == 2 * TEXEL_BYTES as usize);
const _: () = assert!(size_of::<GpuPoint>() == 2 * TEXEL_BYTES as usize);
const _: () = assert!(size_of::<GpuSpot>() == 3 * TEXEL_BYTES as usize);
const _: () = assert!(size_of::<GpuPointPair>() == 3 * TEXEL_BYTES as usize);
const _: () = assert!(size_of::<GpuMaterial>() == 3 * TEXEL_BYTES as usize);
const _: () = assert!(size_of::<GpuPixel>() == 2 * TEXEL_BYTES as usize);
const _: () = assert!(offset_of!(GpuSpot, direction) == 32);
const _: () = assert!(offset_of!(GpuMaterial, ka_ambient) == 32);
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

#[cfg(test)]
mod tests {
    //! Reads the unoptimised SPIR-V (which keeps names) and checks every
    //! member offset and array stride of the shader's structs against the
    //! Rust definitions.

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

    macro_rules! check_struct {
        ($layout:expr, $ty:ident, $size_from_stride:expr, [$($field:ident),+ $(,)?]) => {{
            let name = stringify!($ty);
            let members = $layout.members.get(name).unwrap_or_else(|| panic!("{name} not in the shader"));
            let rust_fields = [$(stringify!($field)),+];
            assert_eq!(members.len(), rust_fields.len(), "{name}: member count differs from the GLSL block");
            $(
                assert_eq!(
                    members.get(stringify!($field)).copied(),
                    Some(offset_of!($ty, $field) as u32),
                    "{}.{}: offset differs from the GLSL block", name, stringify!($field)
                );
            )+
            if $size_from_stride {
                assert_eq!($layout.strides.get(name).copied(), Some(size_of::<$ty>() as u32), "{name}: array stride");
            }
        }};
    }

    #[test]
    fn every_gpu_struct_matches_the_shader() {
        let l = reflect();
        check_struct!(l, GpuDirectional, true, [direction, weight, color, pad0]);
        check_struct!(l, GpuPoint, true, [position, inv_range_sq, color, code]);
        check_struct!(
            l,
            GpuPointPair,
            true,
            [
                position0,
                color0_r,
                color0_g,
                color0_b,
                position1_x,
                position1_y,
                position1_z,
                color1_r,
                color1_g,
                color1_b
            ]
        );
        check_struct!(
            l,
            GpuSpot,
            true,
            [
                position,
                inv_range_sq,
                color,
                code,
                direction,
                cos_half_angle
            ]
        );
        check_struct!(
            l,
            GpuMaterial,
            true,
            [kd_diffuse, exponent, ks_specular, kd, ka_ambient, ks]
        );
        check_struct!(l, GpuPixel, true, [position, material, normal, pad0]);
        check_struct!(
            l,
            GpuAov,
            true,
            [ambient, lightcount, diffuse, pad0, specular, pad1]
        );
        check_struct!(l, GpuSums, true, [diffuse, count, specular, pad0]);
        check_struct!(
            l,
            TileInfo,
            true,
            [first_texel, point_pairs, spot_pairs, pad0]
        );
        check_struct!(
            l,
            CullTotals,
            true,
            [texels, overflowed_tiles, longest_pairs, pad0]
        );
        check_struct!(
            l,
            CullConstants,
            true,
            [
                origin,
                group_size,
                pass,
                width,
                rows,
                tiles_x,
                tile_count,
                light_begin,
                light_end,
                first_window,
                ranged_points,
                point_texel,
                spot_texel,
                padding_texel,
                capacity_texels,
                blocks_x,
                block_capacity,
                light_count
            ]
        );
        check_struct!(
            l,
            ShadeConstants,
            true,
            [
                camera,
                camera_kind,
                background,
                flags,
                width,
                rows,
                tiles_x,
                tile_count,
                tile_stride,
                material_count,
                window_begin,
                window_end,
                directional_texel,
                directional_pairs,
                plain_point_texel,
                plain_point_pairs,
                point_texel,
                point_pairs,
                plain_spot_texel,
                plain_spot_pairs,
                spot_texel,
                spot_pairs,
                pad0,
                pad1
            ]
        );
    }

    /// The `const` declarations of types.glsl: name -> the literal text.
    fn glsl_constants() -> HashMap<String, (String, String)> {
        let glsl = include_str!("../../shaders/inc/types.glsl");
        // Statements may span lines (the matrix): split at `;`, without
        // the comments.
        let code: String = glsl
            .lines()
            .filter(|l| !l.trim_start().starts_with('#'))
            .map(|l| l.split("//").next().unwrap_or(""))
            .collect::<Vec<_>>()
            .join(" ");
        code.split(';')
            .filter_map(|statement| {
                let rest = statement.trim().strip_prefix("const ")?;
                let (declared, value) = rest.split_once('=')?;
                let (ty, name) = declared.trim().split_once(' ')?;
                Some((
                    name.trim().to_string(),
                    (ty.to_string(), value.trim().to_string()),
                ))
            })
            .collect()
    }

    /// Every `const` of types.glsl against the Rust constant of the same
    /// name: the `uint`s, the empty-normal threshold and the XYZ-to-sRGB
    /// matrix.
    #[test]
    fn every_shared_constant_matches_the_shader() {
        let rust: HashMap<&str, u32> = [
            ("CAMERA_PERSPECTIVE", CAMERA_PERSPECTIVE),
            ("CAMERA_ORTHOGRAPHIC", CAMERA_ORTHOGRAPHIC),
            ("SPECULAR_PHONG", SPECULAR_PHONG),
            ("SPECULAR_BLINN", SPECULAR_BLINN),
            ("TILE", TILE),
            ("INTERLEAVE", INTERLEAVE),
            ("FLAG_FIRST_WINDOW", FLAG_FIRST_WINDOW),
            ("FLAG_LAST_WINDOW", FLAG_LAST_WINDOW),
            ("FLAG_ALBEDO", FLAG_ALBEDO),
            ("FLAG_GLOSS", FLAG_GLOSS),
            ("LOOP_DIRECTIONAL", LOOP_DIRECTIONAL),
            ("LOOP_PLAIN_POINTS", LOOP_PLAIN_POINTS),
            ("LOOP_POINTS", LOOP_POINTS),
            ("LOOP_PLAIN_SPOTS", LOOP_PLAIN_SPOTS),
            ("LOOP_SPOTS", LOOP_SPOTS),
            ("LOOP_LISTED_POINTS", LOOP_LISTED_POINTS),
            ("LOOP_LISTED_SPOTS", LOOP_LISTED_SPOTS),
            ("SD_CMF", SD_CMF),
            ("SD_SMITS", SD_SMITS),
            ("SD_BACKGROUND", SD_BACKGROUND),
            ("SD_MATERIALS", SD_MATERIALS),
            ("SD_ROWS_PER_MATERIAL", SD_ROWS_PER_MATERIAL),
            ("CULL_PASS_COUNT", CULL_PASS_COUNT),
            ("CULL_PASS_ALLOCATE", CULL_PASS_ALLOCATE),
            ("CULL_PASS_FILL", CULL_PASS_FILL),
            ("CULL_PASS_RESET", CULL_PASS_RESET),
            ("CULL_PASS_BLOCK", CULL_PASS_BLOCK),
            ("CULL_BLOCK_TILES", CULL_BLOCK_TILES),
            ("CULL_LIGHTS_PER_DISPATCH", CULL_LIGHTS_PER_DISPATCH),
        ]
        .into_iter()
        .collect();
        let glsl = glsl_constants();
        let mut uints = 0;
        for (name, (ty, value)) in &glsl {
            match ty.as_str() {
                "uint" => {
                    let value: u32 = value.trim_end_matches('u').parse().unwrap_or_else(|_| {
                        panic!("types.glsl: {name}: {value:?} is not a uint literal")
                    });
                    let expected = rust.get(name.as_str()).unwrap_or_else(|| {
                        panic!("types.glsl's {name} has no Rust constant in the test")
                    });
                    assert_eq!(value, *expected, "{name}: GLSL and Rust differ");
                    uints += 1;
                }
                "float" if name == "EMPTY_NORMAL_LENGTH" => {
                    let v: f32 = value.parse().expect("a float literal");
                    assert_eq!(v, crate::gbuffer::EMPTY_NORMAL_LENGTH, "{name}");
                }
                "mat3" if name == "XYZ_TO_SRGB" => {
                    let inner = value
                        .strip_prefix("mat3(")
                        .and_then(|v| v.strip_suffix(')'))
                        .expect("mat3(...)");
                    let columns: Vec<f64> = inner
                        .split(',')
                        .map(|x| x.trim().parse().expect("a float literal"))
                        .collect();
                    assert_eq!(columns.len(), 9, "{name}");
                    // GLSL's mat3 is column-major, the Rust table row-major.
                    for (k, v) in columns.iter().enumerate() {
                        let (col, row) = (k / 3, k % 3);
                        assert_eq!(
                            *v,
                            crate::spectral::XYZ_TO_SRGB[row][col],
                            "{name}[row {row}][column {col}]: the same literal on both sides"
                        );
                    }
                }
                _ => panic!("types.glsl's {ty} {name} is not checked against Rust"),
            }
        }
        assert_eq!(uints, rust.len(), "every Rust constant is in types.glsl");
        assert!(glsl.contains_key("EMPTY_NORMAL_LENGTH") && glsl.contains_key("XYZ_TO_SRGB"));
    }

    /// shade.comp's specialization constants: each one's `constant_id`
    /// against the Rust id of the same name, and the workgroup: `TILE`
    /// wide, its rows the constant `SPEC_WORKGROUP_ROWS`.
    #[test]
    fn specialization_ids_and_workgroup_match_the_shader() {
        use crate::gpu::spirv::*;
        let spirv = include_bytes!(concat!(env!("OUT_DIR"), "/shade.debug.spv"));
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
        let rust: HashMap<&str, u32> = [
            ("SPECULAR_MODEL", SPEC_SPECULAR_MODEL),
            ("PX", SPEC_PX),
            ("LOOPS", SPEC_LOOPS),
            ("COUNT_LIGHTS", SPEC_COUNT_LIGHTS),
            ("AOVS", SPEC_AOVS),
            ("SPECTRUM_TEXELS", SPEC_SPECTRUM_TEXELS),
        ]
        .into_iter()
        .collect();
        let size = composites[&workgroup.expect("shade.comp declares its workgroup size")].clone();
        assert_eq!(constants.get(&size[0]), Some(&TILE), "local_size_x is TILE");
        assert_eq!(
            spec_ids.get(&size[1]),
            Some(&SPEC_WORKGROUP_ROWS),
            "local_size_y_id is SPEC_WORKGROUP_ROWS"
        );
        let mut seen = 1;
        for (id, spec) in &spec_ids {
            if *id == size[1] {
                continue;
            }
            let name = names
                .get(id)
                .unwrap_or_else(|| panic!("constant_id {spec} has no name"));
            assert_eq!(
                rust.get(name.as_str()),
                Some(spec),
                "{name}: its constant_id in shade.comp against SPEC_{name}"
            );
            seen += 1;
        }
        assert_eq!(
            seen,
            rust.len() + 1,
            "every SPEC_ constant is in shade.comp"
        );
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
