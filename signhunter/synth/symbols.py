"""The pictograms of sign faces, one drawing function a symbol in a registry.

:func:`draw_symbol` draws symbol ``name`` into a box of a face; ``SYMBOLS`` lists the names in
the order they are registered, and an unknown name is answered with "expected one of ...".
Each function gets two pens over the box (``sq``: the unit square kept square and centred;
``st``: stretched to the box), the image and box themselves and the legend colour.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from signhunter.errors import unknown_name
from signhunter.synth.catalogue import BLACK, RED, YELLOW
from signhunter.synth.drawing import (
    Pen,
    arrow_poly,
    bezier,
    double_arrow_poly,
    fit_text,
    outline,
    rotate,
    rounded_rect,
    sub,
)

_DRAW: dict[str, Callable] = {}


def _symbol(*names: str):
    """Register the decorated function as the drawing of the symbols ``names``."""

    def register(fn: Callable) -> Callable:
        for name in names:
            _DRAW[name] = fn
        return fn

    return register


def draw_symbol(img, name: str, box, col, bg=None) -> None:
    """Draw pictogram ``name`` in colour ``col`` within ``box`` (x0, y0, x1, y1) of ``img``."""
    try:
        draw = _DRAW[name]
    except KeyError:
        raise unknown_name("sign symbol", name, SYMBOLS) from None
    draw(Pen(img, box, square=True), Pen(img, box, square=False), img, box, col, name)


def _prohibition(pen: Pen):
    pen.circle((0.5, 0.5), 0.44, RED, width=0.09)
    a = math.radians(45)
    r = 0.42
    pen.line([(0.5 - r * math.cos(a), 0.5 - r * math.sin(a)),
              (0.5 + r * math.cos(a), 0.5 + r * math.sin(a))], 0.09, RED)  # fmt: skip


def _figure(pen: Pen, dx, dy, s, col):
    def t(p):
        return [(dx + x * s, dy + y * s) for x, y in p]

    pen.circle(t([(0.52, 0.12)])[0], 0.085 * s, col)
    pen.line(t([(0.5, 0.25), (0.46, 0.58)]), 0.12 * s, col)
    pen.line(t([(0.46, 0.58), (0.34, 0.75), (0.28, 0.93)]), 0.09 * s, col)
    pen.line(t([(0.46, 0.58), (0.6, 0.74), (0.7, 0.92)]), 0.09 * s, col)
    pen.line(t([(0.5, 0.3), (0.36, 0.42), (0.3, 0.55)]), 0.07 * s, col)
    pen.line(t([(0.5, 0.3), (0.64, 0.4), (0.72, 0.5)]), 0.07 * s, col)


def _polygon(name: str, pts, square: bool) -> None:
    """Register symbol ``name``: one filled polygon ``pts`` of the unit square, drawn with the
    square pen (``square``) or the one stretched to the box."""

    def draw(sq: Pen, st: Pen, img, box, col, _name: str) -> None:
        (sq if square else st).poly(pts, col)

    _DRAW[name] = draw


_polygon("arrow_right", arrow_poly(0), square=False)
_polygon("arrow_up", arrow_poly(90, x0=0.04, x1=0.96), square=True)
_polygon("arrow_up_right", arrow_poly(45), square=True)
_polygon("arrow_down_left", arrow_poly(225, shaft=0.13, head_w=0.36), square=True)
_polygon("arrow_double", double_arrow_poly(), square=False)


@_symbol("arrow_turn_right")
def _arrow_turn_right(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.arrow_path([(0.35, 0.95), (0.35, 0.4), (0.85, 0.4)], 0.16, col, head=2.4)


_polygon(
    "large_arrow", arrow_poly(0, shaft=0.13, head_w=0.4, head_l=0.3, x0=0.06, x1=0.94), square=False
)
_polygon("large_arrow_double", double_arrow_poly(shaft=0.13, head_w=0.4, head_l=0.26), square=False)
_polygon("chevron", [(0.15, 0.08), (0.5, 0.08), (0.85, 0.5), (0.5, 0.92), (0.15, 0.92),
                     (0.5, 0.5)], square=False)  # fmt: skip


@_symbol("curve")
def _curve(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.arrow_path(bezier((0.38, 0.97), (0.38, 0.3), (0.78, 0.22)), 0.13, col)


@_symbol("turn")
def _turn(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.arrow_path([(0.35, 0.97), (0.35, 0.38), (0.82, 0.38)], 0.13, col)


@_symbol("reverse_curve")
def _reverse_curve(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    a = bezier((0.35, 0.97), (0.3, 0.6), (0.5, 0.5))
    b = bezier((0.5, 0.5), (0.7, 0.4), (0.65, 0.05))
    sq.arrow_path(np.vstack([a, b[1:]]), 0.12, col)


@_symbol("pedestrian")
def _pedestrian(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    _figure(sq, 0.05, 0.03, 0.92, col)


@_symbol("children")
def _children(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    _figure(sq, -0.05, 0.12, 0.78, col)
    _figure(sq, 0.3, 0.22, 0.7, col)


@_symbol("merge")
def _merge(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.arrow_path([(0.62, 0.97), (0.62, 0.05)], 0.13, col)
    sq.line(bezier((0.2, 0.97), (0.22, 0.62), (0.58, 0.45)), 0.11, col)


@_symbol("lane_ends")
def _lane_ends(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.line([(0.65, 0.97), (0.65, 0.05)], 0.1, col)
    sq.line(np.vstack([[(0.3, 0.97)], bezier((0.3, 0.6), (0.3, 0.35), (0.6, 0.2))]), 0.1,
            col)  # fmt: skip


@_symbol("keep_right")
def _keep_right(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.ellipse((0.3, 0.28), (0.12, 0.2), 0, col)
    sq.arrow_path([(0.35, 0.97), (0.35, 0.78), (0.68, 0.5), (0.68, 0.08)], 0.11, col)


@_symbol("no_uturn")
def _no_uturn(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    arc = [(0.5 + 0.16 * math.cos(a), 0.42 - 0.16 * math.sin(a))
           for a in np.linspace(0, math.pi, 10)]  # fmt: skip
    sq.arrow_path([(0.66, 0.82)] + arc + [(0.34, 0.66)], 0.1, col, head=2.8)
    _prohibition(sq)


@_symbol("no_left", "no_right")
def _no_turn(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    pts = [(0.58, 0.85), (0.58, 0.45), (0.24, 0.45)]
    if name == "no_right":
        pts = [(1 - x, y) for x, y in pts]
    sq.arrow_path(pts, 0.11, col, head=2.8)
    _prohibition(sq)


@_symbol("no_parking")
def _no_parking(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    fit_text(img, "P", sub(box, 0.2, 0.15, 0.8, 0.85, square=True), col)
    _prohibition(sq)


@_symbol("lane_control")
def _lane_control(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.arrow_path([(0.3, 0.95), (0.3, 0.45), (0.08, 0.45)], 0.09, col)
    sq.arrow_path([(0.7, 0.95), (0.7, 0.08)], 0.09, col)
    sq.line([(0.5, 0.1), (0.5, 0.3)], 0.03, col)
    sq.line([(0.5, 0.5), (0.5, 0.7)], 0.03, col)


@_symbol("two_way_left")
def _two_way_left(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.arrow_path([(0.38, 0.95), (0.38, 0.45), (0.1, 0.45)], 0.1, col)
    sq.arrow_path([(0.62, 0.05), (0.62, 0.55), (0.9, 0.55)], 0.1, col)


@_symbol("stop_ahead")
def _stop_ahead(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.arrow_path([(0.5, 0.97), (0.5, 0.55)], 0.12, col)
    oct_ = outline("octagon", 0.38, 0.38) + (0.31, 0.04)
    sq.poly(oct_, RED)


@_symbol("signal_ahead")
def _signal_ahead(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.poly(rounded_rect(0.34, 0.04, 0.66, 0.96, 0.06), col)
    for y, c in ((0.2, RED), (0.5, YELLOW), (0.8, (30, 170, 80))):
        sq.circle((0.5, y), 0.1, c)


@_symbol("deer")
def _deer(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.ellipse((0.5, 0.52), (0.26, 0.11), -18, col)
    sq.line([(0.7, 0.45), (0.8, 0.25)], 0.08, col)  # neck
    sq.ellipse((0.84, 0.22), (0.08, 0.045), -20, col)  # head
    sq.line([(0.8, 0.18), (0.74, 0.05), (0.7, 0.08)], 0.03, col)  # antler
    sq.line([(0.8, 0.18), (0.88, 0.04)], 0.03, col)
    sq.line([(0.35, 0.58), (0.16, 0.8), (0.05, 0.82)], 0.06, col)  # hind legs
    sq.line([(0.4, 0.6), (0.3, 0.9)], 0.06, col)
    sq.line([(0.66, 0.5), (0.8, 0.72), (0.78, 0.9)], 0.06, col)  # fore legs
    sq.line([(0.6, 0.55), (0.66, 0.85)], 0.06, col)


@_symbol("bicycle")
def _bicycle(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.circle((0.24, 0.66), 0.2, col, width=0.06)
    sq.circle((0.76, 0.66), 0.2, col, width=0.06)
    sq.line([(0.24, 0.66), (0.44, 0.38), (0.66, 0.38), (0.76, 0.66)], 0.06, col)
    sq.line([(0.44, 0.38), (0.5, 0.66), (0.66, 0.38)], 0.06, col)
    sq.line([(0.41, 0.3), (0.5, 0.3)], 0.06, col)
    sq.line([(0.66, 0.38), (0.62, 0.24), (0.7, 0.22)], 0.06, col)


@_symbol("crossroad")
def _crossroad(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.line([(0.5, 0.05), (0.5, 0.95)], 0.14, col)
    sq.line([(0.05, 0.5), (0.95, 0.5)], 0.14, col)


@_symbol("side_road")
def _side_road(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.line([(0.45, 0.05), (0.45, 0.95)], 0.14, col)
    sq.line([(0.45, 0.5), (0.92, 0.5)], 0.12, col)


@_symbol("two_way")
def _two_way(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.arrow_path([(0.32, 0.08), (0.32, 0.95)], 0.11, col)
    sq.arrow_path([(0.68, 0.92), (0.68, 0.05)], 0.11, col)


@_symbol("double_arrow")
def _double_arrow(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.arrow_path([(0.5, 0.2), (0.5, 0.45), (0.12, 0.9)], 0.1, col)
    sq.arrow_path([(0.5, 0.45), (0.88, 0.9)], 0.1, col)


@_symbol("hill")
def _hill(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    sq.poly([(0.05, 0.92), (0.95, 0.92), (0.95, 0.62)], col)
    sq.poly(rotate([(0.3, 0.35), (0.62, 0.35), (0.62, 0.55), (0.3, 0.55)], 18), col)
    sq.circle((0.36, 0.66), 0.05, col)
    sq.circle((0.6, 0.58), 0.05, col)


@_symbol("dots9")
def _dots9(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    for i in range(3):
        for j in range(3):
            sq.circle((0.22 + 0.28 * i, 0.22 + 0.28 * j), 0.1, col)


@_symbol("stripes")
def _stripes(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    x0, y0, x1, y1 = box
    tmp = np.zeros_like(img[..., 0])
    pen = Pen(tmp, box, square=False)
    k = (x1 - x0) / max(y1 - y0, 1e-6)
    for i in range(-3, 8):
        y = i * 0.18
        pen.poly([(0, y), (1, y + k * 0.9), (1, y + k * 0.9 + 0.09), (0, y + 0.09)], 255)
    m = np.zeros_like(tmp)
    m[int(y0) : int(math.ceil(y1)), int(x0) : int(math.ceil(x1))] = 1
    sel = (tmp.astype(np.float32) / 255.0 * m)[..., None]
    img[:] = (img * (1 - sel) + np.array(BLACK, np.float32) * sel).astype(np.uint8)


@_symbol("arrows2", "arrows3")
def _arrows(sq: Pen, st: Pen, img, box, col, name: str) -> None:
    n = int(name[-1])
    x0, y0, x1, y1 = box
    for i, ang in enumerate((90, 0, 180)[:n]):
        b = (x0, y0 + (y1 - y0) * i / n, x1, y0 + (y1 - y0) * (i + 1) / n)
        Pen(img, sub(b, 0.1, 0.1, 0.9, 0.9), square=True).poly(arrow_poly(ang), col)


SYMBOLS: tuple[str, ...] = tuple(_DRAW)  # in registration order
