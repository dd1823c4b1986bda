// The data that crosses to the GPU, defined once: every struct the
// shaders and the host share (field for field, in std430 layout, with
// explicit padding), every constant both sides use, and the ids of the
// shaders' specialization constants.
//
// This file is one macro call, read twice: `src/interface/mod.rs` expands
// it into the `#[repr(C)]` structs and the constants, and `build.rs` into
// `types.glsl` (the GLSL structs, constants and `SPEC_*` ids every shader
// includes) and `layout.comp` (a shader that declares every struct, for
// the layout test). A field or constant added here is on both sides.
// Types are GLSL's: `vec3`, `float`, `uint`; the doc comments become the
// GLSL's comments.

gpu_interface! {
    constants {
        /// `ShadeConstants::camera_kind`: a perspective camera (`camera`
        /// is the eye).
        CAMERA_PERSPECTIVE = 0;
        /// An orthographic camera (`camera` is the view direction `v`).
        CAMERA_ORTHOGRAPHIC = 1;
        /// The `SPECULAR_MODEL` specialization: Phong's reflection vector.
        SPECULAR_PHONG = 0;
        /// Blinn's half vector.
        SPECULAR_BLINN = 1;
        /// GGX microfacets (Cycles 3.4's single-scatter GGX).
        SPECULAR_GGX = 2;
        /// The edge of a screen tile in pixels: a workgroup's tile, and
        /// culling's.
        TILE = 8;
        /// `GpuPixel::material` of an empty pixel (the host's test of its
        /// normal, made once): FLT_MAX's bits, a finite float that no
        /// device changes on its way through a texel buffer.
        EMPTY_MATERIAL = 2_139_095_039u32;
        /// How `shade.comp` spreads workgroups over a band's tiles.
        INTERLEAVE = 64;
        /// `ShadeConstants::flags`: start the sums from zero.
        FLAG_FIRST_WINDOW = 1;
        /// Write the pixel, not the sums.
        FLAG_LAST_WINDOW = 2;
        /// The band has per-pixel diffuse colours (texel `2i` of
        /// `pixel_colors`).
        FLAG_ALBEDO = 4;
        /// The band has per-pixel specular colours (texel `2i + 1`).
        FLAG_GLOSS = 8;
        /// The light loops a pipeline has (its `LOOPS` specialization),
        /// in the order of a pixel's sequence: directional lights, every
        /// pixel. "Plain" lights have no range and no falloff.
        LOOP_DIRECTIONAL = 1;
        /// Plain point lights, every pixel.
        LOOP_PLAIN_POINTS = 2;
        /// Other point lights, every pixel.
        LOOP_POINTS = 4;
        /// Plain spot lights, every pixel.
        LOOP_PLAIN_SPOTS = 8;
        /// Other spot lights, every pixel.
        LOOP_SPOTS = 16;
        /// The tile's list of point lights.
        LOOP_LISTED_POINTS = 32;
        /// The tile's list of spot lights.
        LOOP_LISTED_SPOTS = 64;
        /// The rows of a spectral frame's constants (`spectral_data`),
        /// `SPECTRUM_TEXELS` texels each, in the order
        /// `pack::spectral::constants` writes them: x̄, ȳ, z̄, each band's
        /// weight in X, Y and Z.
        SD_CMF = 0;
        /// Smits' seven basis spectra.
        SD_SMITS = 3;
        /// The background spectrum.
        SD_BACKGROUND = 10;
        /// Then per material:
        SD_MATERIALS = 11;
        /// k_d C_d, k_s C_s, k_a (C_a o I_a), f0 (1 without the
        /// Principled Fresnel).
        SD_ROWS_PER_MATERIAL = 4;
        /// `cull.comp`'s passes (its `CULL_PASS` specialization), one
        /// pipeline each: LIST each block's tiles' lights from the grid.
        CULL_PASS_LIST = 0;
        /// SCAN the tiles' list lengths, in tile order, into `TileInfo`s.
        CULL_PASS_SCAN = 1;
        /// FILL each block's tiles' lists with copies of their lights.
        CULL_PASS_FILL = 2;
        /// The light grid's passes, once a frame before the first band's
        /// LIST, the host's counting sort on the device: ZERO the cells'
        /// counts.
        CULL_PASS_GRID_ZERO = 3;
        /// COUNT each light into the cell of its centre at its level (or
        /// the large lights' slot), keeping its rank there.
        CULL_PASS_GRID_COUNT = 4;
        /// SUMS of each chunk of `CULL_GRID_CHUNK` cells' counts.
        CULL_PASS_GRID_SUMS = 5;
        /// The chunks' sums scanned (one workgroup: the chunks' starts).
        CULL_PASS_GRID_TOP = 6;
        /// Each chunk's counts scanned from its start: the cells' STARTS.
        CULL_PASS_GRID_STARTS = 7;
        /// SCATTER each light's sphere and index to its cell's entries.
        CULL_PASS_GRID_SCATTER = 8;
        /// Cell counts one SUMS or STARTS workgroup scans.
        CULL_GRID_CHUNK = 4096;
        /// Lights one COUNT or SCATTER workgroup places (few workgroups
        /// of many lights: lavapipe pays for every workgroup it starts).
        CULL_GRID_LIGHTS = 4096;
        /// Tiles along each side of a device-culling block: one LIST or
        /// FILL workgroup each.
        CULL_BLOCK_TILES = 4;
        /// A block's candidates at most (held in shared memory, sorted
        /// there); a block with more is listed on the host.
        CULL_CANDIDATES = 2048;
        /// A block's query boxes at most; past it, the block walks the box
        /// around all its tiles' boxes.
        CULL_QUERIES = 16;
        /// The largest culling workgroup (a subgroup: 8 on lavapipe, 32 or
        /// 64 on GPUs).
        CULL_MAX_GROUP = 64;
        /// `TileHits::points` of a tile in a block the device could not
        /// list (the band's lists are then built on the host).
        CULL_FAILED = 4_294_967_295u32;
    }

    floats {
        /// Normals shorter than this mark an empty pixel (docs/model.md).
        EMPTY_NORMAL_LENGTH = 1e-6;
        /// GGX with α² at most this reflects no light from a point-like
        /// light (Cycles 3.4's cut-off).
        GGX_MIN_ALPHA_SQ = 1e-7;
    }

    matrices {
        /// CIE XYZ to linear sRGB (IEC 61966-2-1), row by row (the GLSL
        /// `mat3` is its transpose, column-major).
        XYZ_TO_SRGB = [
            [3.2404542, -1.5371385, -0.4985314],
            [-0.9692660, 1.8760108, 0.0415560],
            [0.0556434, -0.2040259, 1.0572252],
        ];
    }

    specialization {
        /// `shade.comp`'s specialization constants, by `constant_id`
        /// (`SPEC_<NAME>` on both sides): the specular model
        /// (`SPECULAR_*`).
        SPEC_SPECULAR_MODEL = 0;
        /// Pixels one invocation shades: 1, 2, 4 or 8.
        SPEC_PX = 1;
        /// The light loops the pipeline has (`LOOP_*`).
        SPEC_LOOPS = 2;
        /// The workgroup's rows, `TILE / PX` (`local_size_y_id`).
        SPEC_WORKGROUP_ROWS = 3;
        /// Whether lights are counted per pixel (with the AOVs).
        SPEC_COUNT_LIGHTS = 4;
        /// Whether the AOVs are written.
        SPEC_AOVS = 5;
        /// Texels of four bands each per spectrum; 0 in RGB mode.
        SPEC_SPECTRUM_TEXELS = 6;
        /// `cull.comp`'s pass (`CULL_PASS_*`).
        SPEC_CULL_PASS = 7;
        /// `cull.comp`'s workgroup, one subgroup (`local_size_x_id`).
        SPEC_CULL_GROUP = 8;
        /// Whether a material has the Principled Fresnel (GGX).
        SPEC_FRESNEL = 9;
        /// Whether a material has the Principled diffuse.
        SPEC_PRINCIPLED_DIFFUSE = 10;
    }

    structs {
        /// A directional light: two texels.
        struct GpuDirectional {
            /// Where the rays travel (unit).
            direction: vec3,
            /// 1; 0 for padding.
            weight: float,
            /// c_L with intensity applied.
            color: vec3,
            pad0: float,
        }

        /// A point light: two texels. `code` is 1 for no falloff, -1 for
        /// inverse-square falloff, 0 for padding (the light then weighs
        /// nothing).
        struct GpuPoint {
            position: vec3,
            /// 1 / r², or 0 for no range.
            inv_range_sq: float,
            color: vec3,
            code: float,
        }

        /// Two plain point lights (no range, no falloff) in three texels.
        /// Plain points only come in pairs (see
        /// `pack::lights::kind_groups`), so they need no code.
        struct GpuPointPair {
            position0: vec3,
            color0_r: float,
            color0_g: float,
            color0_b: float,
            position1_x: float,
            position1_y: float,
            position1_z: float,
            color1_r: float,
            color1_g: float,
            color1_b: float,
        }

        /// A spot light: three texels. `code` is `1 + n_L`, negated for
        /// inverse-square falloff; padding has `cos_half_angle` 2,
        /// outside any cone.
        struct GpuSpot {
            position: vec3,
            inv_range_sq: float,
            color: vec3,
            code: float,
            /// The aim (unit).
            direction: vec3,
            /// cos(cone_angle / 2).
            cos_half_angle: float,
        }

        /// A material with its factors and colours multiplied out (five
        /// texels), with the scene's ambient light c_a.
        struct GpuMaterial {
            /// k_d c_m.
            kd_diffuse: vec3,
            /// n_s.
            exponent: float,
            /// k_s c_s.
            ks_specular: vec3,
            /// k_d, for a pixel with its own diffuse colour.
            kd: float,
            /// k_a (c_a ∘ c_am).
            ka_ambient: vec3,
            /// k_s, for a pixel with its own specular colour.
            ks: float,
            /// The Principled Fresnel's f0; 1 without it.
            f0: vec3,
            /// GGX's α², or 0 at most `GGX_MIN_ALPHA_SQ` (no light).
            alpha_sq: float,
            /// The Principled Fresnel's η² - 1 (η its index of refraction).
            eta_sq_minus_1: float,
            /// Its dielectric Fresnel at normal incidence, F(1).
            fresnel_f0: float,
            /// 1 / (1 - F(1)).
            fresnel_scale: float,
            /// The Principled diffuse's roughness; -1 for Lambert.
            diffuse_roughness: float,
        }

        /// One G-buffer pixel: two texels.
        struct GpuPixel {
            position: vec3,
            /// `EMPTY_MATERIAL` for an empty pixel.
            material: uint,
            /// Not normalised; shorter than `EMPTY_NORMAL_LENGTH` marks an
            /// empty pixel.
            normal: vec3,
            pad0: uint,
        }

        /// A pixel's AOVs.
        struct GpuAov {
            ambient: vec3,
            lightcount: uint,
            diffuse: vec3,
            pad0: uint,
            specular: vec3,
            pad1: uint,
        }

        /// The push constants of one shading dispatch. A pixel's lights
        /// are one sequence of light pairs, the loops' runs in the order
        /// of `LOOP_*`; each dispatch applies the part [window_begin,
        /// window_end) of it, which keeps every invocation's loops inside
        /// lavapipe's budget of 65535 iterations.
        struct ShadeConstants {
            /// Perspective: the eye's position; orthographic: v.
            camera: vec3,
            /// `CAMERA_*`.
            camera_kind: uint,
            background: vec3,
            /// `FLAG_*`.
            flags: uint,
            /// Pixels per row.
            width: uint,
            /// Rows in this band.
            rows: uint,
            /// Tiles per row.
            tiles_x: uint,
            /// Tiles this band shades: those with a covered pixel.
            tile_count: uint,
            /// ceil(tile_count / INTERLEAVE): the visiting order.
            tile_stride: uint,
            material_count: uint,
            /// The window, in light pairs.
            window_begin: uint,
            window_end: uint,
            /// Where the run of directional lights starts, and its length
            /// in pairs.
            directional_texel: uint,
            directional_pairs: uint,
            /// The plain point lights.
            plain_point_texel: uint,
            plain_point_pairs: uint,
            /// The other point lights every pixel takes.
            point_texel: uint,
            point_pairs: uint,
            plain_spot_texel: uint,
            plain_spot_pairs: uint,
            /// The other spot lights every pixel takes.
            spot_texel: uint,
            spot_pairs: uint,
            pad0: uint,
            pad1: uint,
        }

        /// Partial sums of one pixel between the dispatches of a band.
        struct GpuSums {
            diffuse: vec3,
            count: uint,
            specular: vec3,
            pad0: uint,
        }

        /// One tile's light list: from texel `first_texel` of the list
        /// buffer, `point_pairs` pairs of point records (`GpuPoint`), then
        /// `spot_pairs` pairs of spot records (`GpuSpot`), copies of the
        /// lights'.
        struct TileInfo {
            first_texel: uint,
            point_pairs: uint,
            spot_pairs: uint,
            pad0: uint,
        }

        /// The push constants of every `cull.comp` dispatch of a band.
        struct CullConstants {
            /// The light grid's origin (its cells, and the split boxes').
            origin: vec3,
            /// A tile (or block) whose pixels spread wider than this gets a
            /// box per cell of this size.
            group_size: float,
            /// Pixels per row of the band.
            width: uint,
            /// Rows in the band.
            rows: uint,
            /// Tiles per row.
            tiles_x: uint,
            /// Rows of tiles.
            tile_rows: uint,
            /// Blocks per row.
            blocks_x: uint,
            /// Tiles in the band.
            tile_count: uint,
            /// The grid's levels (`levels`).
            levels: uint,
            /// The slot of the lights larger than the coarsest level (which
            /// every block tests) in `cell_starts`: after every level's
            /// cells, its start then its end.
            large_slot: uint,
            /// The ranged lights (the grid passes').
            ranged_lights: uint,
            /// Ranged-local lights below this are points.
            ranged_points: uint,
            /// The first ranged point record in the light buffer.
            point_texel: uint,
            /// The first ranged spot record.
            spot_texel: uint,
            /// The padding record (`GpuSpot`'s, read as either kind).
            padding_texel: uint,
            /// The lists' room, in texels: FILL writes nothing past it.
            capacity_texels: uint,
            /// The hits' room (`hit_lights`), in lights.
            hit_capacity: uint,
            /// A block's candidates at most (`CULL_CANDIDATES` or fewer).
            candidate_cap: uint,
            /// The loop iterations a LIST workgroup may run (lavapipe stops
            /// a shader's loops after 65535).
            budget: uint,
            /// `1 / group_size` in f32, as the host's `group_key` takes it.
            group_inv: float,
            /// The split tiles' extra boxes' room (`extra_boxes`).
            box_capacity: uint,
            pad0: uint,
            /// The box around the covered pixels' positions: the grid
            /// passes leave out the lights that miss it.
            grid_lo: vec3,
            /// Chunks of `CULL_GRID_CHUNK` in `cell_starts` (the grid
            /// passes').
            cell_chunks: uint,
            grid_hi: vec3,
            /// Chunks of `CULL_GRID_LIGHTS` ranged lights (the grid
            /// passes').
            light_chunks: uint,
        }

        /// One level of the light grid, as `cull.comp` walks it: lights of
        /// sphere radius at most `reach`, each in the cell of its centre,
        /// `cell_size` wide.
        struct CullLevel {
            reach: float,
            cell_size: float,
            /// Where its `dims_x × dims_y × dims_z` cells' starts begin in
            /// `cell_starts` (the next level's, or the large lights',
            /// follow: its cells' end).
            first_start: uint,
            pad0: uint,
            dims_x: uint,
            dims_y: uint,
            dims_z: uint,
            pad1: uint,
        }

        /// What LIST found for one tile: its lights are `hit_lights[first
        /// ..]`, `points` points then `spots` spots, in light order.
        struct TileHits {
            first: uint,
            points: uint,
            spots: uint,
            /// Its covered pixels.
            covered: uint,
        }

        /// What `cull.comp` leaves for the host after a band's passes.
        struct CullTotals {
            /// Lights the blocks' tiles listed (`hit_lights` reserved).
            hits: uint,
            /// Blocks the device could not list.
            failed_blocks: uint,
            /// The lists' texels (SCAN).
            texels: uint,
            /// The most pairs of any tile's list (SCAN).
            longest_pairs: uint,
            /// The pairs of all lists (SCAN).
            pairs: uint,
            /// Sphere–box tests, modulo 2^32, and the carries.
            tests: uint,
            tests_carry: uint,
            /// Split tiles' extra boxes (`extra_boxes` reserved).
            boxes: uint,
        }
    }
}
