//! A tile's list written as the shader reads it: copies of its lights'
//! records, each of a known length, padded to a whole pair.

use crate::gpu::pack::lights::PackedLights;
use crate::gpu::types::{GpuPoint, GpuSpot, Texel};

/// Writes the records of ranged lights `locals` (all points or all spots)
/// at the start of `out`, padded to a whole pair; returns the texels.
pub(super) fn write_records(
    out: &mut [Texel],
    lights: &PackedLights,
    locals: &[u32],
    spots: bool,
) -> usize {
    if spots {
        let first = lights.ranged_points.lights;
        let records = &lights.texels[lights.ranged_spots.texel as usize..];
        let pad: [Texel; 3] = bytemuck::cast(GpuSpot::PADDING);
        copy_records(out, records, first, locals, pad)
    } else {
        let records = &lights.texels[lights.ranged_points.texel as usize..];
        let pad: [Texel; 2] = bytemuck::cast(GpuPoint::PADDING);
        copy_records(out, records, 0, locals, pad)
    }
}

/// [`write_records`] for records `N` texels long, the first of them
/// light `first`'s: a copy of known length each (a copy of a length
/// looked up per light was a library call each).
fn copy_records<const N: usize>(
    out: &mut [Texel],
    records: &[Texel],
    first: u32,
    locals: &[u32],
    pad: [Texel; N],
) -> usize {
    let texels = N * locals.len().next_multiple_of(2);
    assert!(out.len() >= texels, "room for a list's records");
    let mut chunks = out.chunks_exact_mut(N);
    for (&l, out) in locals.iter().zip(&mut chunks) {
        let at = (l - first) as usize * N;
        out.copy_from_slice(&records[at..at + N]);
    }
    if locals.len() % 2 == 1 {
        chunks
            .next()
            .expect("room for the padding")
            .copy_from_slice(&pad);
    }
    texels
}
