//! Writing an EXR band by band ([`RowsWriter`]): rows arrive from the top
//! in bands of any height; a thread cuts them into the file's blocks (16
//! lines for ZIP, 32 for PIZ, 1 for ZIPS, RLE and none), compresses them
//! in parallel and writes the chunks in order (`exr::block`'s chunk
//! writer), holding only the rows of a block not yet complete. Each band
//! is compressed before [`RowsWriter::push`] returns: compressing while
//! the next band shades would share the cores with a CPU device
//! (lavapipe), whose dispatches wait for their slowest thread (measured:
//! 4× the device time at 8192², docs/batch.md). The file is
//! the one the whole-image writer makes from the same rows, byte for byte,
//! and it appears atomically (`output::write_atomic`) or not at all.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use ::exr::block::BlockIndex;
use ::exr::block::UncompressedBlock;
use ::exr::block::writer::ChunksWriter;
use ::exr::math::Vec2;
use ::exr::meta::header::Header;
use ::exr::prelude::FlatSamples;
use smallvec::smallvec;

use super::write_error;
use crate::error::{Error, Result};
use crate::output::write_atomic;

/// Rows of every channel, in the header's channel order, each `rows ×
/// width` samples row-major.
pub(crate) struct Rows {
    pub rows: usize,
    pub channels: Vec<FlatSamples>,
}

/// An EXR file of one part written band by band from another thread.
pub(crate) struct RowsWriter {
    path: PathBuf,
    sender: Option<SyncSender<Rows>>,
    /// Told when a band's blocks are written.
    done: Receiver<()>,
    thread: Option<JoinHandle<Result<()>>>,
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

    /// The next rows, below those given before.
    pub fn push(&mut self, rows: Rows) -> Result<()> {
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
    pub fn finish(mut self) -> Result<()> {
        if self.next_row != self.height {
            return Err(Error::Internal(format!(
                "{}: finished after {} rows of {}",
                self.path.display(),
                self.next_row,
                self.height
            )));
        }
        self.join()
    }

    fn join(&mut self) -> Result<()> {
        self.sender = None;
        match self.thread.take() {
            Some(t) => t.join().unwrap_or_else(|p| std::panic::resume_unwind(p)),
            None => Ok(()),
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
) -> Result<()> {
    let (width, height) = (header.layer_size.0, header.layer_size.1);
    let lines = header.compression.scan_lines_per_block();
    let mut ended_early = false;
    let written = write_atomic(path, |w| {
        ::exr::block::write(w, smallvec![header], true, |meta, chunks| {
            let mut pending = Pending::new(width, lines);
            let mut next = || match receiver.recv() {
                Ok(rows) => Ok(rows),
                Err(_) => {
                    ended_early = true;
                    Err(::exr::error::Error::Aborted)
                }
            };
            if let Some(mut compressor) = chunks.parallel_blocks_compressor(&meta) {
                while pending.y < height {
                    pending.add(next()?);
                    while let Some((index, block)) = pending.block(height) {
                        compressor.add_block_to_compression_queue(index, block)?;
                    }
                    compressor.write_all_queued_chunks()?;
                    pending.consume();
                    let _ = written.send(());
                }
                return Ok(());
            }
            let mut compressor = chunks.sequential_blocks_compressor(&meta);
            while pending.y < height {
                pending.add(next()?);
                while let Some((index, block)) = pending.block(height) {
                    compressor.compress_block(index, block)?;
                }
                pending.consume();
                let _ = written.send(());
            }
            Ok(())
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
