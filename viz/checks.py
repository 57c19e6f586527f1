"""Is off-screen OpenGL rendering possible here? Check before VTK loads.

VTK's Python wheels choose an OpenGL backend when the first render window is
created and load the system libraries then; when they are missing the process
dies with a segmentation fault instead of an exception. ``check_rendering``
looks for the libraries first and raises ``RenderingError`` naming the Debian
packages to install:

* EGL (headless, the default here): ``libEGL.so.1`` plus a vendor library
  (Mesa's ``libEGL_mesa.so.0`` with a DRI driver such as ``swrast_dri.so``,
  or NVIDIA's ``libEGL_nvidia.so.0``) -- ``apt-get install libegl1 libgl1-mesa-dri``;
* OSMesa (pure software): ``libOSMesa.so`` -- ``apt-get install libosmesa6``,
  selected with ``VTK_DEFAULT_OPENGL_WINDOW=vtkOSOpenGLRenderWindow``.

``FLEXDAE_SKIP_GL_CHECK=1`` skips the check (other platforms, conda GL).
"""

from __future__ import annotations

import ctypes.util
import glob
import os
import sys

from flexdae.errors import FlexdaeError

__all__ = ["RenderingError", "check_rendering", "require"]

EGL_PACKAGES = "libegl1 libgl1-mesa-dri"
OSMESA_PACKAGE = "libosmesa6"
_WINDOW = "VTK_DEFAULT_OPENGL_WINDOW"
_DRI_DIRS = (
    "/usr/lib/x86_64-linux-gnu/dri",
    "/usr/lib/aarch64-linux-gnu/dri",
    "/usr/lib64/dri",
    "/usr/lib/dri",
    "/usr/local/lib/dri",
)


class RenderingError(FlexdaeError):
    """Rendering or plotting is not possible: a system library or a Python package is missing."""


def require(module: str, extra: str = "viz"):
    """Import an optional dependency or raise RenderingError with the pip command."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise RenderingError(
            f"{module} is not installed ({e}); install it with "
            f"`pip install 'flexdae[{extra}]'` or `pip install {module.split('.')[0]}`"
        ) from None


def _find(name: str) -> str | None:
    return ctypes.util.find_library(name)


def _mesa_dri_driver() -> bool:
    dirs = [d for d in os.environ.get("LIBGL_DRIVERS_PATH", "").split(os.pathsep) if d]
    dirs += list(_DRI_DIRS)
    return any(glob.glob(os.path.join(d, "*_dri.so")) for d in dirs) or bool(
        glob.glob("/usr/lib/*/libgallium*.so")
    )


def _egl() -> tuple[bool, str]:
    if not _find("EGL"):
        return False, "libEGL.so.1 (the EGL loader) was not found"
    if _find("EGL_nvidia"):
        return True, ""
    if not _find("EGL_mesa"):
        return False, "no EGL vendor library (libEGL_mesa.so.0 or libEGL_nvidia.so.0) was found"
    if not _mesa_dri_driver():
        return False, "Mesa has no DRI driver (e.g. swrast_dri.so)"
    return True, ""


def _osmesa() -> bool:
    return bool(_find("OSMesa"))


def check_rendering() -> str:
    """Check the system OpenGL libraries and pick VTK's off-screen backend.

    Call before importing pyvista/vtk or creating a plotter. When
    ``VTK_DEFAULT_OPENGL_WINDOW`` is unset it is set to the EGL window (or
    to OSMesa when only OSMesa is present) for this process.

    Returns
    -------
    str
        ``"egl"``, ``"osmesa"``, ``"x11"`` or ``"unchecked"``.

    Raises
    ------
    RenderingError
        Naming the missing library and the Debian packages that provide it.
    """
    if os.environ.get("FLEXDAE_SKIP_GL_CHECK"):
        return "unchecked"
    if not sys.platform.startswith("linux"):
        return "unchecked"
    requested = os.environ.get(_WINDOW, "")
    if requested == "vtkOSOpenGLRenderWindow":
        if not _osmesa():
            raise RenderingError(
                f"{_WINDOW}=vtkOSOpenGLRenderWindow asks for OSMesa but libOSMesa.so was not "
                f"found: install it with `apt-get install {OSMESA_PACKAGE}`, or unset "
                f"{_WINDOW} to use EGL (`apt-get install {EGL_PACKAGES}`)"
            )
        return "osmesa"
    if requested == "vtkXOpenGLRenderWindow":
        if not os.environ.get("DISPLAY") or not _find("GL"):
            raise RenderingError(
                f"{_WINDOW}=vtkXOpenGLRenderWindow needs an X display (DISPLAY is "
                f"{os.environ.get('DISPLAY')!r}) and libGL.so.1 (`apt-get install libgl1 "
                f"libgl1-mesa-dri`); unset {_WINDOW} to render off-screen with EGL"
            )
        return "x11"
    ok, why = _egl()
    if ok:
        os.environ.setdefault(_WINDOW, "vtkEGLRenderWindow")
        return "egl"
    if requested == "vtkEGLRenderWindow":
        raise RenderingError(
            f"off-screen rendering with EGL is not possible: {why}. Install "
            f"`apt-get install {EGL_PACKAGES}` (or `{OSMESA_PACKAGE}` and set "
            f"{_WINDOW}=vtkOSOpenGLRenderWindow)"
        )
    if _osmesa():
        os.environ[_WINDOW] = "vtkOSOpenGLRenderWindow"
        return "osmesa"
    if os.environ.get("DISPLAY") and _find("GL"):
        return "x11"
    raise RenderingError(
        f"off-screen rendering is not possible: {why}, and libOSMesa.so was not found. "
        f"Install the EGL libraries with `apt-get install {EGL_PACKAGES}` (or "
        f"`apt-get install {OSMESA_PACKAGE}` and set {_WINDOW}=vtkOSOpenGLRenderWindow); "
        "without them VTK crashes instead of raising"
    )
