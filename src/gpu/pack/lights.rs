//! The scene's lights as the shader reads them: records of RGBA32F texels
//! in one texel buffer, grouped by kind ([`LightGroup`]), each group a run of
//! its own padded to an even length, so that every loop takes two lights
//! at a time; plain point lights (no range, no falloff) two to a record.
//! [`PackedLights::layout`] gives where every run lies from the counts
//! alone, which is all a frame's planning needs.

use bytemuck::Pod;

use crate::gpu::types::{GpuDirectional, GpuPoint, GpuPointPair, GpuSpot, Texel, texels_of};
use crate::scene::{Falloff, Light, LightKind};

pub(super) fn f3(v: glam::DVec3) -> [f32; 3] {
    v.as_vec3().to_array()
}

fn falloff_sign(falloff: Falloff) -> f32 {
    match falloff {
        Falloff::None => 1.0,
        Falloff::InverseSquare => -1.0,
    }
}

fn inv_range_sq(l: &Light) -> f32 {
    l.reach().map_or(0.0, |r| (1.0 / (r * r)) as f32)
}

impl GpuDirectional {
    pub fn pack(l: &Light) -> GpuDirectional {
        let LightKind::Directional { direction } = l.kind else {
            unreachable!("packed by kind")
        };
        GpuDirectional {
            direction: f3(direction),
            weight: 1.0,
            color: f3(l.color),
            pad0: 0.0,
        }
    }
}

impl GpuPoint {
    pub fn pack(l: &Light) -> GpuPoint {
        let LightKind::Point { position } = l.kind else {
            unreachable!("packed by kind")
        };
        GpuPoint {
            position: f3(position),
            inv_range_sq: inv_range_sq(l),
            color: f3(l.color),
            code: falloff_sign(l.falloff),
        }
    }
}

impl GpuPointPair {
    pub fn pack(l0: &Light, l1: &Light) -> GpuPointPair {
        let (LightKind::Point { position: p0 }, LightKind::Point { position: p1 }) =
            (l0.kind, l1.kind)
        else {
            unreachable!("packed by kind")
        };
        let ([x1, y1, z1], [r0, g0, b0], [r1, g1, b1]) = (f3(p1), f3(l0.color), f3(l1.color));
        GpuPointPair {
            position0: f3(p0),
            color0_r: r0,
            color0_g: g0,
            color0_b: b0,
            position1_x: x1,
            position1_y: y1,
            position1_z: z1,
            color1_r: r1,
            color1_g: g1,
            color1_b: b1,
        }
    }
}

impl GpuSpot {
    pub fn pack(l: &Light) -> GpuSpot {
        let LightKind::Spot {
            position,
            direction,
            cone_angle_deg,
            exponent,
        } = l.kind
        else {
            unreachable!("packed by kind")
        };
        GpuSpot {
            position: f3(position),
            inv_range_sq: inv_range_sq(l),
            color: f3(l.color),
            code: falloff_sign(l.falloff) * (1.0 + exponent as f32),
            direction: f3(direction),
            cos_half_angle: (cone_angle_deg.to_radians() / 2.0).cos() as f32,
        }
    }
}

/// The groups the shader wants lights in, in this order (each group in
/// scene order): directional; points that are plain (no range, no
/// falloff), with falloff only, with a range; spots with a range, with
/// falloff only, plain. Each group is a run with its own loop, the points
/// other than the plain ones are one run and so are the spots, and the ranged
/// lights, which culling may take from a tile's list instead, are a run
/// within each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum LightGroup {
    Directional,
    PlainPoints,
    FalloffPoints,
    RangedPoints,
    RangedSpots,
    FalloffSpots,
    PlainSpots,
}

impl LightGroup {
    /// Every group, in the shader's order.
    pub const ALL: [LightGroup; 7] = [
        LightGroup::Directional,
        LightGroup::PlainPoints,
        LightGroup::FalloffPoints,
        LightGroup::RangedPoints,
        LightGroup::RangedSpots,
        LightGroup::FalloffSpots,
        LightGroup::PlainSpots,
    ];

