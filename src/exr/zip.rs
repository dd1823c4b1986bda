//! OpenEXR's ZIP compression of one block, done here with zlib-rs
//! (`flate2`), which deflates a 1080p frame's blocks about 1.4 times as
//! fast as the `exr` crate's miniz_oxide, into files 0.2-3% larger
//! (docs/performance.md). The writer (`stream.rs`) compresses ZIP and ZIPS
//! blocks this way and hands other compressions to the `exr` crate.

use ::exr::block::UncompressedBlock;

/// The zlib level of vkshade's own ZIP compression: OpenEXR's default, and
/// the `exr` crate's.
const ZIP_LEVEL: u32 = 4;

/// Blocks compressed at a time: enough to keep every core busy, few enough
/// that a band's compressed chunks are not all held at once.
pub(super) const ZIP_BATCH_BLOCKS: usize = 64;

/// The zlib level at which this writer compresses blocks itself, where it
/// does: ZIP and ZIPS, whose bytes are little-endian here as in the file.
/// Other compressions go to `exr`'s compressors.
pub(super) fn zip_level(compression: ::exr::compression::Compression) -> Option<u32> {
    use ::exr::compression::Compression;
    let zip = matches!(compression, Compression::ZIP16 | Compression::ZIP1);
    (zip && cfg!(target_endian = "little")).then_some(ZIP_LEVEL)
}

/// A block compressed as OpenEXR's ZIP compresses one: its bytes split in
/// two halves (those at even offsets, then those at odd ones), each byte
/// replaced by its difference from the one before plus 128, and the
/// result zlib-compressed; a block that does not get smaller is stored
/// as it is, which is how a reader tells the two apart.
pub(super) fn zip_chunk(
    block: UncompressedBlock,
    y_offset: i64,
    level: u32,
) -> ::exr::error::Result<::exr::block::chunk::Chunk> {
    use ::exr::block::chunk::{Chunk, CompressedBlock, CompressedScanLineBlock};
    use std::io::Write;
    let raw = block.data;
    let n = raw.len();
    let mut split = vec![0u8; n];
    let (even, odd) = split.split_at_mut(n.div_ceil(2));
    for (i, pair) in raw.chunks(2).enumerate() {
        even[i] = pair[0];
        if let Some(&b) = pair.get(1) {
            odd[i] = b;
        }
    }
    for i in (1..n).rev() {
        split[i] = split[i].wrapping_sub(split[i - 1]).wrapping_add(128);
    }
    let mut encoder =
        flate2::write::ZlibEncoder::new(Vec::with_capacity(n / 2), flate2::Compression::new(level));
    encoder.write_all(&split)?;
    let compressed = encoder.finish()?;
    let y = block.index.pixel_position.y() as i64 + y_offset;
    Ok(Chunk {
        layer_index: block.index.layer,
        compressed_block: CompressedBlock::ScanLine(CompressedScanLineBlock {
            y_coordinate: i32::try_from(y)
                .map_err(|_| ::exr::error::Error::Invalid("a block's line beyond i32".into()))?,
            compressed_pixels_le: if compressed.len() < n {
                compressed
            } else {
                raw
            },
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ::exr::block::BlockIndex;
    use ::exr::math::Vec2;

    /// A block that ZIP shrinks is stored compressed; one that it does not
    /// is stored as it is, as OpenEXR requires.
    #[test]
    fn blocks_that_do_not_shrink_are_stored_as_they_are() {
        use ::exr::block::chunk::CompressedBlock;
        let block = |data: Vec<u8>| UncompressedBlock {
            index: BlockIndex {
                layer: 0,
                pixel_position: Vec2(0, 32),
                pixel_size: Vec2(data.len() / 4, 1),
                level: Vec2(0, 0),
            },
            data,
        };
        let stored = |data: Vec<u8>| match zip_chunk(block(data), 0, ZIP_LEVEL)
            .unwrap()
            .compressed_block
        {
            CompressedBlock::ScanLine(b) => {
                assert_eq!(b.y_coordinate, 32);
                b.compressed_pixels_le
            }
            _ => unreachable!("a scanline block"),
        };
        let smooth: Vec<u8> = (0..4096u32)
            .flat_map(|i| (i as f32).to_le_bytes())
            .collect();
        assert!(stored(smooth.clone()).len() < smooth.len() / 4);
        let mut seed = 99u32;
        let noise: Vec<u8> = (0..4096)
            .map(|_| {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (seed >> 24) as u8
            })
            .collect();
        assert_eq!(stored(noise.clone()), noise);
    }
}
