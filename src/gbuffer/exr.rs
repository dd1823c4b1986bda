//! What a G-buffer EXR file holds: the canonical channels (`P.*`, `N.*`,
//! `materialID`) or Blender's view-layer passes (`<layer>.Position.*`,
//! `<layer>.Normal.*`, `<layer>.IndexMA.X`), which view layers a file has,
//! and which part and channels a read takes. Reading is `exr_read.rs`,
//! writing `exr_write.rs`; both name channels through this module.

use std::path::Path;

use crate::error::{Error, Result};
use crate::exr as exrfile;

/// Blender's default view layer name.
pub const BLENDER_DEFAULT_LAYER: &str = "ViewLayer";

/// The channel names of the three quantities, and the two optional
/// colours, in one layout.
pub(super) struct Names {
    /// The Blender view layer, or `None` for the canonical names.
    pub layer: Option<String>,
    pub position: [String; 3],
    pub normal: [String; 3],
    pub material: String,
    pub albedo: [String; 3],
    pub gloss: [String; 3],
}

impl Names {
    pub(super) fn canonical() -> Names {
        Names {
            layer: None,
            position: ["P.X".into(), "P.Y".into(), "P.Z".into()],
            normal: ["N.X".into(), "N.Y".into(), "N.Z".into()],
            material: "materialID".into(),
            albedo: ["albedo.R".into(), "albedo.G".into(), "albedo.B".into()],
            gloss: ["gloss.R".into(), "gloss.G".into(), "gloss.B".into()],
        }
    }

    pub(super) fn blender(layer: &str) -> Names {
        let c = |pass: &str, axis: &str| format!("{layer}.{pass}.{axis}");
        Names {
            layer: Some(layer.to_string()),
            position: [c("Position", "X"), c("Position", "Y"), c("Position", "Z")],
            normal: [c("Normal", "X"), c("Normal", "Y"), c("Normal", "Z")],
            material: c("IndexMA", "X"),
            albedo: [c("DiffCol", "R"), c("DiffCol", "G"), c("DiffCol", "B")],
            gloss: [c("GlossCol", "R"), c("GlossCol", "G"), c("GlossCol", "B")],
        }
    }

    fn all(&self) -> impl Iterator<Item = &String> {
        self.position
            .iter()
            .chain(&self.normal)
            .chain(std::iter::once(&self.material))
    }
}

/// The Blender view layers of a part: every prefix of a `.Position.X`
/// channel, in the file's (alphabetical) channel order.
fn blender_layers(names: &[String]) -> Vec<&str> {
    let mut layers: Vec<&str> = names
        .iter()
        .filter_map(|n| n.strip_suffix(".Position.X"))
        .collect();
    layers.dedup();
    layers
}

/// The G-buffers an EXR file holds, from its headers alone: whether it
/// has the canonical channels, and the Blender view layers that have
/// every pass, in the order of the file's parts and channels.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ExrLayers {
    /// `P.*`, `N.*` and `materialID` are all there (in one part).
    pub canonical: bool,
    /// The view layers with `Position`, `Normal` and `IndexMA` passes.
    pub view_layers: Vec<String>,
    /// What a read without a layer takes: the first part's canonical
    /// channels, else its first view layer, else the next part's.
    first: Option<Option<String>>,
}

impl ExrLayers {
    /// The view layer a read without a layer takes: `None` for the
    /// canonical channels (or a file with no G-buffer at all).
    pub fn default_layer(&self) -> Option<&str> {
        self.first.as_ref().and_then(|l| l.as_deref())
    }

    /// Whether a read without a layer chooses among several view layers
    /// (a caller may want to say which it took).
    pub fn is_ambiguous(&self) -> bool {
        self.default_layer().is_some() && self.view_layers.len() > 1
    }
}

/// The G-buffers `path` holds ([`ExrLayers`]), reading only its headers.
pub fn layers(path: &Path) -> Result<ExrLayers> {
    let meta = ::exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| crate::exr::read_error(path, e))?;
    let parts: Vec<Vec<String>> = meta
        .headers
        .iter()
        .map(|header| {
            header
                .channels
                .list
                .iter()
                .map(|c| exrfile::to_string(&c.name))
                .collect()
        })
        .collect();
    Ok(layers_of(&parts))
}

/// The G-buffers of a file whose parts have these channel names.
pub(super) fn layers_of(parts: &[Vec<String>]) -> ExrLayers {
    let mut out = ExrLayers::default();
    for names in parts {
        if Names::canonical().all().all(|n| names.contains(n)) {
            out.canonical = true;
            out.first.get_or_insert(None);
        }
        for layer in blender_layers(names) {
            if Names::blender(layer).all().all(|n| names.contains(n))
                && !out.view_layers.iter().any(|l| l == layer)
            {
                out.view_layers.push(layer.to_string());
                out.first.get_or_insert(Some(layer.to_string()));
            }
        }
    }
    out
}

/// The first part that has every channel, given each part's channel
/// names: the layer asked for, or else the canonical names and then
/// Blender's for the first layer found. The error lists what the file has.
pub(super) fn choose_part(
    label: &str,
    parts: &[Vec<String>],
    layer: Option<&str>,
) -> Result<(usize, Names)> {
    let mut have = Vec::new();
    let mut layers_seen = Vec::new();
    for (index, names) in parts.iter().enumerate() {
        let layers = blender_layers(names);
        let candidates = match layer {
            Some(want) => vec![Names::blender(want)],
            None => std::iter::once(Names::canonical())
                .chain(layers.iter().map(|l| Names::blender(l)))
                .collect(),
        };
        for cand in candidates {
            if !cand.all().all(|n| names.contains(n)) {
                continue;
            }
            return Ok((index, cand));
        }
        layers_seen.extend(layers.iter().map(|l| format!("{l:?}")));
        have.extend(names.iter().cloned());
    }
    let wanted = match layer {
        Some(l) => format!("{l}.Position/Normal/IndexMA, as \"layer\" asks"),
        None => "P.X/Y/Z, N.X/Y/Z and materialID, or <layer>.Position/Normal/IndexMA".to_string(),
    };
    let layers_note = if layers_seen.is_empty() {
        String::new()
    } else {
        format!(
            " (view layers with a Position pass: {})",
            layers_seen.join(", ")
        )
    };
    Err(Error::input(
        label,
        "channels",
        format!(
            "missing G-buffer channels (wanted {wanted}){layers_note}; the file has: {}",
            have.join(", ")
        ),
    ))
}
