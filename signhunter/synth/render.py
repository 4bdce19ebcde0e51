"""Drawing a frame: sky, ground and road as projected polygons, objects as flat or textured
quads painted far to near, then lighting, blur and sensor noise.

Speed matters (2 frames/s at 1920x1080 on one core, with JPEG and XML): the sky, the ground
and the noise are drawn once per survey; sign faces are drawn once per sign and size bucket
(powers of two of their height in pixels) and warped only into the small box around each quad.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from signhunter.synth.camera import Camera, clip_near
from signhunter.synth.roads import Road
from signhunter.synth.scene import NEAR, FrameScene, SignArrays
from signhunter.synth.world import Scenery, stable_hash

EXPOSURE_S = 1 / 250  # shutter time of a survey camera in daylight: sets the motion blur


@dataclass(frozen=True)
class Weather:
    name: str
    gain: float
    contrast: float
    cast: tuple[float, float, float]
    visibility_m: float
    shade_probability: float  # share of signs standing in shade
    sky_mix: float  # how far the sky goes grey


WEATHERS = (
    Weather("sunny", 1.05, 1.08, (1.03, 1.0, 0.95), 2500.0, 0.3, 0.0),
    Weather("overcast", 0.92, 0.85, (0.97, 0.99, 1.03), 900.0, 0.05, 0.75),
    Weather("hazy", 1.0, 0.8, (1.02, 1.0, 0.98), 350.0, 0.1, 0.5),
    Weather("dusk", 0.75, 0.95, (1.1, 0.95, 0.82), 1200.0, 0.15, 0.3),
)


def pick_weather(rng: np.random.Generator) -> Weather:
    return WEATHERS[int(rng.choice(len(WEATHERS), p=[0.45, 0.3, 0.15, 0.1]))]


class Renderer:
    """Draws the frames of one survey of one road (caches live as long as the survey)."""

    def __init__(
        self,
        road: Road,
        signs: SignArrays,
        scenery: Scenery,
        plates,
        width: int,
        height: int,
        hfov_deg: float,
        weather: Weather,
        seed: int,
    ):
        self.road, self.signs, self.scenery = road, signs, scenery
        self.panels = tuple(scenery.panels) + tuple(plates)
        self.W, self.H = width, height
        self.weather = weather
        self.seed = seed
        self.f = (width / 2) / np.tan(np.radians(hfov_deg) / 2)
        rng = np.random.default_rng(seed)
        env = road.environment
        self.haze_colour = np.array(
            _mix(env.sky_horizon, (205, 205, 208), weather.sky_mix), dtype=np.float32
        )
        self.margin = int(0.06 * height) + 4
        self.canvas = self._background(rng)
        self.pano = self._panorama(rng)
        amp = 3.0
        noise = rng.normal(0.0, amp, size=(height + 16, width + 16, 3)).astype(np.float32)
        self.noise_pos = np.clip(noise, 0, 255).astype(np.uint8)
        self.noise_neg = np.clip(-noise, 0, 255).astype(np.uint8)
        self.faces: dict = {}
        self.lut_base = self._lut(1.0)

    # ------------------------------------------------------------------ once per survey
    def _background(self, rng) -> np.ndarray:
        env, W, H, m = self.road.environment, self.W, self.H, self.margin
        rows = H + 2 * m
        horizon = m + H // 2
        img = np.empty((rows, W, 3), np.uint8)
        top = np.array(_mix(env.sky_top, (170, 172, 178), self.weather.sky_mix), np.float32)
        hor = self.haze_colour
        t = np.clip(np.arange(horizon) / max(horizon - 1, 1), 0, 1)[:, None] ** 0.7
        img[:horizon] = (top[None, :] * (1 - t) + hor[None, :] * t).astype(np.uint8)[:, None, :]
        g = np.array(env.ground, np.float32)
        n = rows - horizon
        t = (np.arange(n) / max(n - 1, 1))[:, None] ** 0.5
        far = g * 0.6 + hor * 0.4
        img[horizon:] = (far[None, :] * (1 - t) + g[None, :] * t).astype(np.uint8)[:, None, :]
        tex = rng.normal(0.0, 9.0, size=(n // 2 + 1, W // 2 + 1, 1)).astype(np.float32)
        tex = cv2.resize(cv2.GaussianBlur(tex, (0, 0), 1.2), (W, n))[..., None]
        img[horizon:] = np.clip(img[horizon:].astype(np.float32) + tex, 0, 255).astype(np.uint8)
        return img

    def _panorama(self, rng) -> np.ndarray:
        """A 360-degree band of distant hills / tree lines / roofs above the horizon."""
        env, W, H = self.road.environment, self.W, self.H
        P = int(round(2 * np.pi * self.f))  # pixels per full turn at this focal length
        band = max(8, int(0.14 * H))
        x = np.arange(P) / P * 2 * np.pi
        prof = np.zeros(P)
        for k in (2, 3, 5, 9, 17):
            prof += rng.uniform(0.2, 1.0) / k * np.sin(k * x + rng.uniform(0, 2 * np.pi))
        prof = (prof - prof.min()) / max(np.ptp(prof), 1e-9)
        heights = (0.25 + 0.55 * prof) * band
        if env.name == "town":
            blocks = np.repeat(rng.uniform(0.3, 0.9, size=P // 40 + 1), 40)[:P]
            heights = np.maximum(heights * 0.5, blocks * band * 0.8)
        heights += rng.normal(0, 0.02 * band, size=P)  # tree-top roughness
        rows = np.arange(band)[:, None]
        mask = rows >= (band - heights[None, :])
        sky = self.canvas[self.margin + H // 2 - band : self.margin + H // 2, :1].astype(np.float32)
        hill = np.array(_mix(env.ground, self.haze_colour, 0.55), np.float32)
        strip = np.where(mask[..., None], hill[None, None, :], sky[:, :1, :])
        strip = np.concatenate([strip, strip[:, :W]], axis=1)  # so any W columns can be cut
        return strip.astype(np.uint8)

    def _lut(self, exposure: float) -> np.ndarray:
        w = self.weather
        x = np.arange(256, dtype=np.float32)
        lut = np.empty((1, 256, 3), np.uint8)
        for c in range(3):
            v = ((x - 128.0) * w.contrast + 128.0) * w.gain * w.cast[c] * exposure
            lut[0, :, c] = np.clip(v, 0, 255).astype(np.uint8)
        return lut

    def _face(self, i: int, bucket: int, back: bool) -> np.ndarray:
        key = (i, bucket, back)
        tex = self.faces.get(key)
        if tex is None:
            from signhunter.synth.catalogue import get_class
            from signhunter.synth.faces import render_back, render_face

            cls = get_class(self.signs.code[i])
            if back:
                tex = render_back(cls, bucket)
            else:
                rng = np.random.default_rng(
                    [self.seed, stable_hash(self.signs.post_id[i], self.signs.slot[i], cls.code)]
                )
                tex = render_face(cls, bucket, rng)
            self.faces[key] = tex
        return tex

    # ------------------------------------------------------------------ per frame
    def render(
        self, scene: FrameScene, s_cam: float, speed: float, rng: np.random.Generator
    ) -> np.ndarray:
        cam = scene.camera
        W, H, m = self.W, self.H, self.margin
        shift = int(round(cam.f * np.tan(np.radians(cam.pitch_deg))))
        shift = int(np.clip(shift, -m + 1, m - 1))
        frame = self.canvas[m - shift : m - shift + H].copy()
        band = self.pano.shape[0]
        hz = H // 2 + shift
        P = self.pano.shape[1] - W
        c0 = int(round(np.radians(cam.heading_deg) * cam.f - W / 2)) % P
        if hz - band >= 0:
            frame[hz - band : hz] = self.pano[:, c0 : c0 + W]
        self._road(frame, cam, s_cam)
        self._prims(frame, scene, speed)
        if rng.random() < 0.06:  # camera shake / slow shutter: the whole frame smeared
            k = max(2, int(round(rng.uniform(3, 8) * W / 1920)))
            frame = cv2.blur(frame, (k, 1))
        exposure = float(rng.normal(1.0, 0.03))
        frame = cv2.LUT(frame, self._lut(exposure))
        oy, ox = int(rng.integers(0, 16)), int(rng.integers(0, 16))
        frame = cv2.add(frame, self.noise_pos[oy : oy + H, ox : ox + W])
        frame = cv2.subtract(frame, self.noise_neg[oy : oy + H, ox : ox + W])
        return frame

    def render_into(
        self, scene: FrameScene, photo: np.ndarray, speed: float, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """The scene's objects (signs, posts, plates: the scene of a backdrop world has no
        other) drawn into a photograph with its look (:mod:`.backgrounds`); also the drawn
        layer's alpha (H, W), which says what of the photograph it covers."""
        from signhunter.synth.backgrounds import composite, matte

        layers = []
        for base in (0, 255):  # the two-backdrop matte: exact colour and alpha of the drawing
            frame = np.full((self.H, self.W, 3), base, np.uint8)
            self._prims(frame, scene, speed)
            layers.append(frame)
        colour, alpha = matte(*layers)
        return composite(photo, colour, alpha, rng), alpha

    def _prims(self, frame: np.ndarray, scene: FrameScene, speed: float) -> None:
        for p in scene.prims:
            if p.texture is None:
                col = self._haze(
                    np.asarray(p.colour, np.float32), p.depth if p.layer else p.depth - 1000
                )
                pts = np.round(p.uv * 16).astype(np.int32)
                if np.abs(pts).max() > 2**27:
                    pts = np.clip(pts, -(2**27), 2**27)
                cv2.fillPoly(frame, [pts], tuple(int(v) for v in col), cv2.LINE_AA, shift=4)
            else:
                self._textured(frame, p, speed)

    def _haze(self, colour: np.ndarray, depth: float) -> np.ndarray:
        t = 1.0 - np.exp(-max(depth, 0.0) / self.weather.visibility_m)
        return colour * (1 - t) + self.haze_colour * t

    def _textured(self, frame: np.ndarray, p, speed: float) -> None:
        kind, idx = p.texture
        uv = p.uv
        x0, y0 = np.floor(uv.min(axis=0)).astype(int)
        x1, y1 = np.ceil(uv.max(axis=0)).astype(int)
        H, W = frame.shape[:2]
        if x1 <= 0 or y1 <= 0 or x0 >= W or y0 >= H:
            return
        hpx = float(max(np.linalg.norm(uv[3] - uv[0]), np.linalg.norm(uv[2] - uv[1])))
        if hpx < 1.5:
            return
        shade = 1.0
        if kind == "panel":
            tex = self.panels[idx].texture
        else:
            bucket = int(2 ** np.ceil(np.log2(max(hpx, 12.0))))
            bucket = min(bucket, 512)
            tex = self._face(idx, bucket, kind == "back")
            h = stable_hash(self.seed, "shade", idx) % 1000 / 1000.0
            shade = (
                0.55 + 0.2 * h / max(self.weather.shade_probability, 1e-9)
                if h < self.weather.shade_probability
                else 0.95 + 0.12 * h
            )
        cx0, cy0 = max(x0, 0), max(y0, 0)
        cx1, cy1 = min(x1, W), min(y1, H)
        th, tw = tex.shape[:2]
        src = np.float32([[0, 0], [tw, 0], [tw, th], [0, th]])
        dst = (uv - np.array([cx0, cy0])).astype(np.float32)
        M = cv2.getPerspectiveTransform(src, dst)
        warped = cv2.warpPerspective(
            tex,
            M,
            (cx1 - cx0, cy1 - cy0),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=(0, 0, 0, 0),
        )
        # motion blur of near objects: image speed (u - cx) v / z over the exposure
        u = float(uv[:, 0].mean()) - W / 2
        blur = abs(u) * speed / max(p.depth, 0.5) * EXPOSURE_S
        if blur >= 1.5:
            k = int(min(round(blur), 15))
            warped = cv2.blur(warped, (k, 1))
        a = warped[..., 3:4].astype(np.float32) * (1.0 / 255.0)
        rgb = warped[..., :3].astype(np.float32) * shade
        t = 1.0 - np.exp(-max(p.depth, 0.0) / self.weather.visibility_m)
        if t > 0.01:
            rgb = rgb * (1 - t) + self.haze_colour * t
        roi = frame[cy0:cy1, cx0:cx1]
        roi[:] = np.clip(roi * (1 - a) + rgb * a, 0, 255).astype(np.uint8)

    def _road(self, frame: np.ndarray, cam: Camera, s_cam: float) -> None:
        road, env = self.road, self.road.environment
        R = cam.rotation()
        pos = np.asarray(cam.position)
        s = np.concatenate(
            [
                np.arange(s_cam - 12, s_cam + 30, 1.0),
                np.arange(s_cam + 30, s_cam + 90, 2.5),
                np.arange(s_cam + 90, s_cam + 200, 6.0),
            ]
        )
        s = s[(s >= 0) & (s <= road.length)]
        if len(s) < 2:
            return

        def fill(poly3, colour):
            c = (poly3 - pos) @ R.T
            c = clip_near(c, NEAR)
            if len(c) < 3:
                return
            uv = cam.project_camera(c)
            pts = np.clip(np.round(uv * 16), -(2**27), 2**27).astype(np.int32)
            cv2.fillPoly(frame, [pts], colour, cv2.LINE_AA, shift=4)

        def band(d0, d1, ss):
            left = road.point(ss, np.full_like(ss, d1))
            right = road.point(ss, np.full_like(ss, d0))
            ring = np.concatenate([left, right[::-1]])
            return np.concatenate([ring, np.zeros((len(ring), 1))], axis=1)

        verge = tuple(int(v) for v in env.verge)
        lo = min(st.d0 for st in env.strips)
        hi = max(st.d1 for st in env.strips)
        fill(band(lo - 3.0, hi + 3.0, s), verge)
        for st in env.strips:
            fill(band(st.d0, st.d1, s), tuple(int(v) for v in st.colour))
        half = max(abs(env.right_edge), abs(env.left_edge))
        asphalt = tuple(int(v) for v in env.strips[0].colour)
        for it in road.intersections:
            c = np.array(it.centre)
            if np.hypot(*(c - pos[:2])) > 180:
                continue
            for arm in it.arms:
                a = np.array(arm)
                n = np.array([-a[1], a[0]])
                quad = np.array(
                    [c - half * n, c - half * n + 80 * a, c + half * n + 80 * a, c + half * n]
                )
                fill(np.concatenate([quad, np.zeros((4, 1))], axis=1), asphalt)
        for mk in env.markings:
            colour = tuple(int(v) for v in mk.colour)
            if not mk.dashed:
                fill(band(mk.d - mk.width / 2, mk.d + mk.width / 2, s[s < s_cam + 120]), colour)
                continue
            first = np.floor((s_cam - 12) / 12.0) * 12.0
            for s0 in np.arange(first, s_cam + 110, 12.0):
                if s0 < 0 or s0 + 3 > road.length:
                    continue
                fill(
                    band(mk.d - mk.width / 2, mk.d + mk.width / 2, np.array([s0, s0 + 3.0])), colour
                )


def _mix(a, b, t: float):
    return tuple(float(x) * (1 - t) + float(y) * t for x, y in zip(a, b, strict=True))
