//! The PNGs the command line draws itself (heat maps, the bench plot),
//! written atomically as the library writes its own files.

use std::path::Path;

/// Writes an 8-bit RGB picture as a PNG file, atomically.
pub fn write(path: &Path, picture: &image::RgbImage) -> vkshade::Result<vkshade::WrittenFile> {
    vkshade::write_atomic(path, |w| {
        picture
            .write_to(w, image::ImageFormat::Png)
            .map_err(|e| vkshade::Error::io(path, std::io::Error::other(e)))
    })
}