    /// The group of `light`.
    pub fn of(light: &Light) -> LightGroup {
        let ranged = light.reach().is_some();
        let plain = !ranged && light.falloff == Falloff::None;
        match (light.kind, ranged, plain) {
            (LightKind::Directional { .. }, _, _) => LightGroup::Directional,
            (LightKind::Point { .. }, _, true) => LightGroup::PlainPoints,
            (LightKind::Point { .. }, false, false) => LightGroup::FalloffPoints,
            (LightKind::Point { .. }, true, _) => LightGroup::RangedPoints,
            (LightKind::Spot { .. }, true, _) => LightGroup::RangedSpots,
            (LightKind::Spot { .. }, false, false) => LightGroup::FalloffSpots,
            (LightKind::Spot { .. }, _, true) => LightGroup::PlainSpots,
        }
    }

    /// The texels of one of its records (a plain point record holds two
    /// lights).
    const fn record_texels(self) -> u32 {
        match self {
            LightGroup::Directional => texels_of::<GpuDirectional>(),
            LightGroup::PlainPoints => texels_of::<GpuPointPair>(),
            LightGroup::FalloffPoints | LightGroup::RangedPoints => texels_of::<GpuPoint>(),
            LightGroup::RangedSpots | LightGroup::FalloffSpots | LightGroup::PlainSpots => {
                texels_of::<GpuSpot>()
            }
        }
    }
}

/// A scene's lights in their [`LightGroup`]s.
#[derive(Debug, Clone, Default)]
pub struct KindGroups<'a>([Vec<&'a Light>; 7]);

impl<'a> KindGroups<'a> {
    /// The lights of `group`.
    pub fn get(&self, group: LightGroup) -> &[&'a Light] {
        &self.0[group as usize]
    }

    /// The ranged lights, as culling numbers them: the ranged points, then
    /// the ranged spots.
    pub fn ranged(&self) -> Vec<&'a Light> {
        let points = self.get(LightGroup::RangedPoints);
        let spots = self.get(LightGroup::RangedSpots);
        points.iter().chain(spots).copied().collect()
    }

    /// Every group's size, in the shader's order.
    fn sizes(&self) -> [usize; 7] {
        self.0.each_ref().map(Vec::len)
    }
}

/// The scene's lights in their groups, each in scene order, except that
/// an odd plain point light out goes to the end of the points with
/// falloff (where it is exact too, with F = W = 1), so that plain points
/// always come in pairs.
pub fn kind_groups(lights: &[Light]) -> KindGroups<'_> {
    let groups: Vec<LightGroup> = lights.iter().map(LightGroup::of).collect();
    let mut counts = [0usize; 7];
    for &g in &groups {
        counts[g as usize] += 1;
    }
    let mut out = counts.map(Vec::with_capacity);
    for (l, &g) in lights.iter().zip(&groups) {
        out[g as usize].push(l);
    }
    let (plain, falloff) = (
        LightGroup::PlainPoints as usize,
        LightGroup::FalloffPoints as usize,
    );
    if out[plain].len() % 2 == 1 {
        let odd = out[plain].pop().expect("odd, so not empty");
        out[falloff].push(odd);
    }
    KindGroups(out)
}

/// A run of lights of one kind in the light buffer: `pairs` pairs of
/// records from texel `texel` (the last record is padding when `lights`
/// is odd).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Run {
    pub texel: u32,
    pub lights: u32,
    pub pairs: u32,
}

/// The scene's lights as the shader reads them: records of texels, each
/// [`LightGroup`] (of [`kind_groups`]) in a run of its own padded to an
/// even length (plain points are pair records, and even already), then
/// one [`GpuSpot::PADDING`] record for the lists.
#[derive(Debug, Clone, Default)]
pub struct PackedLights {
    pub texels: Vec<Texel>,
    pub directional: Run,
    pub plain_points: Run,
    pub falloff_points: Run,
    pub ranged_points: Run,
    pub ranged_spots: Run,
    pub falloff_spots: Run,
    pub plain_spots: Run,
    /// The record that pads odd tile lists.
    pub padding_texel: u32,
}

