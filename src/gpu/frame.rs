//! The buffers a frame is shaded with: the frame's lights and materials,
//! and one band's G-buffer, tile lists, occupied tiles, colour, AOVs and
//! partial sums. They are kept between frames and grow when a frame needs
//! more. Sizes come from the GPU structs, and every buffer the shader reads
//! as texels owns its view ([`TexelBuffer`]).

use std::sync::Arc;

use ash::vk;
use bytemuck::Zeroable;

use super::bindings::{self, Binding};
use super::buffer::{DeviceBuffer, Direction, StorageBuffer, TexelBuffer};
use super::context::Context;
use super::types::{GpuAov, GpuSums, TEXEL_BYTES, Texel, TileInfo};
use crate::error::Result;

/// A colour texel: RGBA in f32.
const COLOR_BYTES: u64 = std::mem::size_of::<[f32; 4]>() as u64;
const AOV_BYTES: u64 = std::mem::size_of::<GpuAov>() as u64;

/// Which of the host's writes a submission copies to the device.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Uploads {
    /// The band's pixels and per-pixel colours.
    pub pixels: bool,
    /// Its occupied tiles.
    pub occupied: bool,
    /// The frame's lights, materials and spectra.
    pub frame: bool,
    /// Host-built tile lists (or a frame's placeholder lists).
    pub lists: bool,
}

pub(super) struct FrameBuffers {
    pub pixels: TexelBuffer,
    pub lights: TexelBuffer,
    pub materials: TexelBuffer,
    pub tile_info: TexelBuffer,
    pub tile_lights: TexelBuffer,
    pub occupied: TexelBuffer,
    /// The band's per-pixel colours: two texels a pixel (diffuse, specular),
    /// or one zero texel when the G-buffer has none.
    pub colors: TexelBuffer,
    /// Spectral frames: each light's spectrum, and the frame's spectral
    /// constants (observer, Smits' basis, background, material spectra);
    /// one zero texel each in RGB frames.
    pub light_spectra: TexelBuffer,
    pub spectral_data: TexelBuffer,
    color: StorageBuffer,
    aovs: StorageBuffer,
    partial: StorageBuffer,
    /// Spectral frames: the band's band values and partial band sums.
    spectrum: StorageBuffer,
    partial_spectrum: StorageBuffer,
}

impl FrameBuffers {
    pub fn new() -> FrameBuffers {
        let rgba32f = vk::Format::R32G32B32A32_SFLOAT;
        FrameBuffers {
            pixels: TexelBuffer::new("the G-buffer band", rgba32f, TEXEL_BYTES),
            lights: TexelBuffer::new("the light buffer", rgba32f, TEXEL_BYTES),
            materials: TexelBuffer::new("the material buffer", rgba32f, TEXEL_BYTES),
            tile_info: TexelBuffer::new(
                "the tile lists",
                vk::Format::R32G32B32A32_UINT,
                std::mem::size_of::<TileInfo>() as u64,
            ),
            tile_lights: TexelBuffer::new("the tile light lists", rgba32f, TEXEL_BYTES),
            occupied: TexelBuffer::new("the occupied tiles", vk::Format::R32_UINT, 4),
            colors: TexelBuffer::new("the per-pixel colours band", rgba32f, TEXEL_BYTES),
            light_spectra: TexelBuffer::new("the light spectra", rgba32f, TEXEL_BYTES),
            spectral_data: TexelBuffer::new("the spectral constants", rgba32f, TEXEL_BYTES),
            color: StorageBuffer::new("the colour band", Direction::Download),
            aovs: StorageBuffer::new("the AOV band", Direction::Download),
            partial: StorageBuffer::new("the partial sums", Direction::DeviceOnly),
            spectrum: StorageBuffer::new("the band values", Direction::Download),
            partial_spectrum: StorageBuffer::new("the partial band sums", Direction::DeviceOnly),
        }
    }

    /// Sizes the band-value buffers for bands of `band_pixels` with
    /// `spectrum_texels` texels of bands each (0: an RGB frame, placeholders)
    /// and `partial_spectra` per-band sums a pixel, shaded in `windows`
    /// dispatches.
    pub fn size_spectral(
        &mut self,
        ctx: &Arc<Context>,
        band_pixels: u64,
        (spectrum_texels, partial_spectra): (u32, u32),
        windows: u32,
    ) -> Result<()> {
        let t = spectrum_texels.max(1) as u64;
        let pixels = if spectrum_texels > 0 { band_pixels } else { 1 };
        self.spectrum.ensure(ctx, pixels * t * COLOR_BYTES)?;
        let partial = if spectrum_texels > 0 && windows > 1 {
            band_pixels
        } else {
            1
        };
        self.partial_spectrum
            .ensure(ctx, partial * partial_spectra as u64 * t * COLOR_BYTES)
    }

    /// A band's band values, `pixels × spectrum_texels` texels.
    pub fn spectrum(&mut self, texels: usize) -> Result<&[[f32; 4]]> {
        let bytes = &self.spectrum.get_mut()?.host_bytes()[..texels * COLOR_BYTES as usize];
        Ok(bytemuck::cast_slice(bytes))
    }

