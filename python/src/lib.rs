//! `vkshade._vkshade`, the extension module of the `vkshade` Python
//! package (docs/python.md): the library's scenes, G-buffers, devices,
//! renders, comparisons and files, with numpy arrays in and out.
//!
//! It is a client of the library's public API alone, as the command line
//! is. What Python adds is here: numpy conversions (`arrays.rs`), the
//! library's errors as exceptions (`error.rs`), its JSON-shaped reports as
//! dicts (`convert.rs`), and work that releases the GIL and stops on
//! Ctrl-C (`interrupt.rs`).

mod arrays;
mod convert;
mod error;
mod interrupt;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use vkshade::{
    BandLayout, CullMethod, Culling, ExrOutput, FrameBands, HeaderInfo, OutputCompression,
    RenderOptions, Rendered, Tolerance, Tonemap,
};

use crate::arrays::{rendered_from_py, rendered_to_py, rgb_channel, size_u32, u32_channel};
use crate::error::{to_py, value_error};

/// `r`, its library error raised as the `vkshade` exception.
trait OrRaise<T> {
    fn or_raise(self, py: Python<'_>) -> PyResult<T>;
}

impl<T> OrRaise<T> for vkshade::Result<T> {
    fn or_raise(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| to_py(py, e))
    }
}

/// A validated scene: camera, materials, lights and where its G-buffer
/// comes from (docs/scene-format.md).
#[pyclass(frozen, module = "vkshade", name = "Scene")]
struct PyScene {
    scene: vkshade::Scene,
}

#[pymethods]
impl PyScene {
    /// Reads and validates a scene file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyScene> {
        let scene = py.detach(|| vkshade::Scene::load(&path)).or_raise(py)?;
        Ok(PyScene { scene })
    }

    /// Parses and validates scene JSON text.
    #[staticmethod]
    #[pyo3(signature = (text, base_dir=None, label="<json>"))]
    fn from_json(
        py: Python<'_>,
        text: &str,
        base_dir: Option<PathBuf>,
        label: &str,
    ) -> PyResult<PyScene> {
        let base = base_dir.unwrap_or_else(|| PathBuf::from("."));
        let scene = vkshade::Scene::parse(text, label, &base).or_raise(py)?;
        Ok(PyScene { scene })
    }

    /// Validates a scene given as a dict (of what the JSON would hold).
    #[staticmethod]
    #[pyo3(signature = (d, base_dir=None, label="<dict>"))]
    fn from_dict(
        py: Python<'_>,
        d: &Bound<'_, PyAny>,
        base_dir: Option<PathBuf>,
        label: &str,
    ) -> PyResult<PyScene> {
        if !d.is_instance_of::<PyDict>() {
            return Err(error::type_error(format!(
                "Scene.from_dict: expected a dict, not {}",
                d.get_type().name()?
            )));
        }
        let text: String = py
            .import("vkshade._json")?
            .call_method1("dumps", (d,))?
            .extract()?;
        PyScene::from_json(py, &text, base_dir, label)
    }

    /// The scene as a dict, every light explicit and every default filled
    /// in (what `vkshade scene expand` writes).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::json_to_py(py, &self.scene.to_json())
    }

    /// The scene as JSON text (`Scene.from_json` reads it back).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string_pretty(&self.scene.to_json()).map_err(|e| value_error(e.to_string()))
    }

    /// The file it came from, or its label.
    #[getter]
    fn label(&self) -> &str {
        &self.scene.label
    }

    /// How many lights, generated sets included.
    #[getter]
    fn light_count(&self) -> usize {
        self.scene.lights.len()
    }

    /// How many materials.
    #[getter]
    fn material_count(&self) -> usize {
        self.scene.materials.len()
    }

    /// `n_max` of the precision rule: its largest specular or spot exponent.
    #[getter]
    fn max_exponent(&self) -> f64 {
        self.scene.max_exponent()
    }

    /// Whether it is shaded per wavelength band (docs/spectral.md).
    #[getter]
    fn spectral(&self) -> bool {
        self.scene.spectral.is_some()
    }

    fn __repr__(&self) -> String {
        format!(
            "<vkshade.Scene {:?}: {} lights, {} materials>",
            self.scene.label,
            self.scene.lights.len(),
            self.scene.materials.len()
        )
    }
}

