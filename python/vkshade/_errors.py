"""vkshade's exceptions. Each carries the library's message as its text.

Error
├── InputError (also a ValueError): a scene, G-buffer, image or option that
│   is not acceptable; `file`, `place` and `reason` say where and why
├── FileError (also an OSError): a file that could not be read or written
├── NoDeviceError: no Vulkan loader, no usable device, or none that matches
├── DeviceError: a Vulkan call failed, the device was lost or ran out of
│   memory, a dispatch ran past its timeout, or a device limit is exceeded
├── ValidationError: the validation layer reported messages (`messages`)
└── CancelledError: the work was cancelled (a Ctrl-C raises
    KeyboardInterrupt instead)
"""


class Error(Exception):
    """Anything vkshade reports."""


class InputError(Error, ValueError):
    """A scene, G-buffer, image or option that is not acceptable."""

    file: str = ""
    place: str = ""
    reason: str = ""


class FileError(Error, OSError):
    """A file that could not be read or written (`filename`, `errno`)."""

    def __str__(self):
        # The library's message, not OSError's "[Errno n] ..." layout.
        return str(self.args[0]) if self.args else ""


class NoDeviceError(Error):
    """No Vulkan loader, no usable device, or none that matches `device`."""


class DeviceError(Error):
    """A failure of the device: a Vulkan call, lost device, memory, limits."""


class ValidationError(Error):
    """The Vulkan validation layer reported messages (in `messages`)."""

    messages: "list[str]" = []


class CancelledError(Error):
    """The work was asked to stop."""
