//! The library's error type.
//!
//! Failures a caller cannot anticipate get their own variant, so that the
//! command line can map them to its exit codes (docs/cli.md): bad input is 1, no
//! usable Vulkan is 4. Every variant's message says what went wrong and where.

use std::path::PathBuf;

/// Everything that can go wrong, by what a caller would do about it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A scene, G-buffer or option that is not acceptable, with its location:
    /// the file, then a JSON path, a pixel or a channel.
    #[error("{file}: {place}: {message}")]
    Input {
        /// The file (or a label such as `<demo>` or `the G-buffer`).
        file: String,
        /// Where in it: `lights[3].cone_angle`, `pixel (12, 4)`, `P.X`.
        place: String,
        /// What is wrong there.
        message: String,
    },

    /// No Vulkan loader, no device, or no device that matches `--device`.
    #[error("{0}")]
    NoVulkan(String),

    /// A Vulkan call failed for a reason other than device loss or lack
    /// of memory; `result` is the Vulkan result code's name.
    #[error("Vulkan {call} failed: {result}")]
    Vulkan {
        /// The Vulkan function, such as `vkCreateComputePipelines`.
        call: &'static str,
        /// The result code's name, such as `ERROR_INITIALIZATION_FAILED`.
        result: String,
    },

    /// The device was lost while working; its results are gone.
    #[error("the Vulkan device was lost during {0}")]
    DeviceLost(&'static str),

    /// A fence wait ran past its timeout; the device is given up on.
    #[error(
        "the device did not finish {what} within {timeout_ms} ms (--timeout); \
         it was abandoned, still running"
    )]
    Timeout {
        /// The work that ran past it, such as `the shading dispatch`.
        what: &'static str,
        /// The timeout, in milliseconds.
        timeout_ms: u64,
    },

    /// The device was given up on after an earlier timeout.
    #[error("the device was abandoned after an earlier dispatch ran past --timeout")]
    Abandoned,

    /// Device memory could not be had.
    #[error("device memory: {0}")]
    Memory(String),

    /// The work needs more than one of the device's limits allows: the
    /// message names the limit; `needed` and `limit` are in its unit.
    #[error("{message}")]
    DeviceLimit {
        /// What needed what, naming the limit.
        message: String,
        /// What the work needs, in the limit's unit.
        needed: u64,
        /// The device's limit.
        limit: u64,
    },

    /// The validation layer reported problems; its messages went to stderr.
    #[error("{0} Vulkan validation message(s) were reported (see stderr)")]
    Validation(u32),

    /// The work's [`CancelToken`](crate::CancelToken) asked it to stop,
    /// because of `signal` (SIGINT is 2, SIGTERM 15) where a signal did.
    #[error("{}", cancelled_message(*.signal))]
    Cancelled {
        /// The signal that cancelled it, if one did.
        signal: Option<i32>,
    },

    /// A bug in vkshade rather than in its input.
    #[error("internal error: {0}")]
    Internal(String),

    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },

    /// An EXR file that could not be read or written.
    #[error("{path}: {message}")]
    Exr {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
}

/// A size in bytes as vkshade's messages give it (`512 B`, `1.5 GiB`), for
/// programs that report sizes beside them.
pub fn human_bytes(n: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = n as f64;
    let mut u = 0;
    while v >= 1024.0 && u < UNITS.len() - 1 {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{n} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// A result with vkshade's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

fn cancelled_message(signal: Option<i32>) -> String {
    match signal {
        Some(signal) => format!("stopped by {}; no output written", signal_name(signal)),
        None => "cancelled; no output written".into(),
    }
}

/// The name of a signal a [`CancelToken`](crate::CancelToken) may be
/// cancelled by, as its error says it (`SIGINT`, `SIGTERM`).
pub fn signal_name(signal: i32) -> String {
    // Linux's numbers, which every platform vkshade runs on shares for these.
    match signal {
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        other => format!("signal {other}"),
    }
}

impl Error {
    /// Bad input at a place in a file ([`Error::Input`]).
    pub fn input(
        file: impl Into<String>,
        place: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Input {
            file: file.into(),
            place: place.into(),
            message: message.into(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// Maps a failed Vulkan call, keeping device loss and lack of memory
    /// distinct.
    pub(crate) fn vk(call: &'static str) -> impl FnOnce(ash::vk::Result) -> Error {
        use ash::vk;
        move |result| match result {
            vk::Result::ERROR_DEVICE_LOST => Error::DeviceLost(call),
            vk::Result::ERROR_OUT_OF_DEVICE_MEMORY | vk::Result::ERROR_OUT_OF_HOST_MEMORY => {
                Error::Memory(format!("{call} failed: {result}"))
            }
            _ => Error::Vulkan {
                call,
                result: format!("{result:?}"),
            },
        }
    }

    /// A device limit that the work goes past.
    pub(crate) fn limit(message: String, needed: u64, limit: u64) -> Error {
        Error::DeviceLimit {
            message,
            needed,
            limit,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ash::vk;

    #[test]
    fn a_lost_device_is_reported_as_such() {
        let e = Error::vk("vkWaitForFences")(vk::Result::ERROR_DEVICE_LOST);
        assert!(matches!(e, Error::DeviceLost("vkWaitForFences")));
        assert_eq!(
            e.to_string(),
            "the Vulkan device was lost during vkWaitForFences"
        );
        let e = Error::vk("vkAllocateMemory")(vk::Result::ERROR_OUT_OF_DEVICE_MEMORY);
        assert!(matches!(e, Error::Memory(_)), "{e}");
        let e = Error::vk("vkQueueSubmit")(vk::Result::ERROR_UNKNOWN);
        assert!(
            matches!(
                e,
                Error::Vulkan {
                    call: "vkQueueSubmit",
                    ..
                }
            ),
            "{e}"
        );
    }
}