/// Per pixel: world-space position, normal and material ID, and optionally
/// diffuse (albedo) and specular (gloss) colours.
#[pyclass(frozen, module = "vkshade", name = "GBuffer")]
struct PyGBuffer {
    gbuffer: vkshade::GBuffer,
}

#[pymethods]
impl PyGBuffer {
    /// A G-buffer from numpy arrays, each copied once.
    #[new]
    #[pyo3(signature = (position, normal, material, albedo=None, gloss=None))]
    fn new(
        py: Python<'_>,
        position: &Bound<'_, PyAny>,
        normal: &Bound<'_, PyAny>,
        material: &Bound<'_, PyAny>,
        albedo: Option<&Bound<'_, PyAny>>,
        gloss: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyGBuffer> {
        let (hw, position) = rgb_channel("position", position, None)?;
        let (_, normal) = rgb_channel("normal", normal, Some(hw))?;
        let (_, material) = u32_channel("material", material, Some(hw))?;
        let albedo = albedo
            .map(|a| rgb_channel("albedo", a, Some(hw)).map(|c| c.1))
            .transpose()?;
        let gloss = gloss
            .map(|g| rgb_channel("gloss", g, Some(hw)).map(|c| c.1))
            .transpose()?;
        let (height, width) = size_u32(hw.0, hw.1)?;
        let gbuffer = vkshade::GBuffer::from_arrays(width, height, position, normal, material)
            .and_then(|g| g.with_colors(albedo, gloss))
            .or_raise(py)?;
        Ok(PyGBuffer { gbuffer })
    }

    /// Reads a G-buffer EXR file: vkshade's channels, or with `layer`
    /// that Blender view layer's passes.
    #[staticmethod]
    #[pyo3(signature = (path, layer=None))]
    fn read_exr(py: Python<'_>, path: PathBuf, layer: Option<String>) -> PyResult<PyGBuffer> {
        let gbuffer = py
            .detach(|| vkshade::GBuffer::read_exr(&path, layer.as_deref()))
            .or_raise(py)?;
        Ok(PyGBuffer { gbuffer })
    }

    /// The G-buffer a scene names (its EXR file or procedural preset),
    /// checked against its materials.
    #[staticmethod]
    fn for_scene(py: Python<'_>, scene: &Bound<'_, PyScene>) -> PyResult<PyGBuffer> {
        let scene = &scene.get().scene;
        let gbuffer = py
            .detach(|| vkshade::GBuffer::for_scene(scene))
            .or_raise(py)?;
        Ok(PyGBuffer { gbuffer })
    }

    /// Checks it against `scene` as a render would: finite values, a
    /// material for every covered pixel.
    fn check(&self, py: Python<'_>, scene: &Bound<'_, PyScene>) -> PyResult<()> {
        let materials = scene.get().scene.materials.len();
        py.detach(|| self.gbuffer.check("the G-buffer", materials))
            .or_raise(py)
    }

    #[getter]
    fn width(&self) -> u32 {
        self.gbuffer.width
    }

    #[getter]
    fn height(&self) -> u32 {
        self.gbuffer.height
    }

    /// `(H, W)`.
    #[getter]
    fn shape(&self) -> (u32, u32) {
        (self.gbuffer.height, self.gbuffer.width)
    }

    /// A copy of the positions, `(H, W, 3)` float32.
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        arrays::pixels_array(py, self.size(), self.gbuffer.position.clone())
    }

    /// A copy of the normals, `(H, W, 3)` float32.
    #[getter]
    fn normal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        arrays::pixels_array(py, self.size(), self.gbuffer.normal.clone())
    }

    /// A copy of the material IDs, `(H, W)` uint32.
    #[getter]
    fn material<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        arrays::u32_array(py, self.size(), self.gbuffer.material.clone())
    }

    /// A copy of the per-pixel diffuse colours, or None.
    #[getter]
    fn albedo<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let size = self.size();
        self.gbuffer
            .albedo
            .clone()
            .map(|c| arrays::pixels_array(py, size, c))
            .transpose()
    }

    /// A copy of the per-pixel specular colours, or None.
    #[getter]
    fn gloss<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let size = self.size();
        self.gbuffer
            .gloss
            .clone()
            .map(|c| arrays::pixels_array(py, size, c))
            .transpose()
    }

    fn __repr__(&self) -> String {
        let g = &self.gbuffer;
        let colours = match (&g.albedo, &g.gloss) {
            (Some(_), Some(_)) => ", albedo and gloss",
            (Some(_), None) => ", albedo",
            (None, Some(_)) => ", gloss",
            (None, None) => "",
        };
        format!("<vkshade.GBuffer {}x{}{colours}>", g.width, g.height)
    }
}

