//! The data that crosses to the GPU, defined once.
//!
//! Each struct mirrors the GLSL block of the same name in
//! `shaders/inc/types.glsl`, field for field, in std430 layout, with
//! explicit padding. The `const` assertions catch a size change at compile
//! time; the unit tests below read the shader's SPIR-V and check every
//! offset and array stride against these structs. Packing from the scene
//! model lives here too, next to the types it fills.

use std::mem::{offset_of, size_of};

use bytemuck::{Pod, Zeroable};

use crate::gbuffer::GBuffer;
use crate::scene::{Camera, Falloff, Light, LightKind, Material, Scene, SpecularModel};

pub const LIGHT_POINT: u32 = 0;
pub const LIGHT_DIRECTIONAL: u32 = 1;
pub const LIGHT_SPOT: u32 = 2;
pub const FALLOFF_NONE: u32 = 0;
pub const FALLOFF_INVERSE_SQUARE: u32 = 1;
pub const CAMERA_PERSPECTIVE: u32 = 0;
pub const CAMERA_ORTHOGRAPHIC: u32 = 1;
pub const SPECULAR_PHONG: u32 = 0;
pub const SPECULAR_BLINN: u32 = 1;
pub const FLAG_AOVS: u32 = 1;

#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuLight {
    pub position: [f32; 3],
    pub kind: u32,
    pub direction: [f32; 3],
    pub cos_half_angle: f32,
    pub color: [f32; 3],
    pub spot_exponent: f32,
    pub inv_range_sq: f32,
    pub falloff: u32,
    pub range: f32,
    pub pad0: u32,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuMaterial {
    pub diffuse: [f32; 3],
    pub exponent: f32,
    pub specular: [f32; 3],
    pub ka: f32,
    pub ambient: [f32; 3],
    pub kd: f32,
    pub ks: f32,
    pub pad0: u32,
    pub pad1: u32,
    pub pad2: u32,
}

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
    pub ambient: [f32; 3],
    pub specular_model: u32,
    pub background: [f32; 3],
    pub light_count: u32,
    pub width: u32,
    pub rows: u32,
    pub material_count: u32,
    pub flags: u32,
    pub directional_count: u32,
    pub point_count: u32,
    pub tile_count: u32,
    pub tile_stride: u32,
    pub ranged_begin: u32,
    pub ranged_points: u32,
    pub ranged_spots: u32,
    pub tiles_x: u32,
    pub window_begin: u32,
    pub window_end: u32,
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

pub const FLAG_FIRST_WINDOW: u32 = 4;
pub const FLAG_LAST_WINDOW: u32 = 8;

/// One tile's light list (`TileInfo` in GLSL).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Pod, Zeroable)]
pub struct TileInfo {
    pub offset: u32,
    pub points: u32,
    pub spots: u32,
    pub fallback: u32,
}

pub const CULL_COUNT: u32 = 0;
pub const CULL_WRITE: u32 = 1;
pub const FLAG_CULLED: u32 = 2;

/// The push constants of the culling pass.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct CullConstants {
    pub grid_origin: [f32; 3],
    pub cell_size: f32,
    pub grid_dims: [u32; 3],
    pub mode: u32,
    pub width: u32,
    pub rows: u32,
    pub tiles_x: u32,
    pub tile_count: u32,
    pub ranged_begin: u32,
    pub ranged_points: u32,
    pub ranged_spots: u32,
    pub large_count: u32,
}

const _: () = assert!(size_of::<CullConstants>() == 64);
const _: () = assert!(size_of::<TileInfo>() == 16);

const _: () = assert!(size_of::<GpuLight>() == 64);
const _: () = assert!(offset_of!(GpuLight, direction) == 16);
const _: () = assert!(offset_of!(GpuLight, color) == 32);
const _: () = assert!(offset_of!(GpuLight, inv_range_sq) == 48);
const _: () = assert!(size_of::<GpuMaterial>() == 64);
const _: () = assert!(offset_of!(GpuMaterial, ks) == 48);
const _: () = assert!(size_of::<GpuPixel>() == 32);
const _: () = assert!(size_of::<GpuAov>() == 48);
const _: () = assert!(size_of::<ShadeConstants>() == 112);
const _: () = assert!(size_of::<GpuSums>() == 32);
const _: () = assert!(
    size_of::<ShadeConstants>() <= 128,
    "Vulkan guarantees 128 bytes of push constants"
);

