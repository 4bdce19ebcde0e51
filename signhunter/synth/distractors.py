"""Look-alikes that are not annotated: billboards, business signs, licence plates and the like.

Each kind is drawn with sign-like colours, borders and text at its real physical size, so a
detector that keys on "coloured board with letters" gets fooled. The renderer places them in
the world like signs but writes no annotation for them.

``render_distractor(kind, height_px, rng)`` returns ``(rgba, width_m, height_m)``: an (h, w, 4)
uint8 image (alpha = outline) whose aspect is width_m / height_m. The generator chooses the size
within the kind's real range, the colours and the text; the same seed gives the same image.
"""

from __future__ import annotations

import numpy as np

from signhunter.errors import unknown_name
from signhunter.synth.catalogue import BLACK, BLUE, GREEN, ORANGE, RED, WHITE, YELLOW
from signhunter.synth.drawing import fill, fit_text, rounded_rect, text_lines

DISTRACTORS: tuple[str, ...] = (
    "billboard",
    "business_sign",
    "licence_plate",
    "yard_sale",
    "real_estate",
    "posted_land",
    "house_number",
    "private_warning",
    "gas_price",
)

# (width range m, height range m) of each kind; billboards: US poster (12 x 25 ft) to bulletin
# (14 x 48 ft) faces; licence plates: the North American 12 x 6 in plate; posted-land notices:
# the 11 x 11 in Vermont "POSTED" card; private (non-MUTCD) "children at play" diamonds and yard
# signs are 18-24 in.
SIZES: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "billboard": ((6.0, 14.6), (3.0, 4.3)),
    "business_sign": ((1.2, 3.0), (0.6, 1.5)),
    "licence_plate": ((0.305, 0.305), (0.152, 0.152)),
    "yard_sale": ((0.45, 0.61), (0.3, 0.46)),
    "real_estate": ((0.61, 0.76), (0.45, 0.61)),
    "posted_land": ((0.28, 0.28), (0.28, 0.28)),
    "house_number": ((0.25, 0.45), (0.1, 0.15)),
    "private_warning": ((0.45, 0.61), (0.45, 0.61)),
    "gas_price": ((1.2, 1.8), (1.8, 3.0)),
}

_BUSINESS = ("MOTEL", "PIZZA", "DINER", "BANK", "HARDWARE", "GENERAL STORE", "MAPLE SYRUP",
             "ANTIQUES", "AUTO REPAIR", "CAFE", "INN", "FARM STAND")  # fmt: skip
_BILLBOARD = ("EAT AT JOE'S", "SKI STOWE", "CALL 802-555-0199", "VOTE YES", "NEW HOMES",
              "EXIT 10 NOW", "STOP IN TODAY", "SPEED DATING", "LIMITED TIME")  # fmt: skip
_PALETTE = (RED, GREEN, BLUE, YELLOW, ORANGE, WHITE, BLACK, (120, 40, 120), (30, 120, 160))


def _pick(rng, seq):
    return seq[int(rng.integers(0, len(seq)))]


def _contrast(c):
    return BLACK if sum(c) > 420 else WHITE


