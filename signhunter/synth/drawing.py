"""The drawing kit of sign faces: outlines, a pen in unit coordinates, block arrows, curves
and text fitted to a box, all with OpenCV at sub-pixel precision (``SHIFT`` fixed-point bits).

Used by :mod:`.symbols` (pictograms), :mod:`.faces` (sign faces and backs) and
:mod:`.distractors` (look-alikes); nothing here knows a sign class.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from signhunter.errors import unknown_name

SHIFT = 4  # fixed-point bits for sub-pixel polygon vertices (cv2 ``shift``)
SCALE = 1 << SHIFT
FONT = cv2.FONT_HERSHEY_DUPLEX


# --------------------------------------------------------------------------------- outlines
def outline(shape: str, w: float, h: float) -> np.ndarray:
    """Outline polygon of a shape filling a ``w`` x ``h`` box, as (n, 2) float (x, y) vertices
    in box coordinates (0..w, 0..h). The crossbuck is the union of two polygons and is returned
    as (2, 4, 2) (one rectangle per blade)."""
    if shape == "rectangle":
        r = 0.06 * min(w, h)  # MUTCD signs have rounded corners (radius ~1.5 in on 24 in)
        return rounded_rect(0, 0, w, h, r)
    if shape == "diamond":
        return np.array([(w / 2, 0), (w, h / 2), (w / 2, h), (0, h / 2)], float)
    if shape == "octagon":
        a = 1 / (2 + math.sqrt(2))  # corner cut of a regular octagon in a unit square
        u = np.array(
            [(a, 0), (1 - a, 0), (1, a), (1, 1 - a), (1 - a, 1), (a, 1), (0, 1 - a), (0, a)]
        )
        return u * (w, h)
    if shape == "circle":
        t = np.linspace(0, 2 * np.pi, 96, endpoint=False)
        return np.stack([w / 2 * (1 + np.cos(t)), h / 2 * (1 + np.sin(t))], 1)
    if shape == "triangle":  # yield: point down
        return np.array([(0, 0), (w, 0), (w / 2, h)], float)
    if shape == "pentagon":  # school: vertical sides up to mid-height, then to the apex
        return np.array([(w / 2, 0), (w, h / 2), (w, h), (0, h), (0, h / 2)], float)
    if shape == "pennant":  # isosceles triangle pointing right (into the road)
        return np.array([(0, 0), (w, h / 2), (0, h)], float)
    if shape == "shield_interstate":
        return _interstate_outline(w, h)
    if shape == "crossbuck":
        return _crossbuck_blades(w, h)
    raise unknown_name("sign shape", shape, SHAPE_NAMES)


SHAPE_NAMES = (
    "rectangle",
    "diamond",
    "octagon",
    "circle",
    "triangle",
    "pentagon",
    "pennant",
    "shield_interstate",
    "crossbuck",
)


def rounded_rect(x0, y0, x1, y1, r, n=6) -> np.ndarray:
    pts = []
    for cx, cy, a0 in ((x1 - r, y0 + r, -90), (x1 - r, y1 - r, 0), (x0 + r, y1 - r, 90),
                       (x0 + r, y0 + r, 180)):  # fmt: skip
        for k in range(n + 1):
            a = math.radians(a0 + 90 * k / n)
            pts.append((cx + r * math.cos(a), cy + r * math.sin(a)))
    return np.array(pts, float)


def _interstate_outline(w, h) -> np.ndarray:
    # Top edge: two shallow lobes meeting in a dip at the centre; sides bulge, then run to a
    # point at the bottom (the shape of the M1-1 cut-out).
    pts = []
    for k in range(13):  # top edge, left to right: high at the lobes, dipping at the centre
        x = k / 12
        pts.append((x, 0.1 - 0.08 * math.sin(2 * math.pi * x) ** 2))
    right = []
    for k in range(1, 17):  # right side, top to bottom point
        t = k / 16
        x = 1 - 0.5 * t**2.2 + 0.03 * math.sin(math.pi * t)
        right.append((min(x, 1.0), 0.1 + 0.9 * t))
    pts += right
    pts += [(1 - x, y) for x, y in reversed(right[:-1])]
    return np.array(pts, float) * (w, h)


def _crossbuck_blades(w, h) -> np.ndarray:
    # Two blades of length L and width t crossing at 90 degrees; the box side is (L + t)/sqrt2.
    s = min(w, h)
    t = s * math.sqrt(2) * 9 / 57  # blade width: 9 in of (48 + 9) in
    c = np.array([w / 2, h / 2])
    blades = []
    for ang in (45, -45):
        a = math.radians(ang)
        u = np.array([math.cos(a), math.sin(a)])
        v = np.array([-u[1], u[0]])
        length = s * math.sqrt(2) - t  # L from the box side
        hl, ht = length / 2, t / 2
        blades.append([c + u * hl + v * ht, c - u * hl + v * ht, c - u * hl - v * ht,
                       c + u * hl - v * ht])  # fmt: skip
    return np.array(blades, float)


def outline_area_fraction(shape: str, w: float, h: float) -> float:
    """Area of the outline over the box area (shoelace; the crossbuck by inclusion-exclusion)."""
    if shape == "crossbuck":
        t = min(w, h) * math.sqrt(2) * 9 / 57
        length = min(w, h) * math.sqrt(2) - t
        return (2 * length * t - t * t) / (w * h)
    p = outline(shape, w, h)
    x, y = p[:, 0], p[:, 1]
    return abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2 / (w * h)


def to_px(pts: np.ndarray) -> np.ndarray:
    # Box coordinate 0 is the left edge of pixel 0, i.e. pixel-centre coordinate -0.5.
    return np.round((np.asarray(pts) - 0.5) * SCALE).astype(np.int32)


def fill(img: np.ndarray, pts, colour) -> None:
    cv2.fillPoly(img, [to_px(pts)], colour, lineType=cv2.LINE_AA, shift=SHIFT)


def outline_mask(shape: str, w: int, h: int) -> np.ndarray:
    """uint8 (h, w) mask of the outline; the edge is antialiased by 4x supersampling, so the
    mask's mean is the outline's area fraction (cv2's LINE_AA fill would add half a pixel)."""
    k = SUPERSAMPLE
    big = np.zeros((h * k, w * k), np.uint8)
    poly = outline(shape, w * k, h * k)
    for p in poly if shape == "crossbuck" else [poly]:
        pts = np.round((p - 0.5) * SCALE).astype(np.int32)
        cv2.fillPoly(big, [pts], 255, lineType=cv2.LINE_8, shift=SHIFT)
    return cv2.resize(big, (w, h), interpolation=cv2.INTER_AREA)


SUPERSAMPLE = 4


# ------------------------------------------------------------------------------------ pen
class Pen:
    """Draws in unit coordinates of a box (x0, y0, x1, y1) of the image; ``square`` keeps the
    unit square square (centred in the box)."""

    def __init__(self, img, box, square=True):
        x0, y0, x1, y1 = box
        self.img = img
        if square:
            s = min(x1 - x0, y1 - y0)
            x0, y0 = (x0 + x1 - s) / 2, (y0 + y1 - s) / 2
            self.sx = self.sy = s
        else:
            self.sx, self.sy = x1 - x0, y1 - y0
        self.x0, self.y0 = x0, y0
        self.unit = min(self.sx, self.sy)

    def p(self, pts) -> np.ndarray:
        a = np.asarray(pts, float).reshape(-1, 2)
        return np.stack([self.x0 + a[:, 0] * self.sx, self.y0 + a[:, 1] * self.sy], 1)

    def poly(self, pts, colour):
        fill(self.img, self.p(pts), colour)

    def line(self, pts, width, colour):
        q = to_px(self.p(pts) + 0.0)
        th = max(1, int(round(width * self.unit)))
        cv2.polylines(self.img, [q], False, colour, th, cv2.LINE_AA, SHIFT)
        for pt in (q[0], q[-1]):  # round caps
            cv2.circle(self.img, tuple(int(v) for v in pt), th * SCALE // 2, colour, -1,
                       cv2.LINE_AA, SHIFT)  # fmt: skip

    def circle(self, c, r, colour, width=None):
        (cx, cy), rr = self.p([c])[0], r * self.unit
        th = -1 if width is None else max(1, int(round(width * self.unit)))
        cv2.circle(self.img, (int(round((cx - 0.5) * SCALE)), int(round((cy - 0.5) * SCALE))),
                   int(round(rr * SCALE)), colour, th, cv2.LINE_AA, SHIFT)  # fmt: skip

    def ellipse(self, c, axes, angle, colour):
        (cx, cy) = self.p([c])[0]
        cv2.ellipse(self.img, ((float(cx - 0.5), float(cy - 0.5)),
                               (2 * axes[0] * self.sx, 2 * axes[1] * self.sy), angle),
                    colour, -1, cv2.LINE_AA)  # fmt: skip

    def arrow_path(self, pts, width, colour, head=2.6):
        """A thick polyline ending in a triangular head (head width = head * line width)."""
        pts = np.asarray(pts, float)
        d = pts[-1] - pts[-2]
        d = d / (np.hypot(*d) + 1e-12)
        n = np.array([-d[1], d[0]])
        hl = head * width * 0.9
        base = pts[-1] - d * hl
        self.line(np.vstack([pts[:-1], base + d * 0.05 * width]), width, colour)
        hw = head * width / 2
        self.poly([pts[-1], base + n * hw, base - n * hw], colour)


def arrow_poly(angle_deg: float, shaft=0.11, head_w=0.34, head_l=0.34, x0=0.08, x1=0.92):
    """Block arrow in the unit square pointing at ``angle_deg`` (0 = right, 90 = up)."""
    hx = x1 - head_l
    pts = np.array([(x0, 0.5 - shaft), (hx, 0.5 - shaft), (hx, 0.5 - head_w), (x1, 0.5),
                    (hx, 0.5 + head_w), (hx, 0.5 + shaft), (x0, 0.5 + shaft)])  # fmt: skip
    return rotate(pts, angle_deg)


def double_arrow_poly(shaft=0.11, head_w=0.3, head_l=0.28):
    pts = np.array([(0.05, 0.5), (0.05 + head_l, 0.5 - head_w), (0.05 + head_l, 0.5 - shaft),
                    (0.95 - head_l, 0.5 - shaft), (0.95 - head_l, 0.5 - head_w), (0.95, 0.5),
                    (0.95 - head_l, 0.5 + head_w), (0.95 - head_l, 0.5 + shaft),
                    (0.05 + head_l, 0.5 + shaft), (0.05 + head_l, 0.5 + head_w)])  # fmt: skip
    return pts


def rotate(pts, angle_deg):
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    q = np.asarray(pts, float) - 0.5
    # y grows downwards, so a counter-clockwise angle on screen flips the sine.
    return np.stack([q[:, 0] * c + q[:, 1] * s, -q[:, 0] * s + q[:, 1] * c], 1) + 0.5


def bezier(p0, p1, p2, n=16):
    t = np.linspace(0, 1, n)[:, None]
    p0, p1, p2 = (np.array(p, float) for p in (p0, p1, p2))
    return (1 - t) ** 2 * p0 + 2 * (1 - t) * t * p1 + t**2 * p2


# ----------------------------------------------------------------------------------- text
def sub(box, fx0, fy0, fx1, fy1, square=False):
    x0, y0, x1, y1 = box
    w, h = x1 - x0, y1 - y0
    if square:
        s = min(w, h)
        x0, y0, w, h = x0 + (w - s) / 2, y0 + (h - s) / 2, s, s
    return (x0 + fx0 * w, y0 + fy0 * h, x0 + fx1 * w, y0 + fy1 * h)


def text_scale(text: str, bw: float, bh: float, max_fill: float) -> float:
    (tw, th), _ = cv2.getTextSize(text, FONT, 1.0, 2)
    return max(0.05, min(bw * max_fill / tw, bh * max_fill / th))


def fit_text(img, text: str, box, colour, max_fill=0.9, scale=None) -> None:
    """Draw ``text`` as large as fits in ``box`` (or at ``scale``), centred."""
    if not text.strip():
        return
    x0, y0, x1, y1 = box
    if scale is None:
        scale = text_scale(text, x1 - x0, y1 - y0, max_fill)
    thick = max(1, int(round(2 * scale)))
    (tw, th), _ = cv2.getTextSize(text, FONT, scale, thick)
    org = (int(round((x0 + x1 - tw) / 2)), int(round((y0 + y1 + th) / 2)))
    cv2.putText(img, text, org, FONT, scale, colour, thick, cv2.LINE_AA)


def text_lines(img, text: str, box, colour) -> None:
    """Lines of ``text`` stacked in ``box``; lines of digits get twice the height."""
    lines = text.split("\n")
    if not lines:
        return
    wts = [2.0 if ln.strip().isdigit() and len(ln.strip()) > 1 else 1.0 for ln in lines]
    if len(lines) > 1 and all(ln.strip().isdigit() for ln in lines[1:]):
        # Mile markers: MILE over stacked single digits, which are larger than the word.
        wts = [1.0] + [1.3 if len(lines) > 2 else 2.0] * (len(lines) - 1)
    x0, y0, x1, y1 = box
    tot = sum(wts)
    # One letter size for all plain lines (as on a real sign: a long line is not drawn with
    # smaller letters than a short one unless it must be, then all shrink together).
    heights = [(y1 - y0) * wt / tot for wt in wts]
    common = min(
        (text_scale(ln, x1 - x0, hg, 0.82) for ln, hg, wt in zip(lines, heights, wts, strict=True)
         if wt == 1.0 and ln.strip()),
        default=None,
    )  # fmt: skip
    y = y0
    for ln, hg, wt in zip(lines, heights, wts, strict=True):
        scale = common if (wt == 1.0 and common is not None) else None
        fit_text(img, ln, (x0, y, x1, y + hg), colour, max_fill=0.82, scale=scale)
        y += hg


def erode(mask: np.ndarray, r: float) -> np.ndarray:
    k = int(round(r))
    if k <= 0:
        return mask
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1))
    # Outside the image counts as outside the sign (OpenCV's default border would not erode).
    return cv2.erode(mask, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)
