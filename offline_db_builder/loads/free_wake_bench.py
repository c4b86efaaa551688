"""Benchmarks of the free-wake loads model (figures printed by ``pai-build bench --free-wake``, never
asserted).

- ``free_wake_rev_s``: wall time of one revolution of the time-marching wake (BO105-like rotor, μ = 0.15, 6°
  descent, default FreeWakeSettings: 5° markers, 0.5° load step, 4.5 revolutions of free wake followed by as
  many of prescribed far wake), median of the revolutions after the first (numba compilation excluded);
- ``free_wake_rev_s_by_wake_revolutions``: the same for free wakes of 1, 2 and 4 revolutions, each with a
  prescribed far wake as long (cost growth with wake length: the Biot–Savart sum is O(N_markers × N_segments));
- ``free_wake_hemisphere_s``: one complete free-wake hemisphere case on the 5° grid: trim → free-wake loads to
  periodic convergence → Farassat 1A hemisphere (acoustics defaults), with the split into loads and acoustics.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from offline_db_builder.loads.free_wake import FreeWakeSettings, free_wake_solution, rotor_model_from_tables
from offline_db_builder.loads.wake.solver import run_free_wake

__all__ = ["bench_free_wake_hemisphere_s", "bench_free_wake_rev_s", "run_free_wake_bench"]

_MU = 0.15
_GAMMA_DEG = -6.0


def _bo105_model(settings: FreeWakeSettings) -> Any:
    from offline_db_builder.vehicle import load_vehicle

    v = load_vehicle(None).to_dict()
    m = v["main_rotor"]
    omega_r = float(m["omega_rad_s"]) * float(m["radius_m"])
    weight = float(v["vehicle"]["mass_kg"]) * 9.80665
    return rotor_model_from_tables(
        m,
        speed_m_s=_MU * omega_r,
        alpha_shaft_rad=math.radians(3.0),
        thrust_n=weight,
        density_kg_m3=1.225,
        sound_speed_m_s=340.294,
        collective_rad=math.radians(8.0),
        settings=settings,
    )


def bench_free_wake_rev_s(
    settings: FreeWakeSettings | None = None, wake_lengths_rev: tuple[float, ...] = (1.0, 2.0, 4.0)
) -> dict[str, Any]:
    """Seconds per wake revolution, for the default wake length and as a function of wake length."""
    base = settings or FreeWakeSettings()

    def per_rev(st: FreeWakeSettings) -> tuple[float, int]:
        s = replace(st, min_revolutions=3, max_revolutions=3)
        res = run_free_wake(_bo105_model(s), s.solver_settings())
        return statistics.median(res.rev_times_s[1:]), res.n_markers

    rev_s, n_markers = per_rev(base)
    by_len = {}
    markers = {}
    for w in wake_lengths_rev:
        t, n = per_rev(replace(base, wake_revolutions=w))
        by_len[f"{w:g}"] = t
        markers[f"{w:g}"] = n
    return {
        "free_wake_rev_s": rev_s,
        "free_wake_markers": n_markers,
        "free_wake_rev_s_by_wake_revolutions": by_len,
        "free_wake_markers_by_wake_revolutions": markers,
    }


def bench_free_wake_hemisphere_s(settings: FreeWakeSettings | None = None) -> dict[str, Any]:
    """One 5°-grid free-wake hemisphere case of the BO105-like vehicle (μ = 0.15, γ = −6°), with its split."""
    from offline_db_builder.acoustics.hemisphere import compute_hemisphere
    from offline_db_builder.trim import trim_steady_flight
    from offline_db_builder.vehicle import load_vehicle

    vehicle = load_vehicle(None)
    m = vehicle.to_dict()["main_rotor"]
    speed = _MU * float(m["omega_rad_s"]) * float(m["radius_m"])
    t0 = time.perf_counter()
    trim = trim_steady_flight(vehicle, speed_m_s=speed, gamma_rad=math.radians(_GAMMA_DEG))
    t1 = time.perf_counter()
    loads, res = free_wake_solution(vehicle, trim, settings or FreeWakeSettings())
    t2 = time.perf_counter()
    compute_hemisphere(loads, resolution_deg=5.0)
    t3 = time.perf_counter()
    return {
        "free_wake_hemisphere_s": t3 - t0,
        "free_wake_case_trim_s": t1 - t0,
        "free_wake_case_loads_s": t2 - t1,
        "free_wake_case_acoustics_s": t3 - t2,
        "free_wake_case_revolutions": res.revolutions,
        "free_wake_case_converged": res.converged,
    }


def run_free_wake_bench(log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Both free-wake benchmarks (JSON-ready figures)."""
    out = bench_free_wake_rev_s()
    if log is not None:
        log(f"free wake: {out['free_wake_rev_s']:.2f} s per revolution")
    out.update(bench_free_wake_hemisphere_s())
    if log is not None:
        log(f"free wake hemisphere case: {out['free_wake_hemisphere_s']:.1f} s")
    return out