impl PyGBuffer {
    fn size(&self) -> (u32, u32) {
        (self.gbuffer.width, self.gbuffer.height)
    }
}

/// `culling="..."` as the library's [`Culling`].
fn culling(name: &str) -> PyResult<Culling> {
    Ok(match name {
        "auto" => Culling::Auto,
        "host" => Culling::Host,
        "device" => Culling::Device,
        "off" => Culling::Off,
        other => {
            return Err(value_error(format!(
                "culling={other:?}: expected \"auto\", \"host\", \"device\" or \"off\""
            )));
        }
    })
}

/// An open Vulkan device and the shading pipelines on it. Renders on one
/// context run one at a time; two contexts render at once.
#[pyclass(frozen, module = "vkshade", name = "Context")]
struct PyContext {
    ctx: Arc<vkshade::Context>,
    shader: Mutex<vkshade::GpuShader>,
}

#[pymethods]
impl PyContext {
    /// Opens a device: `device` is an index from `vkshade.devices()` or
    /// part of a name (default: `VKSHADE_DEVICE`, else the most capable);
    /// `validation` turns the validation layer on (so does
    /// `VKSHADE_VALIDATION=1`).
    #[new]
    #[pyo3(signature = (device=None, validation=false))]
    fn new(py: Python<'_>, device: Option<&Bound<'_, PyAny>>, validation: bool) -> PyResult<Self> {
        let mut options = vkshade::ContextOptions::from_env();
        if let Some(device) = device {
            options.device = Some(if let Ok(index) = device.extract::<usize>() {
                index.to_string()
            } else if let Ok(name) = device.extract::<String>() {
                name
            } else {
                return Err(error::type_error(format!(
                    "device: an index (int) or part of a name (str), not {}",
                    device.get_type().name()?
                )));
            });
        }
        options.validation |= validation;
        let (ctx, shader) = py
            .detach(|| {
                let ctx = vkshade::Context::new(&options)?;
                let shader = vkshade::GpuShader::new(&ctx)?;
                Ok((ctx, shader))
            })
            .or_raise(py)?;
        Ok(PyContext {
            ctx,
            shader: Mutex::new(shader),
        })
    }

    /// Shades `gbuffer` lit by `scene`. Returns `(image, stats)`: `image`
    /// is an `(H, W, 4)` float32 array (straight RGBA, alpha 0 on empty
    /// pixels), or with `aovs=True` a dict of it (`rgba`) and the AOVs;
    /// `stats` is a dict of the frame's timings and counts.
    #[pyo3(signature = (scene, gbuffer, aovs=false, culling="auto"))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        scene: &Bound<'py, PyScene>,
        gbuffer: &Bound<'py, PyGBuffer>,
        aovs: bool,
        culling: &str,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let culling = crate::culling(culling)?;
        let scene = &scene.get().scene;
        let gbuffer = &gbuffer.get().gbuffer;
        let shader = &self.shader;
        let result = interrupt::run(py, |cancel| {
            let options = RenderOptions {
                aovs,
                culling,
                cancel: Some(cancel.clone()),
                ..RenderOptions::default()
            };
            let mut shader = shader.lock().unwrap_or_else(|p| p.into_inner());
            shader.render(scene, gbuffer, &options)
        })?;
        let (image, stats) = result.or_raise(py)?;
        self.check_validation(py)?;
        let image = rendered_to_py(py, image)?;
        let stats = convert::to_dict(py, &stats)?;
        PyTuple::new(py, [image, stats.into_any()])
    }

    /// Raises `vkshade.ValidationError` if the validation layer has
    /// reported anything on this context.
    fn check_validation(&self, py: Python<'_>) -> PyResult<()> {
        match self.ctx.check_validation() {
            Ok(()) => Ok(()),
            Err(e) => {
                let attrs = PyDict::new(py);
                attrs.set_item("messages", self.ctx.validation_log())?;
                Err(error::raise(py, "ValidationError", &e.to_string(), &attrs))
            }
        }
    }

    /// The device, as `vkshade.devices()` lists it.
    #[getter]
    fn device<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        device_dict(py, self.ctx.device_info(), true)
    }

    /// The device's name.
    #[getter]
    fn device_name(&self) -> &str {
        &self.ctx.device_info().name
    }

    /// Validation messages reported so far.
    #[getter]
    fn validation_messages(&self) -> u32 {
        self.ctx.validation_messages()
    }

    /// The first validation messages reported (up to 32).
    #[getter]
    fn validation_log(&self) -> Vec<String> {
        self.ctx.validation_log()
    }

    fn __repr__(&self) -> String {
        format!("<vkshade.Context on {}>", self.ctx.device_info().name)
    }
}