def render_distractor(kind: str, height_px: int, rng: np.random.Generator):
    """Draw one distractor of ``kind``: ``(rgba, width_m, height_m)``. Unknown kinds raise
    ConfigError ('expected one of ...')."""
    if kind not in SIZES:
        raise unknown_name("distractor", kind, DISTRACTORS)
    (w0, w1), (h0, h1) = SIZES[kind]
    width_m = float(rng.uniform(w0, w1)) if w1 > w0 else w0
    height_m = float(rng.uniform(h0, h1)) if h1 > h0 else h0
    h = max(4, int(height_px))
    w = max(4, int(round(h * width_m / height_m)))
    rgb = np.zeros((h, w, 3), np.uint8)
    alpha = np.zeros((h, w), np.uint8)
    s = min(w, h)
    full = np.array([(0, 0), (w, 0), (w, h), (0, h)], float)
    if kind == "private_warning":  # a yellow diamond that is not a MUTCD sign
        poly = np.array([(w / 2, 0), (w, h / 2), (w / 2, h), (0, h / 2)], float)
        fill(alpha, poly, 255)
        bg = _pick(rng, (YELLOW, FYG_LIKE, ORANGE))
        rgb[:] = bg
        fill(rgb, poly * 0.94 + (0.03 * w, 0.03 * h), BLACK)
        fill(rgb, poly * 0.9 + (0.05 * w, 0.05 * h), bg)
        text = _pick(
            rng, ("SLOW\nCHILDREN\nAT PLAY", "CAUTION\nKIDS", "DRIVE\nLIKE YOUR\nKIDS\nLIVE HERE")
        )
        text_lines(rgb, text, (0.27 * w, 0.27 * h, 0.73 * w, 0.73 * h), BLACK)
    else:
        r = 0.05 * s if kind in ("licence_plate", "posted_land", "house_number") else 0.0
        poly = rounded_rect(0, 0, w, h, r) if r > 0 else full
        fill(alpha, poly, 255)
        if kind == "licence_plate":  # Vermont: green legend on white, green border
            rgb[:] = WHITE
            _frame(rgb, GREEN, 0.04 * s)
            fit_text(rgb, "VERMONT", (0.2 * w, 0.05 * h, 0.8 * w, 0.25 * h), GREEN)
            plate = "".join(_pick(rng, "ABCDEFGHJKLMNPRSTUVWXYZ0123456789") for _ in range(6))
            fit_text(rgb, plate[:3] + " " + plate[3:], (0.06 * w, 0.3 * h, 0.94 * w, 0.82 * h),
                      GREEN, 0.95)  # fmt: skip
            fit_text(rgb, "GREEN MOUNTAIN STATE", (0.15 * w, 0.84 * h, 0.85 * w, 0.97 * h), GREEN)
        elif kind == "billboard":
            bg = _pick(rng, _PALETTE)
            rgb[:] = bg
            band = _pick(rng, _PALETTE)
            rgb[int(0.7 * h) :] = band
            fit_text(rgb, _pick(rng, _BILLBOARD), (0.05 * w, 0.1 * h, 0.95 * w, 0.6 * h),
                      _contrast(bg))  # fmt: skip
            fit_text(rgb, _pick(rng, ("EXIT 1 MILE", "NEXT RIGHT", "OPEN 24 HRS", "802-555-0142")),
                      (0.2 * w, 0.72 * h, 0.8 * w, 0.96 * h), _contrast(band))  # fmt: skip
        elif kind == "business_sign":
            bg = _pick(rng, _PALETTE)
            rgb[:] = bg
            fg = _contrast(bg)
            _frame(rgb, fg, 0.04 * s)
            text_lines(rgb, _pick(rng, _BUSINESS) + _pick(rng, ("", "\nOPEN", "\nNEXT LEFT")),
                        (0.08 * w, 0.1 * h, 0.92 * w, 0.9 * h), fg)  # fmt: skip
        elif kind == "yard_sale":
            bg = _pick(rng, (YELLOW, ORANGE, (250, 90, 160), WHITE, FYG_LIKE))
            rgb[:] = bg
            text_lines(rgb, _pick(rng, ("YARD\nSALE", "GARAGE\nSALE", "TAG SALE\nSAT")),
                        (0.06 * w, 0.05 * h, 0.94 * w, 0.7 * h), BLACK)  # fmt: skip
            fill(rgb, np.array([(0.2, 0.78), (0.6, 0.78), (0.6, 0.72), (0.8, 0.84), (0.6, 0.96),
                                 (0.6, 0.9), (0.2, 0.9)]) * (w, h), BLACK)  # fmt: skip
        elif kind == "real_estate":
            bg = _pick(rng, (RED, BLUE, WHITE, GREEN))
            rgb[:] = WHITE
            rgb[: int(0.35 * h)] = bg
            fit_text(rgb, "FOR SALE", (0.08 * w, 0.05 * h, 0.92 * w, 0.3 * h), _contrast(bg))
            text_lines(rgb, "REALTY\n802-555-0117", (0.1 * w, 0.42 * h, 0.9 * w, 0.92 * h), BLACK)
        elif kind == "posted_land":  # orange/yellow POSTED cards on trees and fences
            bg = _pick(rng, (YELLOW, ORANGE, WHITE))
            rgb[:] = bg
            text_lines(rgb, "POSTED\nPRIVATE PROPERTY\nNO HUNTING\nOR TRESPASSING",
                        (0.06 * w, 0.06 * h, 0.94 * w, 0.94 * h), BLACK)  # fmt: skip
        elif kind == "house_number":
            bg = _pick(rng, (GREEN, BLUE, BLACK, WHITE))
            rgb[:] = bg
            fit_text(rgb, str(int(rng.integers(1, 2000))), (0.08 * w, 0.1 * h, 0.92 * w, 0.9 * h),
                      _contrast(bg))  # fmt: skip
        elif kind == "gas_price":
            rgb[:] = WHITE
            top = _pick(rng, (RED, BLUE, GREEN))
            rgb[: int(0.3 * h)] = top
            fit_text(rgb, _pick(rng, ("GAS", "FUEL", "DIESEL")),
                      (0.1 * w, 0.05 * h, 0.9 * w, 0.25 * h), WHITE)  # fmt: skip
            prices = "\n".join(f"{3 + rng.uniform(0, 1.5):.2f}" for _ in range(3))
            rgb[int(0.32 * h) :, int(0.06 * w) : int(0.94 * w)] = BLACK
            text_lines(rgb, prices, (0.1 * w, 0.34 * h, 0.9 * w, 0.97 * h), (250, 60, 40))
    # Sun and weather: a small colour shift per instance.
    out = rgb.astype(np.float32) * (1 + rng.normal(0, 0.04, 3).astype(np.float32))
    rgb = out.clip(0, 255).astype(np.uint8)
    return np.dstack([rgb, alpha]), width_m, height_m


FYG_LIKE = (190, 225, 40)


def _frame(rgb: np.ndarray, colour, t: float) -> None:
    h, w = rgb.shape[:2]
    k = max(1, int(round(t)))
    rgb[:k], rgb[-k:], rgb[:, :k], rgb[:, -k:] = colour, colour, colour, colour
