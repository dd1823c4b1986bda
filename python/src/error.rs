//! The library's errors as Python exceptions.
//!
//! The classes live in Python (`vkshade/_errors.py`), where an exception
//! can have two bases: an [`Error::Input`] is a `vkshade.InputError`, which
//! is both a `vkshade.Error` and a `ValueError`, as Python's conventions
//! have bad values. Each keeps the library's message as its text.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use vkshade::Error;

/// The `vkshade` exception for `e`, with the library's message.
pub fn to_py(py: Python<'_>, e: Error) -> PyErr {
    let attrs = PyDict::new(py);
    let class = match &e {
        Error::Input {
            file,
            place,
            message,
        } => {
            let _ = attrs.set_item("file", file);
            let _ = attrs.set_item("place", place);
            let _ = attrs.set_item("reason", message);
            "InputError"
        }
        Error::Exr { path, .. } => {
            let _ = attrs.set_item("filename", path.display().to_string());
            "InputError"
        }
        Error::NoVulkan(_) => "NoDeviceError",
        Error::Validation(_) => "ValidationError",
        Error::Cancelled { .. } => "CancelledError",
        Error::Io { path, source } => {
            let _ = attrs.set_item("filename", path.display().to_string());
            let _ = attrs.set_item("errno", source.raw_os_error());
            let _ = attrs.set_item("strerror", source.to_string());
            "FileError"
        }
        Error::Vulkan { .. }
        | Error::DeviceLost(_)
        | Error::Timeout { .. }
        | Error::Abandoned
        | Error::Memory(_)
        | Error::DeviceLimit { .. } => "DeviceError",
        _ => "Error",
    };
    raise(py, class, &e.to_string(), &attrs)
}

/// A `vkshade.<class>` with `message`, its attributes set from `attrs`.
pub fn raise(py: Python<'_>, class: &str, message: &str, attrs: &Bound<'_, PyDict>) -> PyErr {
    let made = py
        .import("vkshade._errors")
        .and_then(|m| m.getattr(class))
        .and_then(|ty| ty.call1((message,)))
        .and_then(|exc| {
            for (k, v) in attrs.iter() {
                exc.setattr(k.cast_into::<pyo3::types::PyString>()?, v)?;
            }
            Ok(exc)
        });
    match made {
        Ok(exc) => PyErr::from_value(exc),
        Err(e) => e,
    }
}

/// `TypeError(message)`.
pub fn type_error(message: String) -> PyErr {
    pyo3::exceptions::PyTypeError::new_err(message)
}

/// `ValueError(message)`.
pub fn value_error(message: String) -> PyErr {
    pyo3::exceptions::PyValueError::new_err(message)
}
