"""Drawing the pendubot with pygame (imported lazily, only when a renderer draws).

Coordinates follow :mod:`pendubot_gym.dynamics.params`: the state is ``(qa, qu, dqa, dqu)`` with ``qa``
(rad) the angle of link 1 from the horizontal, counter-clockwise positive, and ``qu`` (rad) the
angle of link 2 relative to link 1. In world coordinates (metres, x right, y up, origin at the
shoulder pivot)::

    elbow = (l1 cos qa,                      l1 sin qa)
    tip   = elbow + (l2 cos(qa + qu),        l2 sin(qa + qu))

so hanging at rest ``(qa, qu) = (-pi/2, 0)`` puts the tip straight below the pivot and upright
``(pi/2, 0)`` straight above it. On screen the pivot sits at :attr:`PendubotRenderer.pivot_px`
and one metre is :attr:`PendubotRenderer.pixels_per_metre` pixels; pygame's y axis points down,
so a world point ``(x, y)`` is drawn at pixel ``(px + s x, py - s y)``.

``import pendubot_gym.envs.render`` never imports pygame; install it with
``pip install "pendubot-gym[render]"``.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

from pendubot_gym.dynamics.params import PendubotParams

__all__ = ["PendubotRenderer", "RENDER_MODES"]

RENDER_MODES: tuple[str, ...] = ("human", "rgb_array")

#: Fraction of the screen size taken by the full reach ``l1 + l2`` (from the pivot at the centre).
REACH_FRACTION = 0.42

_WHITE = (255, 255, 255)
_FAINT = (210, 210, 210)
_TEXT = (20, 20, 20)
_LINK1 = (40, 90, 200)
_LINK2 = (215, 85, 35)
_JOINT = (60, 60, 60)
_PIVOT = (0, 0, 0)
_TORQUE_POS = (30, 150, 70)
_TORQUE_NEG = (190, 40, 130)
_BAR_FRAME = (150, 150, 150)


def _import_pygame() -> Any:
    """Import pygame, or raise :class:`gymnasium.error.DependencyNotInstalled` with the install hint."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError as exc:
        raise DependencyNotInstalled(
            'pygame is not installed; rendering the pendubot needs it: pip install "pendubot-gym[render]"'
        ) from exc
    return pygame


