"""Tests of pendubot_gym.envs.render (headless: rgb_array needs no display, human mode uses SDL's dummy driver)."""

import os

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

import math  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402

import numpy as np  # noqa: E402
import pygame  # noqa: E402,F401  (the render extra; CI installs it)
import pytest  # noqa: E402

from pendubot_gym.dynamics.params import PRESETS  # noqa: E402
from pendubot_gym.envs.render import PendubotRenderer  # noqa: E402

HANGING = np.array([-math.pi / 2, 0.0, 0.0, 0.0])
UPRIGHT = np.array([math.pi / 2, 0.0, 0.0, 0.0])
LIMIT = 5.0


@pytest.fixture(params=["eom2015", "dfki_c1"])
def params(request):
    return PRESETS[request.param]


@pytest.fixture
def renderer(params):
    r = PendubotRenderer(params, render_mode="rgb_array", fps=30, screen_size=300)
    yield r
    r.close()


def expected_px(r: PendubotRenderer, x: float, y: float) -> tuple[int, int]:
    """(column, row) of world point (x, y) in metres, y up, from the renderer's exposed scale and pivot."""
    return (
        int(round(r.pivot_px[0] + r.pixels_per_metre * x)),
        int(round(r.pivot_px[1] - r.pixels_per_metre * y)),
    )


def region(img: np.ndarray, col: int, row: int, half: int = 2) -> np.ndarray:
    return img[row - half : row + half + 1, col - half : col + half + 1]


def is_white(pixels: np.ndarray) -> bool:
    return bool(np.all(pixels == 255))