fn f3(v: glam::DVec3) -> [f32; 3] {
    v.as_vec3().to_array()
}

impl GpuLight {
    pub fn pack(l: &Light) -> GpuLight {
        let falloff = match l.falloff {
            Falloff::None => FALLOFF_NONE,
            Falloff::InverseSquare => FALLOFF_INVERSE_SQUARE,
        };
        let (range, inv_range_sq) = match l.reach() {
            Some(r) => (r as f32, (1.0 / (r * r)) as f32),
            None => (0.0, 0.0),
        };
        let base = GpuLight {
            position: [0.0; 3],
            kind: LIGHT_POINT,
            direction: [0.0; 3],
            cos_half_angle: -2.0,
            color: f3(l.color),
            spot_exponent: 0.0,
            inv_range_sq,
            falloff,
            range,
            pad0: 0,
        };
        match l.kind {
            LightKind::Point { position } => GpuLight {
                position: f3(position),
                ..base
            },
            LightKind::Directional { direction } => GpuLight {
                kind: LIGHT_DIRECTIONAL,
                direction: f3(direction),
                falloff: FALLOFF_NONE,
                ..base
            },
            LightKind::Spot {
                position,
                direction,
                cone_angle_deg,
                exponent,
            } => GpuLight {
                kind: LIGHT_SPOT,
                position: f3(position),
                direction: f3(direction),
                cos_half_angle: (cone_angle_deg.to_radians() / 2.0).cos() as f32,
                spot_exponent: exponent as f32,
                ..base
            },
        }
    }
}

/// The order the shader wants lights in: directional, point without range,
/// point with range, spot with range, spot without range (each group in
/// scene order). Each kind is then one contiguous run with its own loop,
/// and the ranged lights, which culling may skip, are one run too.
pub fn kind_order(light: &Light) -> u8 {
    match (light.kind, light.reach().is_some()) {
        (LightKind::Directional { .. }, _) => 0,
        (LightKind::Point { .. }, false) => 1,
        (LightKind::Point { .. }, true) => 2,
        (LightKind::Spot { .. }, true) => 3,
        (LightKind::Spot { .. }, false) => 4,
    }
}

/// The scene's lights in [`kind_order`].
pub fn sorted_lights(lights: &[Light]) -> Vec<&Light> {
    let mut order: Vec<&Light> = lights.iter().collect();
    order.sort_by_key(|l| kind_order(l));
    order
}

/// The scene's lights packed in [`kind_order`].
pub fn pack_lights(lights: &[Light]) -> Vec<GpuLight> {
    sorted_lights(lights)
        .into_iter()
        .map(GpuLight::pack)
        .collect()
}

impl GpuMaterial {
    pub fn pack(m: &Material) -> GpuMaterial {
        GpuMaterial {
            diffuse: f3(m.diffuse),
            exponent: m.exponent as f32,
            specular: f3(m.specular),
            ka: m.ka as f32,
            ambient: f3(m.ambient),
            kd: m.kd as f32,
            ks: m.ks as f32,
            pad0: 0,
            pad1: 0,
            pad2: 0,
        }
    }
}

impl GpuPixel {
    /// Pixels `start..start + count` of a G-buffer.
    pub fn pack_range(g: &GBuffer, start: usize, count: usize, out: &mut Vec<GpuPixel>) {
        out.clear();
        out.extend((start..start + count).map(|i| GpuPixel {
            position: g.position[i],
            material: g.material[i],
            normal: g.normal[i],
            pad0: 0,
        }));
    }
}