/// The most texels [`PackedLights`] takes for lights of these kinds.
pub fn light_texels(points: u64, spots: u64, directional: u64) -> u64 {
    let record = |n: u64, texels: u32| n.saturating_mul(texels as u64);
    // Per run at most one padding record, of at most three texels, and
    // the list padding.
    record(points, texels_of::<GpuPoint>())
        .saturating_add(record(spots, texels_of::<GpuSpot>()))
        .saturating_add(record(directional, texels_of::<GpuDirectional>()))
        .saturating_add(8 * 3)
}

impl PackedLights {
    /// The lights packed into records, in kind order.
    #[cfg(test)]
    pub fn pack(lights: &[Light]) -> PackedLights {
        PackedLights::from_groups(&kind_groups(lights))
    }

    /// Where every run lies for groups of these sizes (in the shader's
    /// order), with no texels: enough to plan a frame.
    pub fn layout(sizes: [usize; 7]) -> PackedLights {
        let mut runs = [Run::default(); 7];
        let mut texel = 0u32;
        for ((run, group), size) in runs.iter_mut().zip(LightGroup::ALL).zip(sizes) {
            let lights = size as u32;
            // Plain points are pairs already; other odd runs end in padding.
            let records = if group == LightGroup::PlainPoints {
                lights / 2
            } else {
                lights.div_ceil(2) * 2
            };
            *run = Run {
                texel,
                lights,
                pairs: lights.div_ceil(2),
            };
            texel += records * group.record_texels();
        }
        let [
            directional,
            plain_points,
            falloff_points,
            ranged_points,
            ranged_spots,
            falloff_spots,
            plain_spots,
        ] = runs;
        PackedLights {
            texels: Vec::new(),
            directional,
            plain_points,
            falloff_points,
            ranged_points,
            ranged_spots,
            falloff_spots,
            plain_spots,
            padding_texel: texel,
        }
    }

    /// The runs of `layout` for a scene's lights, without packing them.
    pub fn layout_of(lights: &[Light]) -> PackedLights {
        let mut sizes = [0usize; 7];
        for l in lights {
            sizes[LightGroup::of(l) as usize] += 1;
        }
        let (plain, falloff) = (
            LightGroup::PlainPoints as usize,
            LightGroup::FalloffPoints as usize,
        );
        if sizes[plain] % 2 == 1 {
            // As kind_groups moves it.
            sizes[plain] -= 1;
            sizes[falloff] += 1;
        }
        PackedLights::layout(sizes)
    }

    /// Packs lights already grouped by [`kind_groups`], each run in
    /// parallel.
    pub fn from_groups(groups: &KindGroups) -> PackedLights {
        use LightGroup::*;
        assert!(
            groups.get(PlainPoints).len() % 2 == 0,
            "plain points come in pairs"
        );
        let mut packed = PackedLights::layout(groups.sizes());
        let total = packed.padding_texel as usize + texels_of::<GpuSpot>() as usize;
        let mut texels = vec![[0.0f32; 4]; total];
        let (runs, padding) = texels.split_at_mut(packed.padding_texel as usize);
        padding.copy_from_slice(&bytemuck::cast::<GpuSpot, [Texel; 3]>(GpuSpot::PADDING));
        // Split the texels at the runs' ends, then fill each run's records.
        let ends = [
            packed.plain_points.texel,
            packed.falloff_points.texel,
            packed.ranged_points.texel,
            packed.ranged_spots.texel,
            packed.falloff_spots.texel,
            packed.plain_spots.texel,
            packed.padding_texel,
        ];
        let mut slices = Vec::with_capacity(7);
        let (mut rest, mut at) = (runs, 0u32);
        for end in ends {
            let (run, tail) = rest.split_at_mut((end - at) as usize);
            slices.push(run);
            (rest, at) = (tail, end);
        }
        let [d, pp, fp, rp, rs, fs, ps]: [&mut [Texel]; 7] = slices.try_into().expect("seven runs");
        fill(
            d,
            groups.get(Directional),
            GpuDirectional::pack,
            GpuDirectional::PADDING,
        );
        let pairs = groups.get(PlainPoints).chunks_exact(2);
        for (out, pair) in pp.chunks_exact_mut(3).zip(pairs) {
            out.copy_from_slice(&bytemuck::cast::<GpuPointPair, [Texel; 3]>(
                GpuPointPair::pack(pair[0], pair[1]),
            ));
        }
        fill(
            fp,
            groups.get(FalloffPoints),
            GpuPoint::pack,
            GpuPoint::PADDING,
        );
        fill(
            rp,
            groups.get(RangedPoints),
            GpuPoint::pack,
            GpuPoint::PADDING,
        );
        fill(rs, groups.get(RangedSpots), GpuSpot::pack, GpuSpot::PADDING);
        fill(
            fs,
            groups.get(FalloffSpots),
            GpuSpot::pack,
            GpuSpot::PADDING,
        );
        fill(ps, groups.get(PlainSpots), GpuSpot::pack, GpuSpot::PADDING);
        packed.texels = texels;
        packed
    }

