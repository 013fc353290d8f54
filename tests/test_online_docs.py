"""Runs the worked example of docs/online.md on the simulated drive."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "online.md"


@pytest.mark.slow
def test_worked_example_gives_verified_closures(tmp_path: Path) -> None:
    pytest.importorskip("small_gicp")
    code = re.search(r"```python\n(.*?)```", DOC.read_text(), re.S)
    assert code is not None
    env: dict[str, object] = {"FRAMES": 696, "OUT": tmp_path}
    exec(compile(code.group(1), str(DOC), "exec"), env)
    closures = env["det"].closures  # type: ignore[attr-defined]
    errors = np.asarray(env["errors"])
    assert len(closures) > 5
    assert all(c.relative_pose is not None for c in closures)
    assert np.median(errors[:, 0]) < 2.0 and np.median(errors[:, 1]) < 0.5
    assert (tmp_path / "graph.g2o").is_file() and (tmp_path / "map.sqlite").is_file()
