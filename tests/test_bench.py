"""benchmarks/bench.py: the goal table from given numbers, and (slow) a --quick run end to end."""

import importlib.util
import json
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "bench.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("flexctl_bench", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_goal_rows_divide_the_python_control_median_by_the_batch_median(bench):
    pc = {name: {"median_s": 1.0} for name in bench.LOOPS}
    bt = {}
    for name in [*bench.LOOPS, bench.PLANTS_ROW]:
        for B, per in ((1, 0.2), (100, 1e-3), (10_000, 4e-4)):
            bt[(name, "numpy", B)] = {"per_traj_s": per}
    bt[(bench.PLANTS_ROW, "numpy", 10_000)] = {"per_traj_s": 7e-4}       # 1.75x one plant
    bt[("PD only", "numpy", 10_000)] = {"per_traj_s": 6e-4}              # misses 0.5 ms
    rows = {r["loop"]: r for r in bench.goal_rows(pc, bt, (1, 100, 10_000))}
    assert set(rows) == {*bench.LOOPS, bench.PLANTS_ROW}
    zo = rows["hybrid (zero-offset)"]
    assert zo["ratio"] == pytest.approx(2500.0) and zo["goal_ratio_met"] and zo["goal_per_traj_met"]
    assert zo["per_traj_s"] == {1: 0.2, 100: 1e-3, 10_000: 4e-4}
    pd = rows["PD only"]
    assert pd["ratio"] == pytest.approx(1.0 / 6e-4)
    assert not pd["goal_per_traj_met"] and not pd["goal_ratio_met"]      # 1667x < 2000x
    plants = rows[bench.PLANTS_ROW]
    assert plants["vs_one_plant"] == pytest.approx(1.75) and not plants["goal_plants_met"]


def test_engines_follow_the_signature_of_simulate_batch(bench):
    import inspect

    from flexctl import simulate_batch

    found = bench.engines()
    if "engine" in inspect.signature(simulate_batch).parameters:
        assert found[0] == "numpy"
    else:
        assert found == [None] and bench.engine_name(None).startswith("numpy")


@pytest.mark.slow
def test_quick_run_writes_every_section(bench, tmp_path):
    out = tmp_path / "bench.json"
    data = bench.run(["--quick", "--json", str(out)])
    saved = json.loads(out.read_text())
    for key in ("machine", "python_control", "batch", "goals", "agreement", "fuzzy_block", "cli", "memory"):
        assert key in saved, key
    assert saved["machine"]["nproc"] >= 1 and saved["machine"]["numpy"]
    assert {r["loop"] for r in data["goals"]} >= set(bench.LOOPS)
    assert all(r["ratio"] > 0 for r in data["goals"])
    assert saved["cli"]["help"]["median_wall_s"] > 0 and saved["cli"]["compare"]["median_wall_s"] > 0
    assert {r["loop"] for r in data["agreement"]} == set(bench.LOOPS)