    /// The point lights that are not plain: with falloff, then ranged.
    pub fn attenuated_points(&self) -> Run {
        join(self.falloff_points, self.ranged_points)
    }

    /// The spot lights that are not plain: ranged, then with falloff.
    pub fn attenuated_spots(&self) -> Run {
        join(self.ranged_spots, self.falloff_spots)
    }

    /// Where the ranged lights start among the grouped lights.
    #[cfg(test)]
    pub fn ranged_begin(&self) -> u32 {
        self.directional.lights + self.plain_points.lights + self.falloff_points.lights
    }

    /// Lights with a range, which culling may list per tile.
    pub fn ranged(&self) -> u32 {
        self.ranged_points.lights + self.ranged_spots.lights
    }

    /// The texel of ranged light `local`: the ranged points, then the
    /// ranged spots, as [`KindGroups::ranged`] numbers them.
    #[cfg(test)]
    pub fn ranged_texel(&self, local: u32) -> u32 {
        self.ranged_record(local).0 as u32
    }

    /// Where the record of ranged light `local` is in `texels`, and its
    /// length (the tests' way to find a listed light).
    #[cfg(test)]
    pub fn ranged_record(&self, local: u32) -> (usize, usize) {
        let p = self.ranged_points.lights;
        if local < p {
            let n = texels_of::<GpuPoint>();
            ((self.ranged_points.texel + local * n) as usize, n as usize)
        } else {
            let n = texels_of::<GpuSpot>();
            (
                (self.ranged_spots.texel + (local - p) * n) as usize,
                n as usize,
            )
        }
    }
}

/// Writes the records of `lights` into `out`, which has room for them and
/// for a padding record after an odd count; in parallel.
fn fill<T: Pod + Send + Sync>(
    out: &mut [Texel],
    lights: &[&Light],
    pack: fn(&Light) -> T,
    padding: T,
) {
    use rayon::prelude::*;
    let n = std::mem::size_of::<T>() / std::mem::size_of::<Texel>();
    let (records, tail) = out.split_at_mut(lights.len() * n);
    records
        .par_chunks_exact_mut(n)
        .zip(lights.par_iter())
        .with_min_len(4096)
        .for_each(|(o, l)| o.copy_from_slice(bytemuck::cast_slice(std::slice::from_ref(&pack(l)))));
    tail.copy_from_slice(bytemuck::cast_slice(
        &std::slice::from_ref(&padding)[..tail.len() / n],
    ));
}

