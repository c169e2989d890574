"""End-to-end smoke test of pendubot reproduce-paper (scripts/reproduce_paper.py) in its quick mode (one short
episode per task)."""

from __future__ import annotations

import json

import pytest

from pendubot_gym.cli import reproduce_paper


def _load_script():
    return reproduce_paper


@pytest.mark.slow
def test_quick_run_writes_the_figures_and_results(tmp_path, capsys):
    script = _load_script()
    assert script.main(["--out", str(tmp_path), "--quick", "--workers", "1"]) == 0
    report = json.loads((tmp_path / "results.json").read_text())
    for key in ("headline", "claim1_lqr_limit_cycle", "claim2_observer_balancing", "claim3_swing_up",
                "claim4_pulses", "control_period_sweep", "elbow_friction", "measured_angles", "meta"):
        assert key in report, key
    assert set(report["control_period_sweep"]) == {"continuous", "discrete"}
    assert set(report["control_period_sweep"]["discrete"]) == {"1ms", "2ms", "5ms", "10ms"}
    c2 = report["claim2_observer_balancing"]
    assert c2["meets_one_tenth"] and c2["ratio_max"] <= 0.1
    assert report["claim1_lqr_limit_cycle"]["amplitude_rad"]["qa"] > 1e-3
    for name in report["meta"]["figures"]:
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    assert len(report["meta"]["figures"]) == 5
    captured = capsys.readouterr()
    assert "headline:" in captured.out
    # progress on stderr from the start: the plan first, then each experiment as it ends
    lines = [ln for ln in captured.err.splitlines() if ln.startswith("reproduce-paper: ")]
    assert "experiments" in lines[0] and lines[1].startswith("reproduce-paper: [1/") and "done" in lines[1]