/// A device as `vkshade devices --json` lists it.
fn device_dict<'py>(
    py: Python<'py>,
    d: &vkshade::DeviceInfo,
    default: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let dict = convert::to_dict(py, d)?;
    let auto = match Culling::Auto.method(u32::MAX, d) {
        CullMethod::Device => "device",
        _ => "host",
    };
    dict.set_item("auto_culling", auto)?;
    dict.set_item("auto_culling_reason", Culling::auto_reason(d))?;
    dict.set_item("default", default)?;
    Ok(dict)
}

/// Every Vulkan device, as dicts; `default` marks the one a `Context()`
/// opens.
#[pyfunction]
fn devices(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    let devices = py.detach(vkshade::list_devices).or_raise(py)?;
    let selector = std::env::var("VKSHADE_DEVICE")
        .ok()
        .filter(|s| !s.is_empty());
    let chosen = vkshade::choose_device(&devices, selector.as_deref()).ok();
    devices
        .iter()
        .map(|d| device_dict(py, d, Some(d.index) == chosen))
        .collect()
}

/// Shades on the CPU in double precision: the reference a device's image
/// is compared with. Returns `(image, stats)` as `Context.render` does.
#[pyfunction]
#[pyo3(signature = (scene, gbuffer, aovs=false))]
fn render_oracle<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyScene>,
    gbuffer: &Bound<'py, PyGBuffer>,
    aovs: bool,
) -> PyResult<Bound<'py, PyTuple>> {
    let scene = &scene.get().scene;
    let gbuffer = &gbuffer.get().gbuffer;
    let result = interrupt::run(py, |cancel| {
        let options = RenderOptions {
            aovs,
            cancel: Some(cancel.clone()),
            ..RenderOptions::default()
        };
        let layout = BandLayout {
            aovs,
            spectrum: None,
        };
        let mut frame = FrameBands::new(gbuffer.width, &layout);
        let mut source = gbuffer;
        let stats = vkshade::render_oracle_bands(scene, &mut source, &mut frame, &options)?;
        let mut image = frame.image;
        // A spectral frame's band values are not handed to Python.
        image.spectrum = None;
        Ok((image, stats))
    })?;
    let (image, stats) = result.or_raise(py)?;
    let image = rendered_to_py(py, image)?;
    let stats = convert::to_dict(py, &stats)?;
    PyTuple::new(py, [image, stats.into_any()])
}

/// Compares `test` against `reference` under the precision rule
/// (docs/model.md), `n_max` from `scene`: the report `vkshade compare
/// --json` prints, as a dict.
#[pyfunction]
#[pyo3(signature = (test, reference, scene=None, *, rtol=None, atol=None, fail_percent=None))]
fn compare<'py>(
    py: Python<'py>,
    test: &Bound<'py, PyAny>,
    reference: &Bound<'py, PyAny>,
    scene: Option<&Bound<'py, PyScene>>,
    rtol: Option<f64>,
    atol: Option<f64>,
    fail_percent: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    for (name, v) in [
        ("rtol", rtol),
        ("atol", atol),
        ("fail_percent", fail_percent),
    ] {
        if v.is_some_and(|v| v.is_nan() || v < 0.0) {
            return Err(value_error(format!("{name}: must be a number at least 0")));
        }
    }
    let test = rendered_from_py("test", test)?;
    let reference = rendered_from_py("reference", reference)?;
    let tolerance = Tolerance {
        rtol,
        atol,
        fail_percent,
        max_exponent: scene.map_or(0.0, |s| s.get().scene.max_exponent()),
    };
    let report = py
        .detach(|| vkshade::compare_images(&test, &reference, &tolerance))
        .or_raise(py)?;
    let dict = convert::to_dict(py, &report)?;
    // JSON has no infinity: two equal images' PSNR is null there, inf here.
    dict.set_item("psnr_db", report.psnr_db)?;
    let (x, y, c) = report.max_error_at;
    dict.set_item("max_error_at", (x, y, c.to_string()))?;
    Ok(dict)
}