/// Two runs one after the other in the buffer, as one.
fn join(a: Run, b: Run) -> Run {
    Run {
        texel: a.texel,
        lights: a.lights + b.lights,
        pairs: a.pairs + b.pairs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_are_padded_to_pairs_and_contiguous() {
        use glam::DVec3;
        let point = |range: Option<f64>| Light {
            kind: LightKind::Point {
                position: DVec3::ZERO,
            },
            color: DVec3::ONE,
            range,
            falloff: Falloff::InverseSquare,
        };
        let spot = |range: Option<f64>| Light {
            kind: LightKind::Spot {
                position: DVec3::ZERO,
                direction: DVec3::NEG_Y,
                cone_angle_deg: 60.0,
                exponent: 3.0,
            },
            color: DVec3::ONE,
            range,
            falloff: Falloff::None,
        };
        let lights = vec![
            spot(None),
            point(Some(2.0)),
            point(None),
            point(Some(1.0)),
            point(None),
            point(None),
            spot(Some(3.0)),
        ];
        let p = PackedLights::pack(&lights);
        assert_eq!(p.directional, Run::default());
        assert_eq!(p.plain_points, Run::default());
        assert_eq!((p.falloff_points.lights, p.falloff_points.pairs), (3, 2));
        assert_eq!((p.ranged_points.lights, p.ranged_points.pairs), (2, 1));
        assert_eq!(p.ranged_points.texel, p.falloff_points.texel + 8);
        assert_eq!(p.ranged_spots.texel, p.ranged_points.texel + 4);
        assert_eq!(p.falloff_spots.texel, p.ranged_spots.texel + 6);
        assert_eq!(p.plain_spots.texel, p.falloff_spots.texel);
        assert_eq!(p.plain_spots.lights, 1);
        assert_eq!(p.padding_texel, p.plain_spots.texel + 6);
        assert_eq!(p.texels.len() as u32, p.padding_texel + 3);
        assert_eq!(p.attenuated_points().pairs, 3);
        assert_eq!(p.attenuated_spots().pairs, 1);
        assert_eq!(p.ranged_begin(), 3);
        assert!(p.texels.len() as u64 <= light_texels(5, 2, 0));
        // The fourth falloff point record is padding.
        let t = p.falloff_points.texel as usize + 6;
        let pad: GpuPoint = bytemuck::cast([p.texels[t], p.texels[t + 1]]);
        assert_eq!(pad, GpuPoint::PADDING);
        // Ranged-local indices: points, then spots.
        assert_eq!(p.ranged_texel(1), p.ranged_points.texel + 2);
        assert_eq!(p.ranged_texel(2), p.ranged_spots.texel);
        let at = p.ranged_texel(2) as usize;
        let s: GpuSpot = bytemuck::cast([p.texels[at], p.texels[at + 1], p.texels[at + 2]]);
        assert_eq!(s.code, 4.0, "1 + n_L, positive without falloff");
    }

    /// Plain points pack two to a record; an odd one joins the points
    /// with falloff, as a light whose falloff factor is 1.
    #[test]
    fn plain_points_come_in_pairs() {
        use glam::DVec3;
        let plain = |x: f64| Light {
            kind: LightKind::Point {
                position: DVec3::new(x, 1.0, 2.0),
            },
            color: DVec3::new(0.1, 0.2, x),
            range: None,
            falloff: Falloff::None,
        };
        let lights: Vec<Light> = (0..5).map(|i| plain(i as f64)).collect();
        let groups = kind_groups(&lights);
        assert_eq!(
            (
                groups.get(LightGroup::PlainPoints).len(),
                groups.get(LightGroup::FalloffPoints).len()
            ),
            (4, 1)
        );
        let p = PackedLights::from_groups(&groups);
        assert_eq!((p.plain_points.lights, p.plain_points.pairs), (4, 2));
        assert_eq!(p.falloff_points.texel, p.plain_points.texel + 6);
        let t = p.plain_points.texel as usize + 3;
        let pair: GpuPointPair = bytemuck::cast([p.texels[t], p.texels[t + 1], p.texels[t + 2]]);
        assert_eq!(pair.position0, [2.0, 1.0, 2.0]);
        assert_eq!([pair.position1_x, pair.color1_b], [3.0, 3.0]);
        let odd: GpuPoint = bytemuck::cast([
            p.texels[p.falloff_points.texel as usize],
            p.texels[p.falloff_points.texel as usize + 1],
        ]);
        assert_eq!(
            (odd.position[0], odd.code, odd.inv_range_sq),
            (4.0, 1.0, 0.0)
        );
    }

    #[test]
    fn a_point_light_packs_its_range_and_falloff() {
        let l = Light {
            kind: LightKind::Point {
                position: glam::DVec3::ZERO,
            },
            color: glam::DVec3::ONE,
            range: Some(2.0),
            falloff: Falloff::InverseSquare,
        };
        let g = GpuPoint::pack(&l);
        assert_eq!(g.inv_range_sq, 0.25);
        assert_eq!(g.code, -1.0);
    }
}