    /// Sizes the output buffers for bands of `band_pixels`; without `aovs`,
    /// the AOV buffer stays a placeholder.
    pub fn size_outputs(&mut self, ctx: &Arc<Context>, band_pixels: u64, aovs: bool) -> Result<()> {
        self.color.ensure(ctx, band_pixels * COLOR_BYTES)?;
        let aov_pixels = if aovs { band_pixels } else { 1 };
        self.aovs.ensure(ctx, aov_pixels * AOV_BYTES)
    }

    /// Sizes the partial sums for a band of `pixels` shaded in `windows`
    /// dispatches (one needs none: a placeholder then).
    pub fn size_partial(&mut self, ctx: &Arc<Context>, pixels: u64, windows: u32) -> Result<()> {
        let sums = if windows > 1 { pixels } else { 1 };
        self.partial
            .ensure(ctx, sums * std::mem::size_of::<GpuSums>() as u64)
    }

    /// Placeholder lists for a frame that does not cull: the shader reads
    /// none, but the bindings need targets.
    pub fn no_lists(&mut self, ctx: &Arc<Context>) -> Result<()> {
        self.tile_info.fill(ctx, &[TileInfo::zeroed()])?;
        self.tile_lights.fill(ctx, &[Texel::default()])
    }

    /// The shading pipeline's bindings, to these buffers (the lists to
    /// `lists`, the device's, when the band's are built there).
    pub fn bindings(&self, lists: Option<(Binding, Binding)>) -> Result<bindings::Shade> {
        let (tile_info, tile_lights) = match lists {
            Some(lists) => lists,
            None => (
                Binding::texels(&self.tile_info)?,
                Binding::texels(&self.tile_lights)?,
            ),
        };
        Ok(bindings::Shade {
            pixel_texels: Binding::texels(&self.pixels)?,
            light_texels: Binding::texels(&self.lights)?,
            material_texels: Binding::texels(&self.materials)?,
            color: Binding::storage(self.color.get()?),
            aovs: Binding::storage(self.aovs.get()?),
            tile_info,
            tile_lights,
            partial: Binding::storage(self.partial.get()?),
            occupied_tiles: Binding::texels(&self.occupied)?,
            pixel_colors: Binding::texels(&self.colors)?,
            light_spectra: Binding::texels(&self.light_spectra)?,
            spectral_data: Binding::texels(&self.spectral_data)?,
            spectrum: Binding::storage(self.spectrum.get()?),
            partial_spectrum: Binding::storage(self.partial_spectrum.get()?),
        })
    }

    /// Records the staging copies of what the host wrote (`what`) where
    /// the device's memory is not the host's; returns whether it recorded
    /// any.
    pub fn record_uploads(
        &self,
        device: &ash::Device,
        cmd: vk::CommandBuffer,
        what: Uploads,
    ) -> bool {
        let mut staged = false;
        if what.pixels {
            staged |= self.pixels.record_copy(device, cmd);
            staged |= self.colors.record_copy(device, cmd);
        }
        if what.occupied {
            staged |= self.occupied.record_copy(device, cmd);
        }
        if what.frame {
            staged |= self.lights.record_copy(device, cmd);
            staged |= self.materials.record_copy(device, cmd);
            staged |= self.light_spectra.record_copy(device, cmd);
            staged |= self.spectral_data.record_copy(device, cmd);
        }
        if what.lists {
            staged |= self.tile_info.record_copy(device, cmd);
            staged |= self.tile_lights.record_copy(device, cmd);
        }
        staged
    }

    /// The output buffers a band's results come back through, with the
    /// bytes of `pixels` of each.
    pub fn outputs(
        &self,
        pixels: u64,
        aovs: bool,
        spectrum_texels: u32,
    ) -> Result<Vec<(&DeviceBuffer, u64)>> {
        let mut out = vec![(self.color.get()?, pixels * COLOR_BYTES)];
        if aovs {
            out.push((self.aovs.get()?, pixels * AOV_BYTES));
        }
        if spectrum_texels > 0 {
            let bytes = pixels * spectrum_texels as u64 * COLOR_BYTES;
            out.push((self.spectrum.get()?, bytes));
        }
        Ok(out)
    }

    /// A band's colour, `pixels` of it, as the device left it.
    pub fn color(&mut self, pixels: usize) -> Result<&[[f32; 4]]> {
        let bytes = &self.color.get_mut()?.host_bytes()[..pixels * COLOR_BYTES as usize];
        Ok(bytemuck::cast_slice(bytes))
    }

    /// A band's AOVs, `pixels` of them.
    pub fn aovs(&mut self, pixels: usize) -> Result<&[GpuAov]> {
        let bytes = &self.aovs.get_mut()?.host_bytes()[..pixels * AOV_BYTES as usize];
        Ok(bytemuck::cast_slice(bytes))
    }
}