/// The EXR compression named `name`.
fn compression(name: &str) -> PyResult<OutputCompression> {
    Ok(match name {
        "zip" => OutputCompression::Zip,
        "zips" => OutputCompression::Zips,
        "piz" => OutputCompression::Piz,
        "rle" => OutputCompression::Rle,
        "none" => OutputCompression::None,
        other => {
            return Err(value_error(format!(
                "compression={other:?}: expected \"zip\", \"zips\", \"piz\", \"rle\" or \"none\""
            )));
        }
    })
}

/// Writes a frame (an `(H, W, 4)` array, or a dict with AOVs) as an EXR
/// file, atomically; returns its path.
#[pyfunction]
#[pyo3(signature = (path, image, scene=None, *, device="unknown", half=false, compression="zip"))]
fn write_exr(
    py: Python<'_>,
    path: PathBuf,
    image: &Bound<'_, PyAny>,
    scene: Option<&Bound<'_, PyScene>>,
    device: &str,
    half: bool,
    compression: &str,
) -> PyResult<PathBuf> {
    let output = ExrOutput {
        half,
        compression: crate::compression(compression)?,
    };
    let image = rendered_from_py("image", image)?;
    let scene = scene.map(|s| &s.get().scene);
    let info = HeaderInfo {
        device: device.into(),
        scene: scene.map_or_else(|| "python".into(), |s| s.label.clone()),
        max_exponent: scene.map_or(0.0, vkshade::Scene::max_exponent),
    };
    let written = py
        .detach(|| image.write_exr(&path, &info, &output))
        .or_raise(py)?;
    Ok(written.path().to_path_buf())
}

/// Writes an 8-bit sRGB PNG preview of a frame: scaled by 2^exposure,
/// then tone-mapped (`aces`, `reinhard` or `clamp`); returns its path.
#[pyfunction]
#[pyo3(signature = (path, image, exposure=0.0, tonemap="aces"))]
fn write_png(
    py: Python<'_>,
    path: PathBuf,
    image: &Bound<'_, PyAny>,
    exposure: f32,
    tonemap: &str,
) -> PyResult<PathBuf> {
    let tonemap = match tonemap {
        "aces" => Tonemap::Aces,
        "reinhard" => Tonemap::Reinhard,
        "clamp" => Tonemap::Clamp,
        other => {
            return Err(value_error(format!(
                "tonemap={other:?}: expected \"aces\", \"reinhard\" or \"clamp\""
            )));
        }
    };
    if !exposure.is_finite() {
        return Err(value_error(format!("exposure={exposure}: must be finite")));
    }
    let image: Rendered = rendered_from_py("image", image)?;
    let written = py
        .detach(|| image.write_png(Path::new(&path), exposure, tonemap))
        .or_raise(py)?;
    Ok(written.path().to_path_buf())
}

/// Reads the colour of an EXR file (vkshade's or any tool's): an
/// `(H, W, 4)` float32 array, alpha 1 where the file has none.
#[pyfunction]
fn read_exr(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyAny>> {
    let mut image = py.detach(|| Rendered::read_exr(&path)).or_raise(py)?;
    image.spectrum = None;
    rendered_to_py(py, image)
}

/// This build: its release, commit and shader compiler.
#[pyfunction]
fn build_info(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    convert::to_dict(py, &vkshade::BUILD)
}

#[pymodule]
fn _vkshade(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScene>()?;
    m.add_class::<PyGBuffer>()?;
    m.add_class::<PyContext>()?;
    m.add_function(wrap_pyfunction!(devices, m)?)?;
    m.add_function(wrap_pyfunction!(render_oracle, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(write_exr, m)?)?;
    m.add_function(wrap_pyfunction!(write_png, m)?)?;
    m.add_function(wrap_pyfunction!(read_exr, m)?)?;
    m.add_function(wrap_pyfunction!(build_info, m)?)?;
    m.add("__version__", vkshade::BUILD.version)?;
    Ok(())
}
