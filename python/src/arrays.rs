//! numpy arrays in and out.
//!
//! In: a G-buffer's channels are C-contiguous `(H, W, 3)` float32 and
//! `(H, W)` uint32 arrays. The library's [`GBuffer`] owns its `Vec`s, so
//! each channel is copied once, when the Python `GBuffer` is made; a
//! render then reads that copy, however often it runs. A wrong dtype is a
//! `TypeError`, a wrong shape or a non-contiguous array a `ValueError`
//! that says how to make a fitting one; the values (finite, materials in
//! range) are the library's to check.
//!
//! Out: a rendered channel's `Vec` becomes the numpy array's memory, with
//! no copy: the `Vec<[f32; 4]>` is reinterpreted as `Vec<f32>` (same
//! alignment, same bytes) and handed to numpy, which frees it.

use numpy::prelude::*;
use numpy::{PyArray1, PyArrayDescr, PyUntypedArray};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use vkshade::{Aovs, Rendered};

use crate::error::{type_error, value_error};

/// A channel's expected element type, for checks and messages.
#[derive(Clone, Copy)]
enum Dtype {
    F32,
    U32,
}

impl Dtype {
    fn name(self) -> &'static str {
        match self {
            Dtype::F32 => "float32",
            Dtype::U32 => "uint32",
        }
    }

    fn descr(self, py: Python<'_>) -> Bound<'_, PyArrayDescr> {
        match self {
            Dtype::F32 => numpy::dtype::<f32>(py),
            Dtype::U32 => numpy::dtype::<u32>(py),
        }
    }
}

/// `(H, W, C)` or `(H, W)` as numpy writes shapes.
fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A channel's `(H, W)` and its values.
pub type Channel<T> = ((usize, usize), Vec<T>);

/// `obj` as a numpy array of `dtype` and `H × W × channels` (no third
/// axis where `channels` is `None`), C-contiguous, its `(H, W)` equal to
/// `size` where given: its values, copied.
fn channel<'py, T: numpy::Element + Copy>(
    name: &str,
    obj: &Bound<'py, PyAny>,
    dtype: Dtype,
    channels: Option<usize>,
    size: Option<(usize, usize)>,
) -> PyResult<Channel<T>> {
    let py = obj.py();
    let wanted = match channels {
        Some(c) => format!("(H, W, {c})"),
        None => "(H, W)".into(),
    };
    let array = obj.cast::<PyUntypedArray>().map_err(|_| {
        let ty = obj
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_else(|_| "?".into());
        type_error(format!(
            "{name}: expected a numpy array of shape {wanted} and dtype {}, not {ty}",
            dtype.name()
        ))
    })?;
    if !array.dtype().is_equiv_to(&dtype.descr(py)) {
        let got = array
            .dtype()
            .str()
            .map(|s| s.to_string())
            .unwrap_or_default();
        return Err(type_error(format!(
            "{name}: dtype {got}, where {} is needed ({name}.astype(numpy.{}) converts it)",
            dtype.name(),
            dtype.name()
        )));
    }
    let shape = array.shape().to_vec();
    let fits = match channels {
        Some(c) => shape.len() == 3 && shape[2] == c,
        None => shape.len() == 2,
    };
    if !fits {
        return Err(value_error(format!(
            "{name}: shape {}, where {wanted} is needed",
            shape_text(&shape)
        )));
    }
    let (h, w) = (shape[0], shape[1]);
    if let Some((sh, sw)) = size.filter(|&s| s != (h, w)) {
        return Err(value_error(format!(
            "{name}: {h}x{w} pixels (H x W), where position has {sh}x{sw}"
        )));
    }
    if !array.is_c_contiguous() {
        return Err(value_error(format!(
            "{name}: the array is not C-contiguous (a slice, a transpose or a \
             Fortran-ordered array); numpy.ascontiguousarray({name}) makes a copy that is"
        )));
    }
    let typed = array
        .cast::<numpy::PyArrayDyn<T>>()
        .map_err(|e| type_error(format!("{name}: {e}")))?;
    let read = typed
        .try_readonly()
        .map_err(|e| value_error(format!("{name}: {e}")))?;
    let values = read
        .as_slice()
        .map_err(|e| value_error(format!("{name}: {e}")))?
        .to_vec();
    Ok(((h, w), values))
}

/// A `(H, W, 3)` float32 channel: its `(H, W)` and pixels.
pub fn rgb_channel(
    name: &str,
    obj: &Bound<'_, PyAny>,
    size: Option<(usize, usize)>,
) -> PyResult<Channel<[f32; 3]>> {
    let (hw, flat) = channel::<f32>(name, obj, Dtype::F32, Some(3), size)?;
    Ok((hw, to_pixels(flat)))
}

/// A `(H, W)` uint32 channel.
pub fn u32_channel(
    name: &str,
    obj: &Bound<'_, PyAny>,
    size: Option<(usize, usize)>,
) -> PyResult<Channel<u32>> {
    channel::<u32>(name, obj, Dtype::U32, None, size)
}