impl ShadeConstants {
    /// Everything but the band: `rows` is set per dispatch.
    pub fn for_scene(scene: &Scene, width: u32, aovs: bool) -> ShadeConstants {
        let count =
            |f: fn(&LightKind) -> bool| scene.lights.iter().filter(|l| f(&l.kind)).count() as u32;
        let count_ranged = |f: fn(&LightKind) -> bool, ranged: bool| {
            scene
                .lights
                .iter()
                .filter(|l| f(&l.kind) && l.reach().is_some() == ranged)
                .count() as u32
        };
        let (camera, camera_kind) = match scene.camera {
            Camera::Perspective { position } => (f3(position), CAMERA_PERSPECTIVE),
            Camera::Orthographic { direction } => (f3(-direction), CAMERA_ORTHOGRAPHIC),
        };
        ShadeConstants {
            camera,
            camera_kind,
            ambient: f3(scene.ambient),
            specular_model: match scene.specular_model {
                SpecularModel::Phong => SPECULAR_PHONG,
                SpecularModel::Blinn => SPECULAR_BLINN,
            },
            background: f3(scene.background),
            light_count: scene.lights.len() as u32,
            width,
            rows: 0,
            material_count: scene.materials.len() as u32,
            flags: if aovs { FLAG_AOVS } else { 0 },
            directional_count: count(|k| matches!(k, LightKind::Directional { .. })),
            point_count: count(|k| matches!(k, LightKind::Point { .. })),
            tile_count: 0,
            tile_stride: 0,
            ranged_begin: count(|k| matches!(k, LightKind::Directional { .. }))
                + count_ranged(|k| matches!(k, LightKind::Point { .. }), false),
            ranged_points: count_ranged(|k| matches!(k, LightKind::Point { .. }), true),
            ranged_spots: count_ranged(|k| matches!(k, LightKind::Spot { .. }), true),
            tiles_x: 0,
            window_begin: 0,
            window_end: 0,
            pad0: 0,
            pad1: 0,
        }
    }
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

    fn string(words: &[u32]) -> String {
        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
        String::from_utf8_lossy(&bytes[..end]).into_owned()
    }

    fn reflect() -> Layout {
        const OP_NAME: u32 = 5;
        const OP_MEMBER_NAME: u32 = 6;
        const OP_TYPE_RUNTIME_ARRAY: u32 = 29;
        const OP_DECORATE: u32 = 71;
        const OP_MEMBER_DECORATE: u32 = 72;
        const DECORATION_ARRAY_STRIDE: u32 = 6;
        const DECORATION_OFFSET: u32 = 35;

        let words: Vec<u32> = SPIRV
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(words[0], 0x0723_0203, "SPIR-V magic");
        let (mut names, mut member_names, mut offsets) =
            (HashMap::new(), HashMap::new(), HashMap::new());
        let (mut strides, mut arrays) = (HashMap::new(), HashMap::new());
        let mut at = 5;
        while at < words.len() {
            let (count, op) = ((words[at] >> 16) as usize, words[at] & 0xffff);
            let ins = &words[at + 1..at + count];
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
            at += count.max(1);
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
        check_struct!(
            l,
            GpuLight,
            true,
            [
                position,
                kind,
                direction,
                cos_half_angle,
                color,
                spot_exponent,
                inv_range_sq,
                falloff,
                range,
                pad0
            ]
        );
        check_struct!(
            l,
            GpuMaterial,
            true,
            [
                diffuse, exponent, specular, ka, ambient, kd, ks, pad0, pad1, pad2
            ]
        );
        check_struct!(l, GpuPixel, true, [position, material, normal, pad0]);
        check_struct!(
            l,
            GpuAov,
            true,
            [ambient, lightcount, diffuse, pad0, specular, pad1]
        );
        check_struct!(
            l,
            ShadeConstants,
            true,
            [
                camera,
                camera_kind,
                ambient,
                specular_model,
                background,
                light_count,
                width,
                rows,
                material_count,
                flags,
                directional_count,
                point_count,
                tile_count,
                tile_stride,
                ranged_begin,
                ranged_points,
                ranged_spots,
                tiles_x,
                window_begin,
                window_end,
                pad0,
                pad1
            ]
        );
    }

    #[test]
    fn cull_structs_match_the_shader() {
        let l = reflect();
        check_struct!(l, TileInfo, true, [offset, points, spots, fallback]);
        check_struct!(l, GpuSums, true, [diffuse, count, specular, pad0]);
        check_struct!(
            l,
            CullConstants,
            true,
            [
                grid_origin,
                cell_size,
                grid_dims,
                mode,
                width,
                rows,
                tiles_x,
                tile_count,
                ranged_begin,
                ranged_points,
                ranged_spots,
                large_count
            ]
        );
    }

    #[test]
    fn a_point_light_is_always_inside_its_cone() {
        let l = Light {
            kind: LightKind::Point {
                position: glam::DVec3::ZERO,
            },
            color: glam::DVec3::ONE,
            range: Some(2.0),
            falloff: Falloff::InverseSquare,
        };
        let g = GpuLight::pack(&l);
        assert!(g.cos_half_angle < -1.0);
        assert_eq!(g.inv_range_sq, 0.25);
        assert_eq!(g.falloff, FALLOFF_INVERSE_SQUARE);
    }
}
