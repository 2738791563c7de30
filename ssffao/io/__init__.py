"""Image, depth and camera file formats.

Everything ssffao reads or writes from disk, other than the G-buffer ``.npz`` of
:mod:`ssffao.gbuffer`, goes through this package, one module per job:

=========================  =================================================================
:mod:`~ssffao.io.atomic`   atomic writes (temporary file, fsync, rename), output checks
:mod:`~ssffao.io.images`   :func:`read_image` / :func:`write_image` by extension; ``.npy``,
                           ``.npz``
:mod:`~ssffao.io.pfm`      portable float maps
:mod:`~ssffao.io.exr`      OpenEXR
:mod:`~ssffao.io.png`      PNG through Pillow: 16-bit depth with its encoding, AO, pictures
:mod:`~ssffao.io.tiff`     TIFF through tifffile: float or integer depth, AO, normals
:mod:`~ssffao.io.ao`       AO results: :func:`save_ao`, :func:`load_ao`
:mod:`~ssffao.io.jsonfile` the one JSON reader
:mod:`~ssffao.io.schema`   the declarative JSON object validator
:mod:`~ssffao.io.camera_json` camera JSON in every common form
:mod:`~ssffao.io.depth`    depth images (Blender EXRs included) and normal passes into a
                           G-buffer
=========================  =================================================================

Conventions are those of :mod:`ssffao.camera`: linear depth ``d = -z_view > 0`` with
``+inf`` for sky, row 0 is the **top** row of the image, and a buffer includes its guard
band (``gx`` columns and ``gy`` rows on each side); AO results are float32 visibility in
``[0, 1]`` of the inner size ``(H - 2 gy) x (W - 2 gx)``.

Every reader raises :class:`FileNotFoundError` for a missing file and :class:`ValueError`
naming the file and the problem for an unreadable or malformed one (never a bare
exception from the underlying library). Every writer is atomic
(:mod:`ssffao.io.atomic`).
"""

from ._common import IMAGE_EXTENSIONS
from .ao import AO_EXTENSIONS, load_ao, save_ao
from .atomic import atomic_write_bytes, atomic_write_text, check_output_path
from .camera_json import DEPTH_KINDS, parse_camera, read_camera_json, write_camera_json
from .depth import BLENDER_BACKGROUND, gbuffer_from_depth, gbuffer_from_depth_image, \
    read_depth, read_normals
from .exr import read_exr, write_exr
from .images import read_image, read_metadata, write_image
from .jsonfile import read_json
from .pfm import read_pfm, write_pfm
from .tiff import read_tiff, write_tiff
from .png import read_ao_png, read_depth_png, write_ao_png, write_depth_png, write_picture_png, \
    write_png

__all__ = [
    "IMAGE_EXTENSIONS",
    "AO_EXTENSIONS",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_path",
    "DEPTH_KINDS",
    "BLENDER_BACKGROUND",
    "read_image",
    "write_image",
    "read_metadata",
    "read_pfm",
    "write_pfm",
    "read_tiff",
    "write_tiff",
    "read_exr",
    "write_exr",
    "read_depth_png",
    "write_depth_png",
    "read_ao_png",
    "write_ao_png",
    "write_png",
    "write_picture_png",
    "read_json",
    "read_camera_json",
    "parse_camera",
    "write_camera_json",
    "read_depth",
    "read_normals",
    "gbuffer_from_depth",
    "gbuffer_from_depth_image",
    "save_ao",
    "load_ao",
]
