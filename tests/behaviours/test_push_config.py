"""One push configuration: the --config file's workspace, perception.tracking and
manipulation sections reach the perception and manipulation services and ``interseg eval
push``."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

from behaviours import wiring
from behaviours.commands.eval_push import EvalPushConfig, PushSetup
from behaviours.config import AppConfig, load_config
from bus.errors import ConfigError

YAML = """
workspace:
  push_distance_m: 0.12
perception:
  tracking:
    pixel_stride: 1
    tracker:
      hypotheses:
        min_points: 50
manipulation:
  retry:
    tries: 2
    central_points_xy: [[0.6, 0.0], [0.5, 0.1]]
"""


def _config(tmp_path: Path, text: str = YAML) -> AppConfig:
    path = tmp_path / "interseg.yaml"
    path.write_text(text, encoding="utf-8")
    return load_config(path)


def test_the_push_sections_load_from_the_config_file(tmp_path: Path) -> None:
    cfg = _config(tmp_path)
    assert cfg.workspace.push_distance_m == 0.12
    assert cfg.perception.tracking.pixel_stride == 1
    assert cfg.perception.tracking.tracker.hypotheses.min_points == 50
    assert cfg.manipulation.retry.tries == 2
    assert cfg.manipulation.retry.central_points_xy == ((0.6, 0.0), (0.5, 0.1))
    with pytest.raises(ConfigError, match=r"unknown field manipulation\.retry\.triez"):
        _config(tmp_path, "manipulation:\n  retry:\n    triez: 2\n")
    with pytest.raises(ConfigError, match=r"unknown field push \(push\.tracking is now"):
        _config(tmp_path, "push:\n  retry:\n    tries: 2\n")


def test_null_sets_a_field_that_may_be_null_whatever_its_default(tmp_path: Path) -> None:
    cfg = _config(
        tmp_path,
        "manipulation:\n  planner:\n    guarded_zone_m: null\n    tip_height_fraction: null\n",
    )
    assert cfg.manipulation.planner.guarded_zone_m is None
    assert cfg.manipulation.planner.tip_height_fraction is None
    assert _config(tmp_path, "budget:\n  max_pushes: null\n").budget.max_pushes is None
    with pytest.raises(ConfigError, match=r"manipulation\.planner\.standoff_m must be a number"):
        _config(tmp_path, "manipulation:\n  planner:\n    standoff_m: null\n")


def test_eval_push_and_the_services_take_the_same_sections(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cfg = _config(tmp_path)
    setup = PushSetup.of(cfg, EvalPushConfig(), 0.62)
    assert setup.tracking is cfg.perception.tracking and setup.retry is cfg.manipulation.retry
    assert setup.planner.push_distance_m == 0.12
    assert setup.workspace.table_z_m == 0.62
    assert list(setup.workspace.max_world[:2]) == list(cfg.workspace.max_world[:2])
    flags = EvalPushConfig(no_recognition=True, full_res=False, fixed_height=True)
    changed = PushSetup.of(cfg, flags, 0.62)
    assert not changed.tracking.learn and changed.planner.tip_height_fraction is None

    import manipulation.service
    import perception.service

    seen: dict[str, Any] = {}
    monkeypatch.setattr(
        perception.service, "run_perception_service", lambda node, svc: seen.update(p=svc)
    )
    monkeypatch.setattr(
        manipulation.service, "run_manipulation_service", lambda node, c: seen.update(m=c)
    )
    monkeypatch.setattr(wiring, "NodeHandle", lambda *a, **k: SimpleNamespace(close=lambda: None))
    wiring.serve_perception(None, cfg=cfg)  # type: ignore[arg-type]
    wiring.serve_manipulation(None, cfg=cfg)  # type: ignore[arg-type]
    assert seen["p"].push_config is cfg.perception.tracking
    assert seen["m"].retry is cfg.manipulation.retry
