"""Frames of ``AorticArchEnv`` for ``render_mode="rgb_array"``, drawn like the paper's Fig. 3.

The arch (lumen, valve region in red, walls, centerlines, insertion point) is rasterised once per
renderer; each frame copies it and draws the wire, the tip, the target with its success circle and one
circle per wall contact whose area grows with its force. PIL draws at ``SUPERSAMPLE`` times the output
size and the frame is box-filtered down, which anti-aliases the thin wire.

Cost: 4.2 ms per 480 x 704 frame (1.1 ms without the supersampling) on one core of this 2-core
machine while both cores ran other benchmarks, measured with
``python -c "from guidewire.env.render import time_frames; print(time_frames())"`` (the mean over 200
frames of an env after 25 pushing steps).
"""

from __future__ import annotations

import numpy as np
import shapely
from PIL import Image, ImageDraw
from shapely.geometry import Polygon

from guidewire.geometry import Arch
from guidewire.sim import StepResult

WIDTH_PX = 480
"""Frame width; the height follows the arch's aspect ratio."""
BLOCK_PX = 16
"""Both sides are multiples of this (video encoders such as ffmpeg's libx264 want multiples of 16)."""
MARGIN_MM = 8.0
"""Space around the lumen's bounding box [mm]."""
SUPERSAMPLE = 2
"""Drawn at this multiple of the frame size, then reduced: anti-aliased lines at about 2x the cost."""

# The colours of Fig. 1 and Fig. 3 (guidewire.reports.figures), as RGB(A) 0-255.
BACKGROUND_RGB = (255, 255, 255)
LUMEN_RGB = (0xF4, 0xEF, 0xE6)
WALL_RGB = (0x22, 0x22, 0x22)
VALVE_RGBA = (0xD6, 0x27, 0x28, 115)
"""The sensitive valve region: red at 45% opacity over the lumen, as in Fig. 1."""
CENTERLINE_RGB = (0x9F, 0xC1, 0xDD)
"""Fig. 1's centerline blue, faded: context, not content."""
WIRE_RGB = (0x40, 0x40, 0x40)
TIP_RGB = (0xFF, 0x7F, 0x0E)
TARGET_RGB = (0x2C, 0xA0, 0x2C)
CONTACT_RGB = (0xFF, 0x7F, 0x0E)

WALL_WIDTH_MM = 0.5
CENTERLINE_WIDTH_MM = 0.3
WIRE_WIDTH_MM = 0.9
"""The wire's real thickness (``sim``'s capsules)."""
TIP_RADIUS_MM = 1.2
CONTACT_RADIUS_MM_PER_SQRT_MN = 1.0
"""A contact circle's area grows with its force: radius = this * sqrt(force [mN]), 1 mm at 1 mN."""
CONTACT_MIN_RADIUS_MM = 0.6
CONTACT_MAX_RADIUS_MM = 6.0


