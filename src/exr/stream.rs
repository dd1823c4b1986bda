//! Writing an EXR band by band ([`RowsWriter`]): rows arrive from the top
//! in bands of any height; a thread cuts them into the file's blocks (16
//! lines for ZIP, 32 for PIZ, 1 for ZIPS, RLE and none), compresses them
//! in parallel (ZIP and ZIPS here, with zlib-rs; the others with the
//! `exr` crate's compressors) and writes the chunks in order (`exr::block`'s
//! chunk writer), holding only the rows of a block not yet complete. Each
//! band is compressed before [`RowsWriter::push`] returns: compressing
//! while the next band shades would share the cores with a CPU device
//! (lavapipe), whose dispatches wait for their slowest thread (measured:
//! 4× the device time at 8192², docs/batch.md). A whole image is written
//! as one band ([`write_layer`]), so a file written band by band is the
//! one written whole from the same rows, byte for byte; it appears
//! atomically (`output::write_atomic`) or not at all.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use ::exr::block::BlockIndex;
use ::exr::block::UncompressedBlock;
use ::exr::block::writer::ChunksWriter;
use ::exr::math::Vec2;
use ::exr::meta::header::Header;
use ::exr::prelude::FlatSamples;
use rayon::prelude::*;
use smallvec::smallvec;

use super::attribute_order::InNameOrder;
use super::write_error;
use super::zip::{ZIP_BATCH_BLOCKS, zip_chunk, zip_level};
use crate::error::{Error, Result};
use crate::output::{WrittenFile, write_atomic};

/// Rows `y0..y0 + rows` of every channel, in the header's channel order,
/// each `rows × width` samples row-major.
pub(crate) struct Rows {
    pub y0: usize,
    pub rows: usize,
    pub channels: Vec<FlatSamples>,
}

/// An EXR file of one part written band by band from another thread.
pub(crate) struct RowsWriter {
    path: PathBuf,
    sender: Option<SyncSender<Rows>>,
    /// Told when a band's blocks are written.
    done: Receiver<()>,
    thread: Option<JoinHandle<Result<WrittenFile>>>,
    width: usize,
    height: usize,
    /// The channels' sample types, in order.
    types: Vec<::exr::meta::attribute::SampleType>,
    /// Rows given so far.
    next_row: usize,
}

impl RowsWriter {
    /// Starts writing `path` as `header` describes (one scanline part,
    /// increasing line order); the rows follow with [`RowsWriter::push`].
    pub fn start(path: &Path, header: Header) -> Result<RowsWriter> {
        let (width, height) = (header.layer_size.0, header.layer_size.1);
        let types = header.channels.list.iter().map(|c| c.sample_type).collect();
        let (sender, receiver) = sync_channel::<Rows>(0);
        let (written, done) = sync_channel::<()>(1);
        let owned = path.to_path_buf();
        let thread = std::thread::Builder::new()
            .name("vkshade exr writer".into())
            .spawn(move || write_rows(&owned, header, receiver, written))
            .map_err(|e| Error::io(path, e))?;
        Ok(RowsWriter {
            path: path.to_path_buf(),
            sender: Some(sender),
            done,
            thread: Some(thread),
            width,
            height,
            types,
            next_row: 0,
        })
    }

    /// The next rows, below those given before: a band that does not
    /// start where the last one ended is refused, not written elsewhere.
    pub fn push(&mut self, rows: Rows) -> Result<()> {
        if rows.y0 != self.next_row {
            return Err(Error::input(
                self.path.display().to_string(),
                format!("rows {}..{}", rows.y0, rows.y0 + rows.rows),
                format!(
                    "bands are written in order from the top: the next starts at row {}",
                    self.next_row
                ),
            ));
        }
        let fits = rows.channels.len() == self.types.len()
            && rows
                .channels
                .iter()
                .zip(&self.types)
                .all(|(c, ty)| c.len() == rows.rows * self.width && sample_type(c) == *ty);
        if !fits || self.next_row + rows.rows > self.height {
            return Err(Error::Internal(format!(
                "{}: {} rows that do not fit the image being written (rows {} of {})",
                self.path.display(),
                rows.rows,
                self.next_row,
                self.height
            )));
        }
        self.next_row += rows.rows;
        let sent = self.sender.as_ref().map(|s| s.send(rows));
        match sent.map(|s| s.map(|()| self.done.recv())) {
            Some(Ok(Ok(()))) => Ok(()),
            // The writer stopped: its error says why.
            _ => Err(self.join().err().unwrap_or_else(|| {
                Error::Internal(format!("{}: the writer stopped early", self.path.display()))
            })),
        }
    }