class PendubotRenderer:
    """Draws a pendubot state into a square pygame surface.

    Parameters
    ----------
    params:
        Physical parameters; only the link lengths ``l1`` and ``l2`` (m) are used.
    render_mode:
        ``"rgb_array"``: :meth:`render` returns a ``(screen_size, screen_size, 3)`` ``uint8`` image
        (rows top to bottom), drawn on an off-screen surface, so no display is needed.
        ``"human"``: :meth:`render` draws into a pygame window, pumps its events, waits to keep
        ``fps`` frames per second and returns ``None``.
    fps:
        Frame rate (1/s) of the human-mode window.
    screen_size:
        Side of the square image / window in pixels.

    Attributes
    ----------
    pixels_per_metre:
        Drawing scale (px/m): ``REACH_FRACTION * screen_size / (l1 + l2)``, so the tip's reach
        circle has a radius of 42 % of the screen (room is left for the torque bar).
    pivot_px:
        Pixel ``(column, row)`` of the shoulder pivot, the centre of the screen.
    """

    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES)}

    def __init__(self, params: PendubotParams, render_mode: str, fps: int, screen_size: int = 500) -> None:
        if render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be one of {list(RENDER_MODES)}, got {render_mode!r}")
        if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or fps <= 0:
            raise ValueError(f"fps must be a positive integer, got {fps!r}")
        if isinstance(screen_size, bool) or not isinstance(screen_size, (int, np.integer)):
            raise ValueError(f"screen_size must be an integer >= 64 pixels, got {screen_size!r}")
        if screen_size < 64:
            raise ValueError(f"screen_size must be an integer >= 64 pixels, got {screen_size!r}")
        self.params = params
        self.render_mode = render_mode
        self.fps = int(fps)
        self.screen_size = int(screen_size)
        self.l1 = float(params.l1)
        self.l2 = float(params.l2)  # type: ignore[arg-type]  # set in PendubotParams.__post_init__
        self.pixels_per_metre: float = REACH_FRACTION * self.screen_size / (self.l1 + self.l2)
        self.pivot_px: tuple[int, int] = (self.screen_size // 2, self.screen_size // 2)

        self._pygame: Any = None
        self._gfxdraw: Any = None
        self._surface: Any = None
        self._window: Any = None
        self._clock: Any = None
        self._font: Any = None
        self._font_tried = False

    # ------------------------------------------------------------------ geometry
    def to_px(self, x: float, y: float) -> tuple[float, float]:
        """Pixel ``(column, row)`` of the world point ``(x, y)`` (m, y up, origin at the pivot)."""
        return (
            self.pivot_px[0] + self.pixels_per_metre * x,
            self.pivot_px[1] - self.pixels_per_metre * y,
        )

    def joint_positions(self, state: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
        """World positions (m) of the elbow and the tip of link 2 for ``state = (qa, qu, ...)``."""
        qa, qu = float(state[0]), float(state[1])
        elbow = (self.l1 * math.cos(qa), self.l1 * math.sin(qa))
        tip = (elbow[0] + self.l2 * math.cos(qa + qu), elbow[1] + self.l2 * math.sin(qa + qu))
        return elbow, tip

    # ------------------------------------------------------------------ pygame set-up
    def _ensure_pygame(self) -> Any:
        if self._pygame is None:
            pygame = _import_pygame()
            try:
                from pygame import gfxdraw
            except ImportError:  # pragma: no cover - gfxdraw ships with pygame
                gfxdraw = None
            self._pygame, self._gfxdraw = pygame, gfxdraw
        if self._surface is None:
            self._surface = self._pygame.Surface((self.screen_size, self.screen_size))
        if self.render_mode == "human" and self._window is None:
            self._pygame.display.init()
            self._pygame.display.set_caption("pendubot")
            self._window = self._pygame.display.set_mode((self.screen_size, self.screen_size))
            self._clock = self._pygame.time.Clock()
        return self._pygame

    def _get_font(self) -> Any:
        """The text font, or ``None`` when ``pygame.font`` is unavailable (text is then skipped)."""
        if not self._font_tried:
            self._font_tried = True
            try:
                font_module = self._pygame.font
                if not font_module.get_init():
                    font_module.init()
                self._font = font_module.Font(None, max(14, self.screen_size // 22))
            except Exception:  # missing SDL_ttf, MissingModule, pygame.error, ...
                self._font = None
        return self._font

    # ------------------------------------------------------------------ drawing primitives
    def _thick_line(
        self, start: tuple[float, float], end: tuple[float, float], width: float, colour: tuple[int, int, int]
    ) -> None:
        """A line of ``width`` px with round caps, anti-aliased with gfxdraw when available."""
        surf, pygame, gfx = self._surface, self._pygame, self._gfxdraw
        radius = max(1, int(round(width / 2)))
        dx, dy = end[0] - start[0], end[1] - start[1]
        length = math.hypot(dx, dy)
        if gfx is not None and length > 0:
            nx, ny = -dy / length * width / 2, dx / length * width / 2
            corners = [
                (round(start[0] + nx), round(start[1] + ny)),
                (round(end[0] + nx), round(end[1] + ny)),
                (round(end[0] - nx), round(end[1] - ny)),
                (round(start[0] - nx), round(start[1] - ny)),
            ]
            gfx.aapolygon(surf, corners, colour)
            gfx.filled_polygon(surf, corners, colour)
        elif length > 0:
            pygame.draw.line(surf, colour, start, end, int(width))
        for x, y in (start, end):
            self._disc((x, y), radius, colour)

    def _disc(self, centre: tuple[float, float], radius: int, colour: tuple[int, int, int]) -> None:
        x, y = int(round(centre[0])), int(round(centre[1]))
        if self._gfxdraw is not None:
            self._gfxdraw.aacircle(self._surface, x, y, radius, colour)
            self._gfxdraw.filled_circle(self._surface, x, y, radius, colour)
        else:
            self._pygame.draw.circle(self._surface, colour, (x, y), radius)

    def _text(self, text: str, topleft: tuple[int, int]) -> tuple[int, int]:
        """Blit ``text`` at ``topleft``; returns its ``(width, height)`` in px (``(0, 0)`` without fonts)."""
        font = self._get_font()
        if font is None:
            return (0, 0)
        image = font.render(text, True, _TEXT, _WHITE)
        self._surface.blit(image, topleft)
        return image.get_size()

    # ------------------------------------------------------------------ frame
    def _draw(self, state: np.ndarray, torque: float, torque_limit: float, time: float) -> None:
        pygame, surf, size = self._pygame, self._surface, self.screen_size
        px, py = self.pivot_px
        surf.fill(_WHITE)

        # Faint reference: horizontal line through the pivot (qa = 0) and the tip's reach circle.
        reach = int(round(self.pixels_per_metre * (self.l1 + self.l2)))
        pygame.draw.line(surf, _FAINT, (0, py), (size - 1, py), 1)
        if self._gfxdraw is not None:
            self._gfxdraw.aacircle(surf, px, py, reach, _FAINT)
        else:
            pygame.draw.circle(surf, _FAINT, (px, py), reach, 1)

        # Links: link 1 pivot -> elbow, link 2 elbow -> tip.
        elbow, tip = self.joint_positions(state)
        pivot_s, elbow_s, tip_s = (float(px), float(py)), self.to_px(*elbow), self.to_px(*tip)
        width = max(4.0, size / 40.0)
        self._thick_line(pivot_s, elbow_s, width, _LINK1)
        self._thick_line(elbow_s, tip_s, width, _LINK2)
        joint_r = max(2, int(round(width * 0.35)))
        self._disc(elbow_s, joint_r, _JOINT)
        self._disc(pivot_s, max(3, int(round(width * 0.6))), _PIVOT)
        self._disc(pivot_s, max(1, int(round(width * 0.25))), _WHITE)

        self._draw_torque(torque, torque_limit)
        self._text(f"t = {time:.2f} s", (int(size * 0.02), int(size * 0.02)))

    def _draw_torque(self, torque: float, torque_limit: float) -> None:
        """Horizontal bar at the bottom: from the centre tick, right for ``torque > 0`` (counter-clockwise
        on link 1), left for ``< 0``, its length ``torque / torque_limit`` (clipped to +-1) of the half-frame.
        """
        pygame, surf, size = self._pygame, self._surface, self.screen_size
        torque = float(torque)
        limit = float(torque_limit)
        frac = torque / limit if (math.isfinite(torque) and limit > 0) else 0.0
        frac = float(np.clip(frac, -1.0, 1.0)) if math.isfinite(frac) else 0.0

        half = int(round(size * 0.2))
        height = max(6, size // 45)
        cx = size // 2
        cy = size - int(round(size * 0.035))
        frame = pygame.Rect(cx - half, cy - height // 2, 2 * half, height)
        pygame.draw.rect(surf, _BAR_FRAME, frame.inflate(2, 2), 1)
        length = int(round(frac * half))
        if length != 0:
            left = cx if length > 0 else cx + length
            colour = _TORQUE_POS if length > 0 else _TORQUE_NEG
            pygame.draw.rect(surf, colour, pygame.Rect(left, frame.top, abs(length), height))
        pygame.draw.line(surf, _TEXT, (cx, frame.top - 3), (cx, frame.bottom + 2), 1)

        font = self._get_font()
        if font is not None:
            label = f"u = {torque:+.2f} N m"
            w, h = font.size(label)
            self._text(label, (max(2, frame.left - w - int(size * 0.02)), cy - h // 2))

    def render(self, state: np.ndarray, torque: float, torque_limit: float, time: float) -> np.ndarray | None:
        """Draw one frame.

        Parameters
        ----------
        state:
            ``(qa, qu, dqa, dqu)`` (rad, rad, rad/s, rad/s); only the angles are drawn.
        torque:
            Shoulder torque applied (N m), positive counter-clockwise.
        torque_limit:
            Torque (N m) that fills the bar; larger magnitudes are clipped to a full bar.
        time:
            Simulation time (s), printed as ``t = 1.23 s``.

        Returns
        -------
        ``(screen_size, screen_size, 3)`` ``uint8`` RGB array (row 0 at the top) in ``"rgb_array"``
        mode, ``None`` in ``"human"`` mode.
        """
        q = np.asarray(state, dtype=np.float64).reshape(-1)
        if q.size < 2 or not np.all(np.isfinite(q[:2])):
            raise ValueError(f"state must start with finite angles (qa, qu), got {state!r}")
        pygame = self._ensure_pygame()
        self._draw(q, torque, torque_limit, time)

        if self.render_mode == "human":
            self._window.blit(self._surface, (0, 0))
            pygame.event.pump()
            pygame.display.flip()
            self._clock.tick(self.fps)
            return None
        return np.array(pygame.surfarray.pixels3d(self._surface), dtype=np.uint8).transpose(1, 0, 2).copy()

    def __getstate__(self) -> dict[str, Any]:
        """Pickle (and ``copy.deepcopy``) the settings only: pygame's module, surfaces, window and
        font do not pickle; a copy sets them up again when it first draws."""
        state = self.__dict__.copy()
        for key in ("_pygame", "_gfxdraw", "_surface", "_window", "_clock", "_font"):
            state[key] = None
        state["_font_tried"] = False
        return state

    def close(self) -> None:
        """Close the window if one was opened (``pygame.display.quit()``); safe to call repeatedly."""
        if self._window is not None and self._pygame is not None:
            self._pygame.display.quit()
        self._window = None
        self._clock = None
        self._surface = None