class ArchRenderer:
    """Draws the state of one arch into RGB frames.

    :param arch: the arch the env simulates.
    :param target_threshold_mm: radius of the success circle around the target [mm].
    :param width_px: frame width [px] (rounded up to a multiple of ``BLOCK_PX``).
    """

    def __init__(self, arch: Arch, target_threshold_mm: float, width_px: int = WIDTH_PX) -> None:
        x0, y0, x1, y1 = shapely.bounds(arch.lumen)
        x0, y0, x1, y1 = x0 - MARGIN_MM, y0 - MARGIN_MM, x1 + MARGIN_MM, y1 + MARGIN_MM
        width = -(-int(width_px) // BLOCK_PX) * BLOCK_PX
        self.scale_px_mm = width / (x1 - x0)
        height = -(-int(np.ceil((y1 - y0) * self.scale_px_mm)) // BLOCK_PX) * BLOCK_PX
        self.shape = (height, width, 3)
        """(H, W, 3) of every frame."""
        # y up in mm, down in pixels; centred vertically in the rounded-up height.
        self._origin = np.array([x0, y1 + (height / self.scale_px_mm - (y1 - y0)) / 2])
        self.target_threshold_mm = float(target_threshold_mm)
        self._background = self._draw_background(arch)

    # ------------------------------------------------------------------------------ public
    def render(self, wire_mm: np.ndarray, target_mm: np.ndarray, result: StepResult | None = None) -> np.ndarray:
        """One (H, W, 3) uint8 frame.

        :param wire_mm: (K, 2) the wire's points from the base to the tip [mm].
        :param target_mm: (2,) the target [mm].
        :param result: the last step's measurement (its contacts are drawn); None right after reset.
        """
        image = self._background.copy()
        draw = ImageDraw.Draw(image)
        target = self._px(np.asarray(target_mm, dtype=float).reshape(1, 2))[0]
        self._circle(draw, target, self.target_threshold_mm, outline=TARGET_RGB, width_mm=0.5)
        self._circle(draw, target, 1.5, fill=TARGET_RGB)
        if result is not None and len(result.contact_forces_uN):
            radius = np.clip(CONTACT_RADIUS_MM_PER_SQRT_MN * np.sqrt(np.maximum(result.contact_forces_uN, 0) / 1e3),
                             CONTACT_MIN_RADIUS_MM, CONTACT_MAX_RADIUS_MM)
            for point, r in zip(self._px(result.contact_points_mm), radius):
                self._circle(draw, point, float(r), outline=CONTACT_RGB, width_mm=0.4)
        wire = self._px(np.asarray(wire_mm, dtype=float))
        if len(wire) > 1:
            draw.line([tuple(p) for p in wire], fill=WIRE_RGB, width=self._width(WIRE_WIDTH_MM), joint="curve")
        if len(wire):
            self._circle(draw, wire[-1], TIP_RADIUS_MM, fill=TIP_RGB)
        return np.asarray(image.reduce(SUPERSAMPLE))

    # ------------------------------------------------------------------------------ drawing
    def _px(self, points_mm: np.ndarray) -> np.ndarray:
        """(K, 2) mm to supersampled pixel coordinates (x right, y down)."""
        p = (np.asarray(points_mm, dtype=float).reshape(-1, 2) - self._origin) * self.scale_px_mm * SUPERSAMPLE
        return np.column_stack([p[:, 0], -p[:, 1]])

    def _width(self, mm: float) -> int:
        return max(1, int(round(mm * self.scale_px_mm * SUPERSAMPLE)))

    def _circle(self, draw: ImageDraw.ImageDraw, centre_px: np.ndarray, radius_mm: float, *,
                fill: tuple | None = None, outline: tuple | None = None, width_mm: float = 0.0) -> None:
        r = radius_mm * self.scale_px_mm * SUPERSAMPLE
        x, y = float(centre_px[0]), float(centre_px[1])
        draw.ellipse((x - r, y - r, x + r, y + r), fill=fill, outline=outline, width=self._width(width_mm))

    def _draw_background(self, arch: Arch) -> Image.Image:
        height, width, _ = self.shape
        image = Image.new("RGB", (width * SUPERSAMPLE, height * SUPERSAMPLE), BACKGROUND_RGB)
        draw = ImageDraw.Draw(image)
        lumen = arch.lumen
        for part in _polygons(lumen):
            draw.polygon([tuple(p) for p in self._px(np.asarray(part.exterior.coords))], fill=LUMEN_RGB)
            for hole in part.interiors:
                draw.polygon([tuple(p) for p in self._px(np.asarray(hole.coords))], fill=BACKGROUND_RGB)
        overlay = Image.new("RGBA", image.size, (0, 0, 0, 0))
        overlay_draw = ImageDraw.Draw(overlay)
        for part in _polygons(lumen.intersection(Polygon(arch.valve_polygon))):
            overlay_draw.polygon([tuple(p) for p in self._px(np.asarray(part.exterior.coords))], fill=VALVE_RGBA)
        image = Image.alpha_composite(image.convert("RGBA"), overlay).convert("RGB")
        draw = ImageDraw.Draw(image)
        for edge in arch.centerlines.edges:
            draw.line([tuple(p) for p in self._px(edge.points)], fill=CENTERLINE_RGB,
                      width=self._width(CENTERLINE_WIDTH_MM))
        for ring in arch.walls:
            closed = np.vstack([ring, ring[:1]])
            draw.line([tuple(p) for p in self._px(closed)], fill=WALL_RGB, width=self._width(WALL_WIDTH_MM),
                      joint="curve")
        self._circle(draw, self._px(arch.insertion_point)[0], 1.2, fill=WALL_RGB)
        return image


def _polygons(geometry: shapely.Geometry) -> list[Polygon]:
    return [g for g in getattr(geometry, "geoms", [geometry]) if isinstance(g, Polygon) and not g.is_empty]


def time_frames(n_frames: int = 200) -> float:
    """Mean milliseconds per ``AorticArchEnv.render()`` frame on the default params."""
    import time

    from guidewire.env.aortic_arch import AorticArchEnv

    env = AorticArchEnv(params="params.yaml", render_mode="rgb_array")
    env.reset(seed=3)
    for _ in range(25):
        env.step(np.array([1.0, 0.3], dtype=np.float32))
    env.render()
    start = time.perf_counter()
    for _ in range(n_frames):
        env.render()
    return (time.perf_counter() - start) / n_frames * 1e3