    /// Waits for the file to be complete and in place; every row must have
    /// been given.
    pub fn finish(mut self) -> Result<WrittenFile> {
        if self.next_row != self.height {
            return Err(Error::Internal(format!(
                "{}: finished after {} rows of {}",
                self.path.display(),
                self.next_row,
                self.height
            )));
        }
        self.join()?
            .ok_or_else(|| Error::Internal(format!("{}: finished twice", self.path.display())))
    }

    /// Ends the writer thread: the file it wrote, `None` if it had ended.
    fn join(&mut self) -> Result<Option<WrittenFile>> {
        self.sender = None;
        match self.thread.take() {
            Some(t) => t
                .join()
                .unwrap_or_else(|p| std::panic::resume_unwind(p))
                .map(Some),
            None => Ok(None),
        }
    }
}

impl Drop for RowsWriter {
    /// A writer dropped before it finished leaves no file: the thread sees
    /// its rows end early and removes what it wrote.
    fn drop(&mut self) {
        let _ = self.join();
    }
}

fn sample_type(samples: &FlatSamples) -> ::exr::meta::attribute::SampleType {
    use ::exr::meta::attribute::SampleType;
    match samples {
        FlatSamples::F16(_) => SampleType::F16,
        FlatSamples::F32(_) => SampleType::F32,
        FlatSamples::U32(_) => SampleType::U32,
    }
}

/// The writer thread: receives rows until the image is complete, and
/// writes its blocks as they fill.
fn write_rows(
    path: &Path,
    header: Header,
    receiver: Receiver<Rows>,
    written: SyncSender<()>,
) -> Result<WrittenFile> {
    let (width, height) = (header.layer_size.0, header.layer_size.1);
    let lines = header.compression.scan_lines_per_block();
    let zip = zip_level(header.compression);
    let y_offset = header.own_attributes.layer_position.y() as i64;
    let mut ended_early = false;
    // The header's own attributes, which the `exr` crate writes last and
    // in no fixed order, go in name order.
    let own: Vec<Vec<u8>> = (header.own_attributes.other.keys())
        .chain(header.shared_attributes.other.keys())
        .map(|name| name.as_slice().to_vec())
        .collect();
    let written = write_atomic(path, |w| {
        let w = InNameOrder::new(w, own);
        ::exr::block::write(w, smallvec![header], true, |meta, chunks| {
            let mut next = || match receiver.recv() {
                Ok(rows) => Ok(rows),
                Err(_) => {
                    ended_early = true;
                    Err(::exr::error::Error::Aborted)
                }
            };
            // Band after band: the band's complete blocks handed to
            // `blocks`, written before the caller is told.
            let mut bands = |blocks: &mut dyn FnMut(&mut Pending) -> ::exr::error::UnitResult| {
                let mut pending = Pending::new(width, lines);
                while pending.y < height {
                    pending.add(next()?);
                    blocks(&mut pending)?;
                    pending.consume();
                    let _ = written.send(());
                }
                Ok(())
            };
            if let Some(level) = zip {
                return bands(&mut |pending| loop {
                    // A bounded batch of blocks at a time, compressed in
                    // parallel and written in order.
                    let batch: Vec<_> = std::iter::from_fn(|| pending.block(height))
                        .take(ZIP_BATCH_BLOCKS)
                        .collect();
                    if batch.is_empty() {
                        return Ok(());
                    }
                    let compressed: Vec<_> = batch
                        .into_par_iter()
                        .map(|(index, block)| (index, zip_chunk(block, y_offset, level)))
                        .collect();
                    for (index, chunk) in compressed {
                        chunks.write_chunk(index, chunk?)?;
                    }
                });
            }
            if let Some(mut compressor) = chunks.parallel_blocks_compressor(&meta) {
                return bands(&mut |pending| {
                    while let Some((index, block)) = pending.block(height) {
                        compressor.add_block_to_compression_queue(index, block)?;
                    }
                    compressor.write_all_queued_chunks()
                });
            }
            let mut compressor = chunks.sequential_blocks_compressor(&meta);
            bands(&mut |pending| {
                while let Some((index, block)) = pending.block(height) {
                    compressor.compress_block(index, block)?;
                }
                Ok(())
            })
        })
        .map_err(|e| write_error(path, e))
    });
    if ended_early {
        // The caller stopped giving rows (its own error says why); the
        // temporary file is gone.
        return Err(Error::Internal(format!(
            "{}: the image's rows stopped before its end",
            path.display()
        )));
    }
    written
}

