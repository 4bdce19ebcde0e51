"""The camera a survey was taken with: focal length, principal point, image size, lens distortion.

The shipped detector's GPS subnet and its size prior (``range.json``) were learned on ONE camera:
the synthetic one, 65 degrees of horizontal field of view across 1920 x 1080 pixels
(:data:`TRAINED_FOCAL_PX`). Another camera (a wider lens, frames of another size) puts a sign of
the same apparent size at another range, so ``detect`` needs to know it: a :class:`Camera` per
segment, from (in this order, :func:`resolve_cameras`)

1. ``--camera camera.json`` (:func:`read_camera_file`; docs/inputs.md "The camera"),
2. ``--hfov DEG``: a pinhole with that horizontal field of view across the frame width,
3. the photos' EXIF (``FocalLengthIn35mmFilm``: ``f_px = f35 * W / 36``; else ``FocalLength``
   with ``FocalPlaneXResolution``: ``f_px = f_mm * px_per_mm * W / PixelXDimension``),
4. else the trained camera: 65 degrees across the frame width.

Pixel convention (OpenCV): ``u`` right, ``v`` down, pixel ``(0, 0)``'s top-left corner at
``(0, 0)``; the normalised image coordinates of a pixel are ``((u - cx) / fx, (v - cy) / fy)``
after undoing the lens distortion (``k1, k2, p1, p2[, k3]``, OpenCV's model,
``cv2.undistortPoints``). How the offsets use it: :mod:`signhunter.detect.camera_offsets`.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from signhunter.errors import ConfigError, InputError

TRAINED_HFOV_DEG = 65.0  # the synthetic camera every shipped model was trained on
TRAINED_WIDTH, TRAINED_HEIGHT = 1920, 1080
FILM_WIDTH_MM = 36.0  # the 35 mm film frame's width (FocalLengthIn35mmFilm)
CAMERA_KEYS = ("width", "height", "fx", "fy", "cx", "cy", "hfov_deg", "mount_height_m")
SOURCES = ("camera file", "--hfov", "exif", "trained")


def focal_from_hfov(width: float, hfov_deg: float) -> float:
    """``f = (W / 2) / tan(hfov / 2)``: the focal length in pixels of a pinhole ``width`` px
    wide with horizontal field of view ``hfov_deg``."""
    return (float(width) / 2.0) / math.tan(math.radians(float(hfov_deg)) / 2.0)


TRAINED_FOCAL_PX = focal_from_hfov(TRAINED_WIDTH, TRAINED_HFOV_DEG)  # 1506.9 px


def _number(value, name: str, lo: float = 0.0, hi: float = math.inf, low_open=True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < lo or (low_open and v == lo) or v > hi:
        lo_s = f"> {lo:g}" if low_open else f">= {lo:g}"
        rng = lo_s if hi == math.inf else f"{lo_s} and <= {hi:g}"
        raise ConfigError(f"{name}: expected a finite number {rng}, got {value!r}")
    return v


@dataclass(frozen=True)
class Camera:
    """A pinhole with optional OpenCV lens distortion, for frames ``width x height``.

    ``source`` says where it came from (one of :data:`SOURCES`), ``origin`` which file or option
    (a camera file's path, the EXIF photo); ``mount_height_m`` is recorded (the trained camera's
    is 2.3 m) but not used by the offsets. Checked on construction (ConfigError saying what was
    expected and what came).
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] = ()  # k1, k2, p1, p2[, k3]; () for none
    mount_height_m: float | None = None
    source: str = "trained"
    origin: str = ""

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name}: expected a whole number of pixels >= 1, got {v!r}")
        _number(self.fx, "fx")
        _number(self.fy, "fy")
        _number(self.cx, "cx", 0.0, self.width, low_open=False)
        _number(self.cy, "cy", 0.0, self.height, low_open=False)
        d = self.distortion
        if not isinstance(d, tuple) or len(d) not in (0, 4, 5):
            raise ConfigError(
                f"distortion: expected 4 or 5 numbers (k1, k2, p1, p2[, k3]), got {d!r}"
            )
        for name, v in zip(("k1", "k2", "p1", "p2", "k3"), d, strict=False):
            _number(v, f"distortion {name}", -math.inf, low_open=False)
        if self.mount_height_m is not None:
            _number(self.mount_height_m, "mount_height_m", 0.0, 100.0)
        if self.source not in SOURCES:
            raise ConfigError(f"camera source: expected one of {', '.join(SOURCES)}")

    @property
    def hfov_deg(self) -> float:
        """The horizontal field of view across the width (distortion ignored)."""
        return math.degrees(2.0 * math.atan(self.width / 2.0 / self.fx))

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def is_trained(self) -> bool:
        """Whether the offsets of the shipped models hold as they are: the trained focal
        length (within 0.1 %), the principal point at the centre, no distortion."""
        return (
            abs(self.fx / TRAINED_FOCAL_PX - 1.0) < 1e-3
            and abs(self.fy / TRAINED_FOCAL_PX - 1.0) < 1e-3
            and abs(self.cx - self.width / 2.0) <= 0.5
            and abs(self.cy - self.height / 2.0) <= 0.5
            and not any(self.distortion)
        )

    def normalized(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        """Pixels ``(u, v)`` to undistorted normalised coordinates ``(x, y)`` (``x = X / Z``)."""
        u, v = np.broadcast_arrays(np.asarray(u, np.float64), np.asarray(v, np.float64))
        if not any(self.distortion):
            return (u - self.cx) / self.fx, (v - self.cy) / self.fy
        import cv2

        pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
        out = cv2.undistortPoints(pts, self.matrix, np.asarray(self.distortion, np.float64))
        out = out.reshape(-1, 2)
        return out[:, 0].reshape(u.shape), out[:, 1].reshape(v.shape)

    def bearing_deg(self, u, v=None) -> np.ndarray:
        """Degrees to the right of the optical axis of the pixel column ``u`` (at row ``v``,
        default the principal point's): ``atan(x)``."""
        x, _ = self.normalized(u, self.cy if v is None else v)
        return np.degrees(np.arctan(x))

    def scaled_to(self, width: int, height: int) -> Camera:
        """The same camera for frames resized to ``width x height`` (the same aspect, within
        1 %); ConfigError for another aspect (a crop, not a resize)."""
        if (width, height) == (self.width, self.height):
            return self
        sx, sy = width / self.width, height / self.height
        if abs(sx / sy - 1.0) > 0.01:
            raise ConfigError(
                f"the camera is for {self.width}x{self.height} frames, these are "
                f"{width}x{height}: expected the same size or a resize of it"
            )
        return replace(
            self,
            width=int(width),
            height=int(height),
            fx=self.fx * sx,
            fy=self.fy * sy,
            cx=self.cx * sx,
            cy=self.cy * sy,
        )

    def describe(self) -> str:
        """One phrase for a summary: field of view, focal length, size and source."""
        where = {"camera file": "from --camera", "--hfov": "from --hfov", "exif": "from EXIF"}
        lens = ", distortion" if any(self.distortion) else ""
        origin = f" {self.origin}" if self.source == "camera file" and self.origin else ""
        return (
            f"{self.hfov_deg:.1f} deg, f {self.fx:.0f} px at {self.width}x{self.height}{lens}"
            + (
                f" {where[self.source]}"
                if self.source in where
                else ": the trained one, none given"
            )
            + origin
        )

    def to_dict(self) -> dict:
        d = asdict(self)
        d["distortion"] = list(self.distortion)
        d["hfov_deg"] = round(self.hfov_deg, 6)
        return d


def from_hfov(width: int, height: int, hfov_deg: float, source: str = "--hfov") -> Camera:
    """A centred pinhole with square pixels and ``hfov_deg`` across ``width``."""
    hfov = _number(hfov_deg, "hfov", 0.0, 179.0)
    f = focal_from_hfov(width, hfov)
    return Camera(int(width), int(height), f, f, width / 2.0, height / 2.0, source=source)


def trained_camera(width: int, height: int) -> Camera:
    """The camera the shipped models assume: 65 degrees across the frame width."""
    return from_hfov(width, height, TRAINED_HFOV_DEG, source="trained")


def focal_from_exif(lens) -> float | None:
    """The focal length in pixels an :class:`~signhunter.io.exif.ExifLens` gives, or None:
    ``f35 * W / 36`` from FocalLengthIn35mmFilm (the 35 mm frame is 36 mm wide), else
    ``f_mm * px_per_mm * W / plane_width`` from FocalLength and FocalPlaneXResolution."""
    if lens.focal_35mm:
        return lens.focal_35mm * lens.width / FILM_WIDTH_MM
    if lens.focal_mm and lens.plane_px_per_mm:
        plane_w = lens.plane_width_px or lens.width
        return lens.focal_mm * lens.plane_px_per_mm * lens.width / plane_w
    return None


def from_exif(path: str | Path) -> Camera | None:
    """The camera of one photo's EXIF lens tags (a centred pinhole), None without them or
    for a photo whose header cannot be read."""
    from signhunter.io.exif import read_exif_lens

    try:
        lens = read_exif_lens(path)
    except InputError:
        return None
    f = focal_from_exif(lens)
    if f is None or not math.isfinite(f) or f <= 0:
        return None
    w, h = lens.width, lens.height
    return Camera(w, h, f, f, w / 2.0, h / 2.0, source="exif", origin=str(path))


def camera_from_dict(doc: dict, origin: str = "") -> Camera:
    """A :class:`Camera` from camera.json's object (docs/inputs.md); ConfigError for a
    missing, unknown or bad field."""
    if not isinstance(doc, dict):
        raise ConfigError(f"expected a JSON object of camera fields, got {type(doc).__name__}")
    allowed = set(CAMERA_KEYS) | {"distortion", "name"}
    unknown = sorted(set(doc) - allowed)
    if unknown:
        raise ConfigError(
            f"unknown field(s) {', '.join(unknown)}: expected {', '.join(sorted(allowed))}"
        )
    missing = [k for k in ("width", "height") if k not in doc]
    if missing:
        raise ConfigError(f"missing {' and '.join(missing)}: the frame size in pixels")
    w, h = doc["width"], doc["height"]
    if "fx" in doc and "hfov_deg" in doc:
        raise ConfigError("give fx (pixels) or hfov_deg, not both")
    if "fx" not in doc and "hfov_deg" not in doc:
        raise ConfigError("missing the focal length: expected fx (pixels) or hfov_deg")
    if "fx" in doc:
        fx = doc["fx"]
    else:
        Camera(w, h, 1.0, 1.0, 0.0, 0.0)  # the size checked before it is used
        fx = focal_from_hfov(w, _number(doc["hfov_deg"], "hfov_deg", 0.0, 179.0))
    fy = doc.get("fy", fx)
    cx = doc.get("cx", w / 2.0 if isinstance(w, (int, float)) else w)
    cy = doc.get("cy", h / 2.0 if isinstance(h, (int, float)) else h)
    dist = doc.get("distortion", [])
    if isinstance(dist, dict):
        names = ("k1", "k2", "p1", "p2", "k3")
        bad = sorted(set(dist) - set(names))
        if bad:
            raise ConfigError(f"distortion: unknown {', '.join(bad)}: expected k1, k2, p1, p2, k3")
        dist = [dist.get(k, 0.0) for k in names[: 5 if "k3" in dist else 4]]
    if not isinstance(dist, list):
        raise ConfigError(f"distortion: expected a list [k1, k2, p1, p2(, k3)], got {dist!r}")
    return Camera(
        w,
        h,
        fx,
        fy,
        cx,
        cy,
        tuple(dist),
        doc.get("mount_height_m"),
        source="camera file",
        origin=origin,
    )


def read_camera_file(path: str | Path) -> Camera:
    """A :class:`Camera` from a camera.json; one-line InputError naming the file for a missing
    or unreadable file, bad JSON or a bad field."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise InputError(f"cannot read the camera file ({err.strerror or err})", path) from None
    try:
        doc = json.loads(text)
    except ValueError as err:
        raise InputError(f"not JSON ({err})", path) from None
    try:
        return camera_from_dict(doc, str(path))
    except ConfigError as err:
        raise InputError(f"bad camera file: {err.message}", path) from None


class CameraSet:
    """The camera of each segment (:func:`resolve_cameras`), for the frames' own sizes.

    ``for_frame(segment, width, height)`` is the segment's camera scaled to a frame of that size
    (:meth:`Camera.scaled_to`; the trained camera is rebuilt for it); a segment not resolved
    gets the trained camera.
    """

    def __init__(self, cameras: dict[str, Camera]):
        self.cameras = dict(cameras)
        self._sized: dict[tuple[str, int, int], Camera] = {}

    def for_frame(self, segment: str, width: int, height: int) -> Camera:
        key = (str(segment), int(width), int(height))
        cam = self._sized.get(key)
        if cam is None:
            base = self.cameras.get(key[0])
            if base is None or base.source == "trained":
                cam = trained_camera(key[1], key[2])
            else:
                cam = base.scaled_to(key[1], key[2])
            self._sized[key] = cam
        return cam

    def all_trained(self) -> bool:
        return all(c.is_trained() for c in self.cameras.values())

    def key(self) -> list:
        """What the run key holds of them (segment, camera), in segment order."""
        return [[s, self.cameras[s].to_dict()] for s in sorted(self.cameras)]

    def describe(self) -> str:
        """The summary's phrase: the one camera, or how many and the first."""
        texts = sorted({c.describe() for c in self.cameras.values()})
        if not texts:
            return "no camera"
        if len(texts) == 1:
            return f"camera {texts[0]}"
        return f"{len(texts)} cameras ({texts[0]}; ...; see the table's metadata)"

    def metadata(self) -> dict:
        return {s: c.to_dict() for s, c in sorted(self.cameras.items())}


def resolve_cameras(
    frames, roots: dict, camera_file: str | Path | None = None, hfov_deg: float | None = None
) -> CameraSet:
    """Each segment's camera from the sources in order (module docstring): the camera file,
    ``hfov_deg``, the EXIF of the segment's first frame, the trained camera. ``frames`` is a
    FRAMES table (``segment, image, width, height``); ``roots[segment] / image`` the file.
    A camera file for frames of another size is scaled to them when it is a resize, else a
    one-line InputError naming the file."""
    if camera_file is not None and hfov_deg is not None:
        raise ConfigError("give the camera as --camera FILE or --hfov DEG, not both")
    given = read_camera_file(camera_file) if camera_file is not None else None
    cameras: dict[str, Camera] = {}
    if len(frames) == 0:
        return CameraSet(cameras)
    first = frames.drop_duplicates("segment", keep="first")
    for seg, image, w, h in first[["segment", "image", "width", "height"]].itertuples(index=False):
        w, h = int(w), int(h)
        if given is not None:
            try:
                cameras[seg] = given.scaled_to(w, h)
            except ConfigError as err:
                raise InputError(err.message, camera_file) from None
        elif hfov_deg is not None:
            cameras[seg] = from_hfov(w, h, hfov_deg)
        else:
            cam = None
            if image is not None and seg in roots:
                cam = from_exif(Path(roots[seg]) / str(image))
            try:
                cameras[seg] = cam.scaled_to(w, h) if cam is not None else trained_camera(w, h)
            except ConfigError:  # a rotated photo, or tags of another image: not trusted
                cameras[seg] = trained_camera(w, h)
    return CameraSet(cameras)
