"""benchmarks.wall_ratio: seconds to a threshold = measured steps / quiet env steps per second."""

from __future__ import annotations

import json
import sys

import pytest

from benchmarks import wall_ratio


def cores(path, preset: str, rates: dict[str, float]) -> None:
    ways = {way: {"env_steps_per_s": r} for way, r in rates.items()}
    fastest = max(rates, key=rates.__getitem__)
    path.write_text(json.dumps({"preset": preset, "ways": ways, "fastest": fastest}))


def test_the_ratio_is_old_seconds_over_new_seconds(monkeypatch, tmp_path):
    cores(tmp_path / "new.json", "new", {"sync_1thread": 300.0, "process_1thread": 500.0})
    cores(tmp_path / "old.json", "old", {"sync_2threads": 200.0, "process_2threads": 250.0})
    fetch = {"median_steps_to_threshold": 200_000, "threshold": 0.9, "seeds": [{"seed": 0}]}
    (tmp_path / "fetch.json").write_text(json.dumps(fetch))
    argv = ["wall_ratio", "--new", "fetch.json", "--new-rate", "new.json:process_1thread"]
    argv += ["--old-steps", "400000", "--old-rate", "old.json:sync_2threads"]
    monkeypatch.setattr(sys, "argv", [*argv, "--name", "t", "--results", str(tmp_path)])
    wall_ratio.main()
    figures = json.loads((tmp_path / "wall_ratio_t.json").read_text())
    assert figures["new"]["seconds"] == 400.0  # 200k / 500
    assert figures["old"]["seconds"] == 2000.0  # 400k / 200
    assert figures["ratio_old_over_new"] == 5.0
    assert figures["ratio_against_old_best_way"] == 4.0  # the old recipe's faster way: 250/s


def test_a_way_the_cores_file_lacks_is_named(tmp_path):
    cores(tmp_path / "new.json", "new", {"sync_1thread": 300.0})
    with pytest.raises(SystemExit, match="no way 'process_1thread'.*sync_1thread"):
        wall_ratio.rate(tmp_path, "new.json:process_1thread")
