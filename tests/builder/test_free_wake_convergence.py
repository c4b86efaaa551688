"""Convergence study of the free wake (issue 5): report logic on synthetic numbers, and one small real study."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from offline_db_builder.loads.free_wake import FreeWakeSettings
from offline_db_builder.validation import convergence
from offline_db_builder.validation.hart2_data import hart2_dir

needs_hart2 = pytest.mark.skipif(not hart2_dir().is_dir(), reason=f"HART II data not found in {hart2_dir()}")


def test_load_changes_between_the_last_two_revolutions() -> None:
    assert convergence.relative_change([900.0, 1000.0, 1010.0]) == pytest.approx(10.0 / 1010.0)
    assert convergence.relative_change([1000.0]) is None
    assert convergence.relative_change([]) is None
    # hub moments: max(|ΔMx|, |ΔMy|) / (|T_last| R)
    moments = [(0.0, 0.0), (10.0, -20.0), (13.0, -28.0)]
    thrust = [900.0, 1000.0, 1000.0]
    assert convergence.hub_moment_change(moments, thrust, 2.0) == pytest.approx(8.0 / 2000.0)
    assert convergence.hub_moment_change(moments[:1], thrust[:1], 2.0) is None
    assert convergence.hub_moment_change(moments, [1.0, 0.0], 2.0) is None


def test_energy_mean_of_levels() -> None:
    assert convergence.energy_mean_db(np.array([100.0, 100.0])) == pytest.approx(100.0)
    # one of two at −∞ energy → half the energy: −3.01 dB
    assert convergence.energy_mean_db(np.array([[100.0, -400.0]])) == pytest.approx(100.0 - 10 * math.log10(2.0))


def test_study_settings_halve_the_steps_and_double_the_wake_age() -> None:
    base = FreeWakeSettings(wake_step_deg=10.0, load_step_deg=2.0, wake_revolutions=1.5)
    s = convergence.study_settings(base)
    assert list(s) == list(convergence.RUN_NAMES)
    assert s["base"] == base
    assert (s["half_step"].wake_step_deg, s["half_step"].load_step_deg) == (5.0, 1.0)
    assert s["half_step"].wake_revolutions == 1.5 and s["half_step"].n_r == base.n_r
    assert s["double_wake_age"].wake_revolutions == 3.0 and s["double_wake_age"].wake_step_deg == 10.0
    # the FULL settings of both modules halve into valid settings too
    for case in convergence.CASES:
        half = convergence.study_settings(convergence.full_settings(case))["half_step"].solver_settings()
        assert half.load_substeps == convergence.full_settings(case).solver_settings().load_substeps


def _run(thrust: float | None, hub: float | None, **bvi: float) -> dict[str, Any]:
    return {"thrust_change": thrust, "hub_moment_change": hub, "bvi": bvi}


def test_block_metrics_give_the_cycle_to_cycle_spread() -> None:
    from offline_db_builder.loads.wake.solver import RECORD_FIELDS, FreeWakeResult

    zeros = np.zeros((4, 2))
    # eight revolutions, normal force k: blocks of four average 1.5 and 5.5
    recs = [{key: zeros + (k if key == "fn" else 0.0) for key in RECORD_FIELDS} for k in range(8)]
    res = FreeWakeResult(*(zeros for _ in range(11)), revolution_records=recs)

    def metric(r: FreeWakeResult) -> dict[str, float]:
        return {"level_db": float(np.mean(r.normal_force_n_per_m))}

    out = convergence.block_metrics(res, metric, block=4)
    assert out["bvi_blocks_db"] == {"level_db": [1.5, 5.5]}
    assert out["bvi_block_spread_db"] == {"level_db": 4.0}
    assert convergence.block_metrics(res, metric, block=5) == {}  # one block: no spread


def test_compare_runs_differences_and_flags() -> None:
    runs = {
        "base": _run(0.004, 0.009, peak=110.0, mean=100.0),
        "half_step": _run(0.002, 0.001, peak=110.9, mean=99.2),
        "double_wake_age": _run(0.012, 0.002, peak=111.5, mean=100.1),
    }
    rep = convergence.compare_runs(runs)
    d = rep["bvi_difference_db"]
    assert set(d) == {"half_step", "double_wake_age"}
    assert d["half_step"] == pytest.approx({"peak": 0.9, "mean": -0.8})
    assert d["double_wake_age"] == pytest.approx({"peak": 1.5, "mean": 0.1})
    assert rep["pass"]["loads"] == {"base": True, "half_step": True, "double_wake_age": False}
    assert rep["pass"]["bvi"] == {"half_step": True, "double_wake_age": False}
    assert rep["pass"]["all"] is False
    # all within the criteria → all pass; a missing load change (one revolution) fails
    runs["double_wake_age"] = _run(0.009, 0.002, peak=110.5, mean=100.1)
    assert convergence.compare_runs(runs)["pass"]["all"] is True
    runs["base"] = _run(None, 0.001, peak=110.0, mean=100.0)
    assert convergence.compare_runs(runs)["pass"]["loads"]["base"] is False
    # the criteria are strict: a change of exactly 1 dB or 1 % fails; the tolerances are parameters
    edge = {"base": _run(0.01, 0.0, peak=100.0), "half_step": _run(0.0, 0.0, peak=101.0)}
    flags = convergence.compare_runs(edge)["pass"]
    assert flags["loads"]["base"] is False and flags["bvi"]["half_step"] is False
    assert convergence.compare_runs(edge, bvi_tolerance_db=1.5, load_tolerance=0.02)["pass"]["all"] is True
    with pytest.raises(KeyError):
        convergence.compare_runs(runs, base="missing")


def _numbers(obj: Any) -> list[float]:
    if isinstance(obj, dict):
        return [x for v in obj.values() for x in _numbers(v)]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return []
    return [float(obj)]


@needs_hart2
def test_small_hart2_convergence_study() -> None:
    """The study at a setting below the reduced one (8 panels, ≤ 5 revolutions) to bound the test time.

    The criteria themselves are reported by ``pai-build validate convergence``, not asserted here.
    """
    base = replace(convergence.REDUCED["hart2"], n_r=8, max_revolutions=5)
    rep = convergence.run_study("hart2", base)
    assert rep["case"] == "hart2" and set(rep["runs"]) == set(convergence.RUN_NAMES)
    assert set(rep["bvi_difference_db"]) == {"half_step", "double_wake_age"}
    for name, run in rep["runs"].items():
        assert set(run["bvi"]) == {"carpet_max_db", "carpet_energy_mean_db"}, name
        assert run["revolutions"] >= 2 and run["thrust_change"] is not None and run["hub_moment_change"] is not None
        assert 90.0 < run["bvi"]["carpet_energy_mean_db"] <= run["bvi"]["carpet_max_db"] < 140.0
    assert rep["runs"]["half_step"]["wake_step_deg"] == 5.0
    assert rep["runs"]["double_wake_age"]["wake_revolutions"] == 2.0
    assert rep["runs"]["base"]["thrust_change"] < 0.05
    assert rep["runs"]["base"]["thrust_n"] == pytest.approx(3300.0, rel=0.05)
    nums = _numbers({k: v for k, v in rep.items() if k != "base_settings"})
    assert nums and all(math.isfinite(x) for x in nums)
    assert isinstance(rep["pass"]["all"], bool)