/// Groups a flat channel into pixels of `N` values (its length is a
/// multiple of `N`: its shape said so).
fn to_pixels<const N: usize>(flat: Vec<f32>) -> Vec<[f32; N]> {
    bytemuck::allocation::try_cast_vec(flat).unwrap_or_else(|(_, flat)| {
        flat.chunks_exact(N)
            .map(|c| std::array::from_fn(|i| c[i]))
            .collect()
    })
}

/// `(H, W)` as the library's `u32`s, or a `ValueError`.
pub fn size_u32(h: usize, w: usize) -> PyResult<(u32, u32)> {
    match (u32::try_from(h), u32::try_from(w)) {
        (Ok(h), Ok(w)) => Ok((h, w)),
        _ => Err(value_error(format!(
            "{h}x{w} pixels: a side past 4,294,967,295"
        ))),
    }
}

/// Pixels of `N` floats as an `(H, W, N)` float32 array that owns them.
pub fn pixels_array<'py, const N: usize>(
    py: Python<'py>,
    (width, height): (u32, u32),
    pixels: Vec<[f32; N]>,
) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f32> = bytemuck::allocation::try_cast_vec(pixels)
        .unwrap_or_else(|(_, pixels)| pixels.iter().flatten().copied().collect());
    let array = PyArray1::from_vec(py, flat);
    Ok(array
        .reshape([height as usize, width as usize, N])?
        .into_any())
}

/// A `u32` per pixel as an `(H, W)` uint32 array that owns them.
pub fn u32_array<'py>(
    py: Python<'py>,
    (width, height): (u32, u32),
    values: Vec<u32>,
) -> PyResult<Bound<'py, PyAny>> {
    let array = PyArray1::from_vec(py, values);
    Ok(array.reshape([height as usize, width as usize])?.into_any())
}

/// A rendered frame as Python has it: its `(H, W, 4)` RGBA array, or,
/// where it has AOVs, a dict of it and them.
pub fn rendered_to_py(py: Python<'_>, image: Rendered) -> PyResult<Bound<'_, PyAny>> {
    let size = (image.width, image.height);
    let rgba = pixels_array(py, size, image.rgba)?;
    let Some(aovs) = image.aovs else {
        return Ok(rgba);
    };
    let dict = PyDict::new(py);
    dict.set_item("rgba", rgba)?;
    dict.set_item("ambient", pixels_array(py, size, aovs.ambient)?)?;
    dict.set_item("diffuse", pixels_array(py, size, aovs.diffuse)?)?;
    dict.set_item("specular", pixels_array(py, size, aovs.specular)?)?;
    dict.set_item("light_count", u32_array(py, size, aovs.lightcount)?)?;
    Ok(dict.into_any())
}

/// A frame from Python: an `(H, W, 4)` float32 array, or a dict with
/// `rgba` and, optionally, all four AOVs (as `Context.render(...,
/// aovs=True)` gives). Copied.
pub fn rendered_from_py(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Rendered> {
    let Ok(dict) = obj.cast::<PyDict>() else {
        let ((h, w), flat) = channel::<f32>(name, obj, Dtype::F32, Some(4), None)?;
        let (height, width) = size_u32(h, w)?;
        return Ok(Rendered {
            width,
            height,
            rgba: to_pixels(flat),
            aovs: None,
            spectrum: None,
        });
    };
    let get = |key: &str| dict.get_item(key);
    let rgba = get("rgba")?.ok_or_else(|| {
        value_error(format!(
            "{name}: a dict of a frame needs \"rgba\" (an (H, W, 4) float32 array)"
        ))
    })?;
    let ((h, w), flat) = channel::<f32>(
        &format!("{name}[\"rgba\"]"),
        &rgba,
        Dtype::F32,
        Some(4),
        None,
    )?;
    let (height, width) = size_u32(h, w)?;
    let keys = ["ambient", "diffuse", "specular", "light_count"];
    let present: Vec<bool> = keys
        .iter()
        .map(|k| get(k).map(|v| v.is_some()))
        .collect::<PyResult<_>>()?;
    let aovs = if present.iter().all(|&p| p) {
        let rgb = |key: &str| -> PyResult<Vec<[f32; 3]>> {
            let v = get(key)?.ok_or_else(|| value_error(format!("{name}: no {key}")))?;
            Ok(rgb_channel(&format!("{name}[\"{key}\"]"), &v, Some((h, w)))?.1)
        };
        let count =
            get("light_count")?.ok_or_else(|| value_error(format!("{name}: no light_count")))?;
        Some(Aovs {
            ambient: rgb("ambient")?,
            diffuse: rgb("diffuse")?,
            specular: rgb("specular")?,
            lightcount: u32_channel(&format!("{name}[\"light_count\"]"), &count, Some((h, w)))?.1,
        })
    } else if present.iter().any(|&p| p) {
        return Err(value_error(format!(
            "{name}: a frame's AOVs are all four of ambient, diffuse, specular and \
             light_count, or none"
        )));
    } else {
        None
    };
    Ok(Rendered {
        width,
        height,
        rgba: to_pixels(flat),
        aovs,
        spectrum: None,
    })
}
