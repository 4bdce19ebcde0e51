"""Drawing sign faces (and backs) as RGBA images, with OpenCV for speed.

``render_face(cls, height_px)`` returns an (h, w, 4) uint8 image whose aspect is the sign's
width_m / height_m and whose alpha channel is the sign's outline (255 inside, 0 outside,
antialiased edge), ready to be warped onto a frame by the renderer. Faces are simple but
distinct: shape, colour scheme, border, legend text and a pictogram per class. Classes that
the MUTCD makes near-identical (cardinal-direction plaques, arrow plaques, speed limits,
route shields with different numbers) are drawn by the same code with only the legend
changed, so they stay near-identical here too.

With ``rng=None`` a face is deterministic. With a numpy Generator an instance may pick a
variant legend (route number, street name, mile number) and gets small wear: a colour shift,
fading towards grey and a few dirt spots. Only the legend choice and wear use the generator,
in a fixed order, so a seeded generator gives the same face every time.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from signhunter.errors import unknown_name
from signhunter.synth.catalogue import BLACK, GREEN, RED, WHITE, SignClass
from signhunter.synth.drawing import (
    Pen,
    arrow_poly,
    erode,
    fill,
    fit_text,
    outline_mask,
    sub,
    text_lines,
)
from signhunter.synth.symbols import draw_symbol

ALUMINIUM = (168, 171, 174)


def face_size(cls: SignClass, height_px: int) -> tuple[int, int]:
    """(width, height) in pixels of a face drawn ``height_px`` tall."""
    h = max(4, int(height_px))
    return max(4, int(round(h * cls.width_m / cls.height_m))), h


def _content_box(shape: str, w: int, h: int, inset: float):
    """Box (x0, y0, x1, y1) where the legend goes, inside the border."""
    if shape == "rectangle":
        return (inset, inset, w - inset, h - inset)
    if shape == "diamond":
        return (0.25 * w + inset * 0.3, 0.25 * h + inset * 0.3, 0.75 * w - inset * 0.3,
                0.75 * h - inset * 0.3)  # fmt: skip
    if shape == "octagon":
        return (0.1 * w, 0.3 * h, 0.9 * w, 0.7 * h)
    if shape == "circle":
        return (0.2 * w, 0.2 * h, 0.8 * w, 0.8 * h)
    if shape == "triangle":
        return (0.28 * w, 0.12 * h, 0.72 * w, 0.42 * h)
    if shape == "pentagon":
        return (0.12 * w, 0.32 * h, 0.88 * w, 0.92 * h)
    if shape == "pennant":
        return (0.08 * w, 0.3 * h, 0.55 * w, 0.7 * h)
    return (0.2 * w, 0.2 * h, 0.8 * w, 0.8 * h)


def _pick_legend(cls: SignClass, rng) -> str:
    if rng is None or not cls.variants:
        return cls.legend
    k = int(rng.integers(0, len(cls.variants) + 1))
    return cls.legend if k == 0 else cls.variants[k - 1]


def _base(cls: SignClass, w: int, h: int, margin: float, border: float):
    """RGB canvas with background, inset border ring and background inside; and the alpha."""
    alpha = outline_mask(cls.shape, w, h)
    inner1 = erode(alpha, margin)
    inner2 = erode(alpha, margin + border)
    ring = (inner1.astype(np.float32) - inner2.astype(np.float32)).clip(0, 255)[..., None] / 255
    bg = np.array(cls.background, np.float32)
    bd = np.array(cls.border, np.float32)
    rgb = (bg * (1 - ring) + bd * ring).astype(np.uint8)
    return rgb, alpha


def render_face(cls: SignClass, height_px: int, rng: np.random.Generator | None = None):
    """The face of ``cls`` drawn ``height_px`` tall: (h, w, 4) uint8 RGBA, alpha = outline.

    ``rng`` (optional) picks a variant legend and adds wear; None gives the canonical face.
    """
    w, h = face_size(cls, height_px)
    s = min(w, h)
    legend = _pick_legend(cls, rng)
    fg = cls.legend_colour
    if cls.code == "R1-1":  # stop: white border at the very edge
        margin, border = 0.0, 0.035 * s
    elif cls.code == "R1-2":  # yield: wide red band
        margin, border = 0.0, 0.14 * h
    elif cls.shape == "crossbuck":
        margin, border = 0.0, 0.02 * s
    elif cls.family == "object_marker":
        margin, border = 0.0, 0.0
    else:
        margin, border = 0.02 * s, 0.03 * s
    rgb, alpha = _base(cls, w, h, margin, border)
    inset = margin + border + 0.04 * s
    box = _content_box(cls.shape, w, h, inset)
    lay = cls.layout
    if lay == "custom":
        _draw_custom(rgb, cls, legend, w, h, inset)
    elif lay == "text":
        if cls.shape == "diamond":  # words use the diamond's wide middle, not just the square
            box = (0.17 * w, 0.28 * h, 0.83 * w, 0.72 * h)
        text_lines(rgb, legend, box, fg)
    elif lay == "symbol":
        draw_symbol(rgb, cls.symbol, box, fg, cls.background)
    elif lay == "text_symbol":
        text_lines(rgb, legend, sub(box, 0, 0, 1, 0.4), fg)
        draw_symbol(rgb, cls.symbol, sub(box, 0, 0.42, 1, 1), fg, cls.background)
    elif lay == "symbol_text":
        draw_symbol(rgb, cls.symbol, sub(box, 0, 0, 1, 0.66), fg, cls.background)
        text_lines(rgb, legend, sub(box, 0, 0.7, 1, 1), fg)
    elif lay == "text_right_arrow":
        text_lines(rgb, legend, sub(box, 0, 0, 0.74, 1), fg)
        sym = cls.symbol if cls.symbol != "arrow_right" else "arrow_right"
        ab = sub(box, 0.76, 0, 1, 1)
        if sym == "arrow_right":
            Pen(rgb, ab, square=True).poly(arrow_poly(0), fg)
        else:
            draw_symbol(rgb, sym, ab, fg, cls.background)
    else:
        raise unknown_name("face layout", lay, LAYOUTS)
    if rng is not None:
        rgb = _wear(rgb, alpha, rng)
    return np.dstack([rgb, alpha])


LAYOUTS = ("custom", "text", "symbol", "text_symbol", "symbol_text", "text_right_arrow")


def _draw_custom(rgb, cls: SignClass, legend: str, w: int, h: int, inset: float) -> None:
    s = min(w, h)
    fg = cls.legend_colour
    full = (0, 0, w, h)
    if cls.symbol == "shield_us":  # M1-4: white US shield on a black square, black number
        sh = _us_shield(w * 0.08, h * 0.06, w * 0.92, h * 0.94)
        fill(rgb, sh, WHITE)
        fit_text(rgb, legend, (0.2 * w, 0.3 * h, 0.8 * w, 0.78 * h), BLACK, 0.85)
    elif cls.symbol == "interstate":  # M1-1 / M1-2: red crown band, blue (green) field
        mask = outline_mask(cls.shape, w, h)
        inner = erode(mask, 0.045 * s)
        band = np.zeros_like(mask)
        band[: int(round(0.3 * h))] = 255
        top = (inner.astype(np.float32) * (band > 0))[..., None] / 255
        crown = np.array(RED if cls.code == "M1-1" else GREEN, np.float32)
        rgb[:] = (rgb * (1 - top) + crown * top).astype(np.uint8)
        word = "INTERSTATE" if cls.code == "M1-1" else "BUSINESS"
        fit_text(rgb, word, (0.2 * w, 0.1 * h, 0.8 * w, 0.27 * h), WHITE, 0.9)
        fit_text(rgb, legend, (0.18 * w, 0.34 * h, 0.82 * w, 0.74 * h), fg, 0.9)
    elif cls.symbol == "one_way":  # R6-1: white arrow on black, black words in the shaft
        pen = Pen(rgb, (inset * 0.6, inset * 0.6, w - inset * 0.6, h - inset * 0.6), False)
        pen.poly(arrow_poly(0, shaft=0.26, head_w=0.44, head_l=0.16, x0=0.02, x1=0.98), WHITE)
        fit_text(rgb, legend, (0.08 * w, 0.3 * h, 0.8 * w, 0.7 * h), BLACK, 0.9)
    elif cls.symbol == "do_not_enter":  # R5-1
        pen = Pen(rgb, (inset * 0.5, inset * 0.5, w - inset * 0.5, h - inset * 0.5))
        pen.circle((0.5, 0.5), 0.47, RED)
        pen.poly([(0.12, 0.43), (0.88, 0.43), (0.88, 0.57), (0.12, 0.57)], WHITE)
        fit_text(rgb, "DO NOT", sub(full, 0.25, 0.22, 0.75, 0.4), WHITE)
        fit_text(rgb, "ENTER", sub(full, 0.25, 0.6, 0.75, 0.78), WHITE)
    elif cls.symbol == "rr_cross":  # W10-1
        pen = Pen(rgb, (0, 0, w, h))
        pen.line([(0.2, 0.2), (0.8, 0.8)], 0.07, fg)
        pen.line([(0.8, 0.2), (0.2, 0.8)], 0.07, fg)
        fit_text(rgb, "R", sub(full, 0.12, 0.38, 0.36, 0.62), fg)
        fit_text(rgb, "R", sub(full, 0.64, 0.38, 0.88, 0.62), fg)
    elif cls.shape == "triangle":  # yield
        fit_text(rgb, legend, (0.3 * w, 0.2 * h, 0.7 * w, 0.36 * h), fg, 0.95)
    elif cls.shape == "pennant":
        text_lines(rgb, legend, (0.06 * w, 0.22 * h, 0.55 * w, 0.78 * h), fg)
    elif cls.shape == "crossbuck":
        words = legend.split("\n")
        for word, ang in zip(words, (-45, 45), strict=False):
            _rotated_text(rgb, word, ang, fg, s)
    else:
        text_lines(rgb, legend, _content_box(cls.shape, w, h, inset), fg)


def _us_shield(x0, y0, x1, y1) -> np.ndarray:
    w, h = x1 - x0, y1 - y0
    pts = [(0.0, 0.06), (0.12, 0.0), (0.3, 0.04), (0.5, 0.0), (0.7, 0.04), (0.88, 0.0),
           (1.0, 0.06), (0.98, 0.45)]  # fmt: skip
    for k in range(1, 9):  # lower curve to the point
        t = k / 8
        pts.append((0.98 - 0.48 * t**1.5, 0.45 + 0.55 * math.sin(t * math.pi / 2)))
    left = [(1 - x, y) for x, y in reversed(pts[7:-1])]
    pts = pts + left
    return np.array([(x0 + x * w, y0 + y * h) for x, y in pts])


def _rotated_text(rgb, text, angle, colour, s):
    h, w = rgb.shape[:2]
    strip = np.zeros((h, w), np.uint8)
    bw = 0.78 * s
    bh = 0.09 * s
    box = (w / 2 - bw / 2, h / 2 - bh / 2, w / 2 + bw / 2, h / 2 + bh / 2)
    # Leave a gap at the crossing so the words do not collide.
    half = 0.5 * (bw - 0.16 * s)
    n = len(text)
    k = (n + 1) // 2
    fit_text(strip, text[:k], (box[0], box[1], box[0] + half, box[3]), 255, 0.95)
    fit_text(strip, text[k:], (box[2] - half, box[1], box[2], box[3]), 255, 0.95)
    m = cv2.getRotationMatrix2D((w / 2 - 0.5, h / 2 - 0.5), angle, 1.0)
    strip = cv2.warpAffine(strip, m, (w, h), flags=cv2.INTER_LINEAR)
    a = strip.astype(np.float32)[..., None] / 255
    rgb[:] = (rgb * (1 - a) + np.array(colour, np.float32) * a).astype(np.uint8)


def _wear(rgb: np.ndarray, alpha: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Small per-instance variation: colour shift, fading to grey, a few dirt spots."""
    out = rgb.astype(np.float32)
    out *= 1 + rng.normal(0, 0.035, 3).astype(np.float32)
    fade = float(rng.uniform(0, 0.25)) ** 1.5
    out = out * (1 - fade) + 200 * fade
    h, w = alpha.shape
    n = int(rng.integers(0, 4))
    if n:
        dirt = np.zeros((h, w), np.uint8)
        for _ in range(n):
            c = (int(rng.integers(0, w)), int(rng.integers(0, h)))
            ax = (
                max(1, int(rng.uniform(0.03, 0.15) * w)),
                max(1, int(rng.uniform(0.03, 0.15) * h)),
            )
            cv2.ellipse(dirt, c, ax, float(rng.uniform(0, 180)), 0, 360, 255, -1, cv2.LINE_AA)
        dirt = cv2.GaussianBlur(dirt, (0, 0), max(0.5, 0.02 * min(w, h)))
        k = (dirt.astype(np.float32) / 255 * float(rng.uniform(0.1, 0.3)))[..., None]
        out = out * (1 - k) + np.array((90, 80, 60), np.float32) * k
    return out.clip(0, 255).astype(np.uint8)


def render_back(cls: SignClass, height_px: int) -> np.ndarray:
    """The aluminium back of ``cls`` (seen from behind): same outline, mirrored; RGBA uint8."""
    w, h = face_size(cls, height_px)
    alpha = outline_mask(cls.shape, w, h)[:, ::-1].copy()
    x = np.linspace(-1, 1, w, dtype=np.float32)[None, :, None]
    rgb = np.array(ALUMINIUM, np.float32) * (1 - 0.06 * x**2)
    rgb = np.broadcast_to(rgb, (h, w, 3)).copy()
    # Brushed-metal streaks (deterministic) and two bolt heads on the vertical centre line.
    streak = (np.sin(np.arange(h, dtype=np.float32) * 1.7) * 3)[:, None, None]
    rgb += streak
    r = max(1, int(round(0.03 * min(w, h))))
    for fy in (0.18, 0.82):
        cv2.circle(rgb, (w // 2, int(fy * h)), r, (80, 82, 85), -1, cv2.LINE_AA)
    return np.dstack([rgb.clip(0, 255).astype(np.uint8), alpha])
