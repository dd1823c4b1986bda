//! What every EXR file vkshade reads or writes shares, on the `exr` crate:
//! the size limit checked before any pixel is allocated, the mapping of
//! the `exr` crate's errors, names and attributes as UTF-8, and the atomic
//! write of a finished image. The files themselves live with what they
//! hold: rendered images in `image/exr.rs`, G-buffers in `gbuffer/exr.rs`.
//!
//! OpenEXR stores names and text attributes as bytes; Blender and OpenEXR's
//! own tools put UTF-8 there. The `exr` crate's `Text` conversions read
//! those bytes as Latin-1 and panic on writing anything else, so vkshade
//! converts through the raw bytes instead: a view layer called `Vue_é` in
//! Blender is `Vue_é` in a scene file too, and a scene path in any script
//! never makes a write panic.

mod attribute_order;
mod stream;
mod zip;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use ::exr::meta::attribute::Text;

use crate::error::{Error, Result};
pub(crate) use stream::{Rows, RowsWriter, write_layer};

/// The default largest image accepted, in pixels (16384 × 16384), for the
/// display window and for every part's data window.
pub const MAX_PIXELS: u64 = 16384 * 16384;

/// What an EXR file read by vkshade may claim in its headers: checked
/// before any pixel is allocated, so that a header claiming billions of
/// pixels fails with a message rather than an allocation failure. Given
/// to each read, so that two readers in one process may differ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct ExrLimits {
    /// The largest display or data window of any part, in pixels.
    pub max_pixels: u64,
}

impl Default for ExrLimits {
    fn default() -> Self {
        ExrLimits {
            max_pixels: MAX_PIXELS,
        }
    }
}

impl ExrLimits {
    /// Limits with at most `max_pixels` pixels a window.
    pub const fn with_max_pixels(max_pixels: u64) -> ExrLimits {
        ExrLimits { max_pixels }
    }
}

/// An EXR file's bytes: a file, or bytes in memory named by a label.
#[derive(Debug, Clone)]
pub(crate) enum ExrSource {
    File(PathBuf),
    Bytes { label: PathBuf, bytes: Arc<[u8]> },
}

/// A seekable reader of either kind of source.
pub(crate) trait ReadSeek: std::io::Read + std::io::Seek + Send {}
impl<T: std::io::Read + std::io::Seek + Send> ReadSeek for T {}

impl ExrSource {
    /// What messages name: the file's path, or the bytes' label.
    pub fn path(&self) -> &Path {
        match self {
            ExrSource::File(path) => path,
            ExrSource::Bytes { label, .. } => label,
        }
    }

    /// A buffered reader from the start.
    pub fn reader(&self) -> Result<Box<dyn ReadSeek>> {
        Ok(match self {
            ExrSource::File(path) => {
                let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
                Box::new(std::io::BufReader::new(file))
            }
            ExrSource::Bytes { bytes, .. } => Box::new(std::io::Cursor::new(bytes.clone())),
        })
    }

    /// The file's headers, read once and checked against `limits`.
    pub fn headers(&self, limits: &ExrLimits) -> Result<::exr::meta::MetaData> {
        let path = self.path();
        let meta = ::exr::meta::MetaData::read_from_buffered(self.reader()?, false)
            .map_err(|e| header_error(path, e))?;
        check_headers(path, &meta, limits)?;
        Ok(meta)
    }
}

/// A file whose pixel data could not be read (its headers were read
/// first, by [`check_size`]).
pub(crate) fn read_error(path: &Path, e: ::exr::error::Error) -> Error {
    read_error_in(path, "pixel data", e)
}

/// A file whose headers could not be read.
fn header_error(path: &Path, e: ::exr::error::Error) -> Error {
    read_error_in(path, "header", e)
}

fn read_error_in(path: &Path, place: &str, e: ::exr::error::Error) -> Error {
    match e {
        ::exr::error::Error::Io(io) => Error::io(path, io),
        other => Error::Exr {
            path: path.to_path_buf(),
            message: format!("{place}: not a readable OpenEXR file: {other}"),
        },
    }
}

/// A file that could not be written.
pub(crate) fn write_error(path: &Path, e: ::exr::error::Error) -> Error {
    Error::Exr {
        path: path.to_path_buf(),
        message: format!("could not write: {e}"),
    }
}

/// Refuses headers whose windows are larger than `limits` allow.
pub(crate) fn check_headers(
    path: &Path,
    meta: &::exr::meta::MetaData,
    limits: &ExrLimits,
) -> Result<()> {
    let limit = limits.max_pixels;
    for (i, header) in meta.headers.iter().enumerate() {
        let display = header.shared_attributes.display_window.size;
        let data = header.layer_size;
        for (what, size) in [("display window", display), ("data window", data)] {
            if size.0 as u64 * size.1 as u64 > limit {
                return Err(Error::input(
                    path.display().to_string(),
                    format!("part {i} header"),
                    format!(
                        "the {what} is {}x{} = {} pixels, more than the {limit} allowed \
                         (--max-pixels); refused before reading any pixel",
                        size.0,
                        size.1,
                        size.0 as u64 * size.1 as u64
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// EXR text as a string, its bytes read as UTF-8 (invalid bytes replaced).
pub(crate) fn to_string(text: &Text) -> String {
    String::from_utf8_lossy(text.as_slice()).into_owned()
}

/// A string as EXR text, stored as its UTF-8 bytes.
pub(crate) fn text(s: &str) -> Text {
    Text::from_bytes_unchecked(s.as_bytes().into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_round_trips_utf8_that_the_crate_would_refuse() {
        for s in [
            "R",
            "View Layer.001.Normal.X",
            "Vue_é.IndexMA.X",
            "場景/scene.json",
        ] {
            assert_eq!(to_string(&text(s)), s);
        }
        assert_eq!(text("é").as_slice(), &[0xc3, 0xa9]);
    }
}