/// Writes a whole image of one scanline layer to `path`, as the rows
/// writer writes it band by band: the same file, byte for byte.
pub(crate) fn write_layer(
    path: &Path,
    layer: ::exr::image::Layer<::exr::image::AnyChannels<FlatSamples>>,
) -> Result<WrittenFile> {
    use ::exr::image::write::layers::WritableLayers;
    let image = ::exr::image::Image::from_layer(layer);
    let header = image
        .layer_data
        .infer_headers(&image.attributes)
        .pop()
        .ok_or_else(|| Error::Internal("an image with no header".into()))?;
    let rows = image.layer_data.size.height();
    let channels = image
        .layer_data
        .channel_data
        .list
        .into_iter()
        .map(|c| c.sample_data)
        .collect();
    let mut writer = RowsWriter::start(path, header)?;
    writer.push(Rows {
        y0: 0,
        rows,
        channels,
    })?;
    writer.finish()
}

/// Rows received and not yet written: the channels' samples from row
/// `y`, of which the first `used` rows are in blocks already.
struct Pending {
    width: usize,
    lines: usize,
    channels: Vec<FlatSamples>,
    /// The frame row of the first pending row.
    y: usize,
    rows: usize,
    used: usize,
    /// The next block's index in the part, in increasing y.
    index: usize,
}

impl Pending {
    fn new(width: usize, lines: usize) -> Pending {
        Pending {
            width,
            lines: lines.max(1),
            channels: Vec::new(),
            y: 0,
            rows: 0,
            used: 0,
            index: 0,
        }
    }

    fn add(&mut self, rows: Rows) {
        if self.channels.is_empty() {
            self.channels = rows.channels;
        } else {
            for (to, from) in self.channels.iter_mut().zip(rows.channels) {
                match (to, from) {
                    (FlatSamples::F16(a), FlatSamples::F16(b)) => a.extend(b),
                    (FlatSamples::F32(a), FlatSamples::F32(b)) => a.extend(b),
                    (FlatSamples::U32(a), FlatSamples::U32(b)) => a.extend(b),
                    _ => {} // checked by `push`
                }
            }
        }
        self.rows += rows.rows;
    }

    /// The next complete block (or the image's last, shorter one), in the
    /// layout `exr::block` compresses: for each line, each channel's
    /// samples in native byte order.
    fn block(&mut self, height: usize) -> Option<(usize, UncompressedBlock)> {
        let top = self.y + self.used;
        let left = self.rows - self.used;
        let n = self.lines.min(height - top);
        if left == 0 || left < n {
            return None;
        }
        let w = self.width;
        let bytes: usize = self
            .channels
            .iter()
            .map(|c| match c {
                FlatSamples::F16(_) => 2,
                _ => 4,
            })
            .sum::<usize>()
            * w
            * n;
        let mut data = Vec::with_capacity(bytes);
        for line in self.used..self.used + n {
            let range = line * w..(line + 1) * w;
            for c in &self.channels {
                match c {
                    FlatSamples::F16(v) => {
                        for s in &v[range.clone()] {
                            data.extend_from_slice(&s.to_bits().to_ne_bytes());
                        }
                    }
                    FlatSamples::F32(v) => {
                        data.extend_from_slice(bytemuck::cast_slice(&v[range.clone()]))
                    }
                    FlatSamples::U32(v) => {
                        data.extend_from_slice(bytemuck::cast_slice(&v[range.clone()]))
                    }
                }
            }
        }
        let block = UncompressedBlock {
            index: BlockIndex {
                layer: 0,
                pixel_position: Vec2(0, top),
                pixel_size: Vec2(w, n),
                level: Vec2(0, 0),
            },
            data,
        };
        self.used += n;
        let index = self.index;
        self.index += 1;
        Some((index, block))
    }