def test_import_does_not_need_pygame():
    code = (
        "import sys; sys.modules['pygame'] = None; import pendubot_gym.envs.render; "
        "print(sorted(m for m in sys.modules if m.startswith('pygame') and sys.modules[m] is not None))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_rgb_array_shape_and_dtype(renderer):
    img = renderer.render(HANGING, 0.0, LIMIT, 0.0)
    assert isinstance(img, np.ndarray)
    assert img.shape == (300, 300, 3)
    assert img.dtype == np.uint8
    # White background in the corner far from everything.
    assert is_white(img[-40:-30, -8:-2])


def test_scale_fits_reach(renderer, params):
    reach_px = renderer.pixels_per_metre * (params.l1 + params.l2)
    assert 0.35 * 300 <= reach_px <= 0.46 * 300
    assert renderer.pivot_px == (150, 150)


def test_hanging_and_upright_differ(renderer):
    a = renderer.render(HANGING, 0.0, LIMIT, 0.0)
    b = renderer.render(UPRIGHT, 0.0, LIMIT, 0.0)
    assert not np.array_equal(a, b)


def test_tip_drawn_where_coordinates_say(renderer, params):
    reach = params.l1 + params.l2
    # Slightly inside the tip along the link, so the round cap is certainly covered.
    up_tip = expected_px(renderer, 0.0, reach * 0.97)
    down_tip = expected_px(renderer, 0.0, -reach * 0.97)
    up = renderer.render(UPRIGHT, 0.0, LIMIT, 0.0)
    assert not is_white(region(up, *up_tip))
    assert is_white(region(up, *down_tip))
    down = renderer.render(HANGING, 0.0, LIMIT, 0.0)
    assert not is_white(region(down, *down_tip))
    assert is_white(region(down, *up_tip))


def test_general_pose_elbow_and_tip(renderer, params):
    qa, qu = 0.5, 1.0
    img = renderer.render(np.array([qa, qu, 0.0, 0.0]), 0.0, LIMIT, 0.0)
    elbow = (params.l1 * math.cos(qa), params.l1 * math.sin(qa))
    tip = (elbow[0] + params.l2 * math.cos(qa + qu), elbow[1] + params.l2 * math.sin(qa + qu))
    near_tip = (
        elbow[0] + 0.95 * params.l2 * math.cos(qa + qu),
        elbow[1] + 0.95 * params.l2 * math.sin(qa + qu),
    )
    assert not is_white(region(img, *expected_px(renderer, *elbow)))
    assert not is_white(region(img, *expected_px(renderer, *near_tip)))
    # Mirror image of the tip (y flipped) must be empty: catches a y axis pointing the wrong way.
    assert is_white(region(img, *expected_px(renderer, tip[0], -tip[1])))
    # Link 1 and link 2 have different colours.
    mid1 = expected_px(renderer, 0.5 * elbow[0], 0.5 * elbow[1])
    mid2 = expected_px(renderer, 0.5 * (elbow[0] + tip[0]), 0.5 * (elbow[1] + tip[1]))
    assert not np.array_equal(img[mid1[1], mid1[0]], img[mid2[1], mid2[0]])


def test_torque_indicator_direction(renderer):
    pos = renderer.render(HANGING, LIMIT, LIMIT, 1.0)
    neg = renderer.render(HANGING, -LIMIT, LIMIT, 1.0)
    zero = renderer.render(HANGING, 0.0, LIMIT, 1.0)
    assert not np.array_equal(pos, neg)
    bottom = slice(int(300 * 0.9), 300)
    diff_pos = np.any(pos[bottom] != zero[bottom], axis=2)
    diff_neg = np.any(neg[bottom] != zero[bottom], axis=2)
    # Columns right of the label (the bar spans the middle 40 % of the width).
    cols_pos = np.nonzero(diff_pos.any(axis=0))[0]
    cols_neg = np.nonzero(diff_neg.any(axis=0))[0]
    cols_pos, cols_neg = cols_pos[cols_pos >= 0.3 * 300], cols_neg[cols_neg >= 0.3 * 300]
    centre = renderer.pivot_px[0]
    assert (cols_pos > centre + 5).sum() > 20 and (cols_pos < centre - 5).sum() == 0
    assert (cols_neg < centre - 5).sum() > 20 and (cols_neg > centre + 5).sum() == 0
    # Clipping: beyond the limit looks like the limit (same label text aside).
    over = renderer.render(HANGING, 10 * LIMIT, LIMIT, 1.0)
    bar_right = slice(centre + 5, 300)
    assert np.array_equal(over[bottom, bar_right], pos[bottom, bar_right])


def test_half_torque_is_half_bar(renderer):
    zero = renderer.render(HANGING, 0.0, LIMIT, 0.0)
    full = renderer.render(HANGING, LIMIT, LIMIT, 0.0)
    half = renderer.render(HANGING, LIMIT / 2, LIMIT, 0.0)
    centre = renderer.pivot_px[0]
    bottom = slice(int(300 * 0.9), 300)

    def extent(img):
        cols = np.nonzero(np.any(img[bottom] != zero[bottom], axis=2).any(axis=0))[0]
        return cols[cols > centre].max() - centre

    assert abs(extent(half) / extent(full) - 0.5) < 0.05


def test_time_text_changes_top_left(renderer):
    a = renderer.render(HANGING, 0.0, LIMIT, 1.23)
    b = renderer.render(HANGING, 0.0, LIMIT, 4.56)
    top_left = (slice(0, 40), slice(0, 100))
    assert not np.array_equal(a[top_left], b[top_left])
    assert np.array_equal(a[40:], b[40:])  # nothing else changes


def test_invalid_arguments(params):
    with pytest.raises(ValueError):
        PendubotRenderer(params, render_mode="ansi", fps=30)
    with pytest.raises(ValueError):
        PendubotRenderer(params, render_mode="rgb_array", fps=0)
    r = PendubotRenderer(params, render_mode="rgb_array", fps=30)
    with pytest.raises(ValueError):
        r.render(np.array([np.nan, 0.0, 0.0, 0.0]), 0.0, LIMIT, 0.0)


def test_human_mode_with_dummy_driver(params):
    r = PendubotRenderer(params, render_mode="human", fps=1000, screen_size=200)
    try:
        assert r.render(HANGING, 1.0, LIMIT, 0.0) is None
        assert r.render(UPRIGHT, -1.0, LIMIT, 0.01) is None
    finally:
        r.close()
        r.close()


def test_close_twice_and_close_unused(renderer, params):
    renderer.render(UPRIGHT, 0.0, LIMIT, 0.0)
    renderer.close()
    renderer.close()
    PendubotRenderer(params, render_mode="human", fps=30).close()  # never rendered: nothing to close


def test_missing_pygame_raises_dependency_not_installed(monkeypatch, params):
    from gymnasium.error import DependencyNotInstalled

    import pendubot_gym.envs.render as render_module

    monkeypatch.setitem(sys.modules, "pygame", None)  # makes `import pygame` raise ImportError
    r = render_module.PendubotRenderer(params, render_mode="rgb_array", fps=30)
    with pytest.raises(DependencyNotInstalled, match=r'pip install "pendubot-gym\[render\]"'):
        r.render(HANGING, 0.0, LIMIT, 0.0)