    /// Drops the rows written, keeping those of a block not yet complete.
    fn consume(&mut self) {
        let samples = self.used * self.width;
        for c in &mut self.channels {
            match c {
                FlatSamples::F16(v) => drop(v.drain(..samples)),
                FlatSamples::F32(v) => drop(v.drain(..samples)),
                FlatSamples::U32(v) => drop(v.drain(..samples)),
            }
        }
        self.y += self.used;
        self.rows -= self.used;
        self.used = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ::exr::prelude::*;

    /// Channels of three sample types, `w × h`: smooth in the top half,
    /// noise (which ZIP cannot shrink) in the bottom half.
    fn channels(w: usize, h: usize) -> AnyChannels<FlatSamples> {
        let mut seed = 0x2545_f491u32;
        let mut noise = move || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed
        };
        let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
        for y in 0..h {
            for x in 0..w {
                if y < h / 2 {
                    a.push(half::f16::from_f32((x + y) as f32 * 0.25));
                    b.push(x as f32 * 0.5 - y as f32);
                    c.push((x * y) as u32);
                } else {
                    a.push(half::f16::from_bits(noise() as u16 & 0x7bff));
                    b.push(f32::from_bits(noise() & 0x7f7f_ffff));
                    c.push(noise());
                }
            }
        }
        AnyChannels::sort(smallvec![
            AnyChannel::new("A", FlatSamples::F16(a)),
            AnyChannel::new("B", FlatSamples::F32(b)),
            AnyChannel::new("C", FlatSamples::U32(c)),
        ])
    }

    /// Files compressed by our ZIP read back, through the `exr` crate's
    /// reader, as the samples written, bit for bit: ZIP and ZIPS, a last
    /// block shorter than the rest, and blocks stored as they are.
    #[test]
    fn zip_files_read_back_as_written() {
        let dir = tempfile::tempdir().unwrap();
        let (w, h) = (37, 41);
        for compression in [Compression::ZIP16, Compression::ZIP1] {
            let path = dir.path().join("zip.exr");
            let layer = Layer::new(
                (w, h),
                LayerAttributes::default(),
                Encoding {
                    compression,
                    blocks: Blocks::ScanLines,
                    line_order: LineOrder::Increasing,
                },
                channels(w, h),
            );
            write_layer(&path, layer).unwrap();
            let read = read_all_flat_layers_from_file(&path).unwrap();
            let got = &read.layer_data[0];
            assert_eq!(got.encoding.compression, compression);
            let want = channels(w, h);
            for (g, e) in got.channel_data.list.iter().zip(&want.list) {
                assert_eq!(g.name, e.name);
                let bits = |s: &FlatSamples| -> Vec<u32> {
                    match s {
                        FlatSamples::F16(v) => v.iter().map(|x| x.to_bits() as u32).collect(),
                        FlatSamples::F32(v) => v.iter().map(|x| x.to_bits()).collect(),
                        FlatSamples::U32(v) => v.clone(),
                    }
                };
                assert_eq!(
                    bits(&g.sample_data),
                    bits(&e.sample_data),
                    "{compression:?}"
                );
            }
        }
    }

    /// A header's own attributes come out in name order, so that the same
    /// image and attributes make the same file, byte for byte (the `exr`
    /// crate writes them from a `HashMap`, in an order that changes from
    /// map to map).
    #[test]
    fn the_same_image_makes_the_same_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let (w, h) = (19, 23);
        let names = [
            "vkshade/scene",
            "vkshade/device",
            "a",
            "zz",
            "vkshade/version",
            "m",
        ];
        let files: Vec<Vec<u8>> = (0..6)
            .map(|k| {
                let mut attributes = LayerAttributes::default();
                for (i, name) in names.iter().enumerate() {
                    attributes.other.insert(
                        Text::from(*name),
                        AttributeValue::Text(Text::from(format!("value {i}").as_str())),
                    );
                }
                attributes.software_name = Some(Text::from("vkshade"));
                let layer =
                    Layer::new((w, h), attributes, Encoding::SMALL_LOSSLESS, channels(w, h));
                let path = dir.path().join(format!("{k}.exr"));
                write_layer(&path, layer).unwrap();
                std::fs::read(&path).unwrap()
            })
            .collect();
        for f in &files[1..] {
            assert!(f == &files[0], "two writes of one image differ");
        }
        let mut sorted = names.map(str::as_bytes);
        sorted.sort();
        let at = |name: &[u8]| {
            let mut key = name.to_vec();
            key.push(0);
            files[0]
                .windows(key.len())
                .position(|w| w == key)
                .expect("the attribute is in the header")
        };
        let places: Vec<usize> = sorted.iter().map(|n| at(n)).collect();
        assert!(places.is_sorted(), "in name order: {places:?}");
        let read = read_all_flat_layers_from_file(dir.path().join("0.exr")).unwrap();
        let other = &read.layer_data[0].attributes.other;
        for (i, name) in names.iter().enumerate() {
            assert_eq!(
                other.get(&Text::from(*name)),
                Some(&AttributeValue::Text(Text::from(
                    format!("value {i}").as_str()
                )))
            );
        }
    }
}
