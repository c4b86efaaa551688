"""Numerical convergence of the free-wake loads and of the BVI noise (issue 5, must-show item "Convergence").

``pai-build validate convergence [--full] [--json] [--case hart2|bo105] [--average-revolutions N]``

Criteria: thrust and hub moments change by less than 1 % between the last two revolutions, and the BVI-band
levels change by less than 1 dB when the azimuth step is halved and when the wake age is doubled. Three runs
of the free wake are made with the settings S of the case:

1. ``base``: S;
2. ``half_step``: S with ``wake_step_deg`` and ``load_step_deg`` halved (their ratio, hence the divisibility,
   is kept);
3. ``double_wake_age``: S with the wake age doubled: ``wake_revolutions`` (free) and ``far_wake_revolutions``
   (prescribed) both doubled.

For each run the report gives the converged flag, the revolutions, the relative thrust change between the last
two revolutions (``FreeWakeResult.thrust_history_n``), the hub-moment change relative to thrust × R
(``hub_moment_history_nm``, the measure the solver stops on) and the BVI metric:

* ``hart2``: the HART II BL point (``validation.hart2``), BVISPL (harmonics 6–40 of the blade-passing
  frequency) on the measured microphone carpet: its maximum and its energy mean over the carpet;
* ``bo105``: the BO105-like vehicle trimmed at μ = 0.15, γ = −6°, the 200 Hz–1 kHz band level energy-averaged
  over the sector of ``validation.bo105_gamma``.

With 8 or more averaged revolutions each run also gives ``bvi_blocks_db`` and ``bvi_block_spread_db``, the BVI
metrics of consecutive 4-revolution averages and their range (``block_metrics``): a wake that does not repeat
from one revolution to the next (the BO105 at γ = −6°) changes its averaged BVI level by more than the 1 dB
criterion with the number of revolutions averaged alone. The BVI metrics of runs 2 and 3 are differenced
against run 1 in dB. The pass/fail flags are reported only:
the command exits 0 either way, and 1 only when the HART II data are missing (``--case hart2``).

The reduced settings (default) are coarse (10° wake markers, 2° load step, 12 panels, one revolution of wake):
they show the trend in about a minute; ``--full`` starts from the ``FULL`` settings of the case's module.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from offline_db_builder.loads.free_wake import FreeWakeSettings
from offline_db_builder.loads.wake.solver import FreeWakeResult
from offline_db_builder.validation.settings_cli import add_settings_argument, apply_settings_overrides

__all__ = [
    "BVI_TOLERANCE_DB",
    "CASES",
    "LOAD_TOLERANCE",
    "REDUCED",
    "RUN_NAMES",
    "compare_runs",
    "energy_mean_db",
    "full_settings",
    "hub_moment_change",
    "main",
    "relative_change",
    "run_study",
    "study_settings",
]

Array = npt.NDArray[np.float64]

#: Largest relative change of thrust and hub moments between the last two revolutions. [-]
LOAD_TOLERANCE = 0.01
#: Largest change of a BVI level against the base run. [dB]
BVI_TOLERANCE_DB = 1.0
CASES = ("hart2", "bo105")
RUN_NAMES = ("base", "half_step", "double_wake_age")

_REDUCED_COMMON = FreeWakeSettings(
    wake_step_deg=10.0,
    load_step_deg=2.0,
    n_r=12,
    wake_revolutions=1.0,
    min_revolutions=3,
    max_revolutions=6,
    tolerance=LOAD_TOLERANCE,
)
#: Reduced base settings per case. The BO105 wake trim starts far from its thrust and needs more revolutions.
REDUCED: dict[str, FreeWakeSettings] = {
    "hart2": _REDUCED_COMMON,
    "bo105": dataclasses.replace(_REDUCED_COMMON, max_revolutions=12),
}


def full_settings(case: str) -> FreeWakeSettings:
    """The ``FULL`` settings of the case's validation module (``hart2.FULL`` or ``bo105_gamma.FULL``)."""
    if case == "hart2":
        from offline_db_builder.validation import hart2

        return hart2.FULL
    if case == "bo105":
        from offline_db_builder.validation import bo105_gamma

        return bo105_gamma.FULL
    raise ValueError(f"unknown case {case!r}; valid: {list(CASES)}")


# ------------------------------------------------------------------------------------------ pure report logic


def study_settings(base: FreeWakeSettings) -> dict[str, FreeWakeSettings]:
    """The three runs of the study.

    Parameters
    ----------
    base : FreeWakeSettings
        Settings S of the base run.

    Returns
    -------
    dict
        ``base`` (S), ``half_step`` (wake and load steps halved, so 360° / step and wake step / load step stay
        integers) and ``double_wake_age`` (``wake_revolutions`` and ``far_wake_revolutions`` × 2).
        ``FreeWakeSettings`` validates each.
    """
    return {
        "base": base,
        "half_step": dataclasses.replace(
            base, wake_step_deg=0.5 * base.wake_step_deg, load_step_deg=0.5 * base.load_step_deg
        ),
        "double_wake_age": dataclasses.replace(
            base,
            wake_revolutions=2.0 * base.wake_revolutions,
            far_wake_revolutions=2.0 * base.far_wake_revolutions_active,
        ),
    }


def relative_change(history: Sequence[float]) -> float | None:
    """|x[-1] − x[-2]| / |x[-1]| of a per-revolution history; None with fewer than two values or x[-1] = 0. [-]"""
    if len(history) < 2 or history[-1] == 0.0:
        return None
    return abs(float(history[-1]) - float(history[-2])) / abs(float(history[-1]))


def hub_moment_change(
    moments_nm: Sequence[tuple[float, float]], thrust_n: Sequence[float], radius_m: float
) -> float | None:
    """Change of the hub moments between the last two revolutions relative to thrust × R. [-]

    Parameters
    ----------
    moments_nm : sequence of (M_x, M_y)
        Revolution-averaged hub moments. [N m]
    thrust_n : sequence of float
        Revolution-averaged thrust, same revolutions. [N]
    radius_m : float
        Rotor radius. [m]

    Returns
    -------
    float or None
        max(|ΔM_x|, |ΔM_y|) / (|T_last| R), the measure of the solver's periodicity test; None with fewer than two
        revolutions or a zero reference.
    """
    if len(moments_nm) < 2 or not thrust_n:
        return None
    ref = abs(float(thrust_n[-1])) * radius_m
    if ref == 0.0:
        return None
    (mx1, my1), (mx0, my0) = moments_nm[-1], moments_nm[-2]
    return max(abs(float(mx1) - float(mx0)), abs(float(my1) - float(my0))) / ref


def energy_mean_db(levels_db: Array) -> float:
    """10 lg of the mean of 10^(L/10) over all entries (energy mean of levels). [dB]"""
    values = np.asarray(levels_db, dtype=float).ravel()
    return float(10.0 * np.log10(np.mean(10.0 ** (values / 10.0))))


def load_record(result: FreeWakeResult, radius_m: float) -> dict[str, Any]:
    """Convergence fields of one free-wake run (JSON-ready)."""
    return {
        "converged": bool(result.converged),
        "revolutions": int(result.revolutions),
        "thrust_n": float(result.thrust_n),
        "thrust_change": relative_change(result.thrust_history_n),
        "hub_moment_change": hub_moment_change(result.hub_moment_history_nm, result.thrust_history_n, radius_m),
        "wake_wall_time_s": float(result.wall_time_s),
    }


def _below(value: Any, limit: float) -> bool:
    return value is not None and math.isfinite(float(value)) and abs(float(value)) < limit


def compare_runs(
    runs: Mapping[str, Mapping[str, Any]],
    *,
    base: str = "base",
    load_tolerance: float = LOAD_TOLERANCE,
    bvi_tolerance_db: float = BVI_TOLERANCE_DB,
) -> dict[str, Any]:
    """Differences of the BVI metrics against the base run and the pass/fail flags of the criteria.

    Parameters
    ----------
    runs : mapping name → run record
        Each record holds ``thrust_change`` and ``hub_moment_change`` (relative, or None) and ``bvi``, a mapping
        metric name → level [dB]; the base run must hold every metric of the others.
    base : str
        Name of the reference run.
    load_tolerance : float
        Criterion on the relative load changes between the last two revolutions (strictly below). [-]
    bvi_tolerance_db : float
        Criterion on |ΔL| of every BVI metric against the base run (strictly below). [dB]

    Returns
    -------
    dict
        ``bvi_difference_db``: {run: {metric: L_run − L_base}} for the runs other than the base;
        ``pass``: ``loads`` {run: bool} (thrust and hub moments both within the tolerance; a missing change
        fails), ``bvi`` {run: bool}, and ``all`` (every flag).
    """
    if base not in runs:
        raise KeyError(f"base run {base!r} not among {sorted(runs)}")
    ref = runs[base]["bvi"]
    diff: dict[str, dict[str, float]] = {}
    for name, rec in runs.items():
        if name == base:
            continue
        diff[name] = {k: float(v) - float(ref[k]) for k, v in rec["bvi"].items()}
    loads_ok = {
        name: _below(rec.get("thrust_change"), load_tolerance) and _below(rec.get("hub_moment_change"), load_tolerance)
        for name, rec in runs.items()
    }
    bvi_ok = {name: bool(d) and all(_below(v, bvi_tolerance_db) for v in d.values()) for name, d in diff.items()}
    return {
        "bvi_difference_db": diff,
        "pass": {"loads": loads_ok, "bvi": bvi_ok, "all": all(loads_ok.values()) and all(bvi_ok.values())},
    }


# ------------------------------------------------------------------------------------------------------ cases

#: A case runs one set of settings and returns (load record, BVI metrics [dB]).
CaseRunner = Callable[[FreeWakeSettings], tuple[dict[str, Any], dict[str, float]]]

#: Revolutions per block of the cycle-to-cycle spread (``bvi_blocks_db``).
BLOCK_REVOLUTIONS = 4


def block_metrics(
    result: FreeWakeResult, metrics: Callable[[FreeWakeResult], dict[str, float]], block: int = BLOCK_REVOLUTIONS
) -> dict[str, Any]:
    """The BVI metrics of consecutive ``block``-revolution averages of a run (cycle-to-cycle variation).

    Returns
    -------
    dict
        ``bvi_blocks_db`` {metric: [level of each block]} and ``bvi_block_spread_db`` {metric: max − min} when the
        run averaged at least two blocks (``average_revolutions`` ≥ 2 ``block``), else an empty dict.
    """
    from offline_db_builder.loads.wake.solver import block_averaged_results

    blocks = block_averaged_results(result, block)
    if len(blocks) < 2:
        return {}
    levels = [metrics(b) for b in blocks]
    per = {k: [float(lv[k]) for lv in levels] for k in levels[0]}
    return {"bvi_blocks_db": per, "bvi_block_spread_db": {k: max(v) - min(v) for k, v in per.items()}}


def _hart2_runner() -> CaseRunner:
    """HART II BL point; reads the measured carpet once (raises HartDataError without the data)."""
    from offline_db_builder.loads.free_wake import to_blade_loads
    from offline_db_builder.loads.wake.solver import run_free_wake
    from offline_db_builder.validation import hart2
    from offline_db_builder.validation.hart2_data import read_carpet

    tables = hart2.load_hart2_tables()
    carpet = read_carpet("bl")
    points = hart2.microphones_hub(
        carpet.x_m, carpet.y_m, carpet.below_hub_m, math.radians(float(tables["hart2"]["shaft_angle_geometric_deg"]))
    )
    shaft = math.radians(float(tables["main_rotor"]["shaft_tilt_forward_deg"]))

    def run(settings: FreeWakeSettings) -> tuple[dict[str, Any], dict[str, float]]:
        model = hart2.hart2_model(settings, tables)
        result = run_free_wake(model, settings.solver_settings())

        def metrics(res: FreeWakeResult) -> dict[str, float]:
            loads = to_blade_loads(res, model, tables["main_rotor"], shaft_tilt_forward_rad=shaft)
            levels = hart2.bvispl_carpet(loads, points)
            return {"carpet_max_db": float(np.max(levels)), "carpet_energy_mean_db": energy_mean_db(levels)}

        return {**load_record(result, model.radius_m), **block_metrics(result, metrics)}, metrics(result)

    return run


def _bo105_runner(mu: float = 0.15, gamma_deg: float = -6.0) -> CaseRunner:
    """BO105-like vehicle at (μ, γ), trimmed once; BVI-band level in the sector of ``bo105_gamma``."""
    from offline_db_builder.acoustics import observers
    from offline_db_builder.acoustics.hemisphere import AcousticSettings, compute_levels_at_points
    from offline_db_builder.loads.free_wake import free_wake_model, free_wake_solution, to_blade_loads
    from offline_db_builder.trim import trim_steady_flight
    from offline_db_builder.validation import bo105_gamma
    from offline_db_builder.vehicle import load_vehicle

    vehicle = load_vehicle(None)
    m = vehicle.to_dict()["main_rotor"]
    radius = float(m["radius_m"])
    speed = mu * float(m["omega_rad_s"]) * radius
    trim = trim_steady_flight(vehicle, speed_m_s=speed, gamma_rad=math.radians(gamma_deg))
    pts_body = observers.sphere_points_body(150.0, bo105_gamma.SECTOR_AZIMUTH_DEG, bo105_gamma.SECTOR_ELEVATION_DEG)

    def run(settings: FreeWakeSettings) -> tuple[dict[str, Any], dict[str, float]]:
        loads, result = free_wake_solution(vehicle, trim, settings)
        pts_hub = observers.body_to_hub(pts_body, loads.shaft_tilt_forward_rad)
        model = free_wake_model(vehicle, trim, settings)

        def metrics(res: FreeWakeResult) -> dict[str, float]:
            blade = to_blade_loads(res, model, m, shaft_tilt_forward_rad=loads.shaft_tilt_forward_rad)
            lv = compute_levels_at_points(blade, pts_hub, settings=AcousticSettings(source_model="compact"))
            return {"bvi_band_db": bo105_gamma.bvi_band_level_db(lv.center_hz, lv.spl_db)}

        return {**load_record(result, radius), **block_metrics(result, metrics)}, metrics(result)

    return run


def run_study(case: str, settings: FreeWakeSettings | None = None) -> dict[str, Any]:
    """Run the three free-wake runs of one case and compare them (JSON-ready report).

    Parameters
    ----------
    case : {"hart2", "bo105"}
    settings : FreeWakeSettings, optional
        Base settings S (default ``REDUCED[case]``).

    Returns
    -------
    dict
        ``case``, ``criteria``, ``base_settings``, ``runs`` {name: load record + step sizes, ``bvi`` metrics and
        ``wall_time_s``}, ``bvi_difference_db``, ``pass`` (see :func:`compare_runs`) and ``wall_time_s``.

    Raises
    ------
    HartDataError
        ``case = "hart2"`` without the HART II data.
    """
    if case not in CASES:
        raise ValueError(f"unknown case {case!r}; valid: {list(CASES)}")
    base = settings if settings is not None else REDUCED[case]
    t_start = time.perf_counter()
    runner = _hart2_runner() if case == "hart2" else _bo105_runner()
    runs: dict[str, dict[str, Any]] = {}
    for name, s in study_settings(base).items():
        t0 = time.perf_counter()
        record, bvi = runner(s)
        runs[name] = {
            "wake_step_deg": s.wake_step_deg,
            "load_step_deg": s.load_step_deg,
            "wake_revolutions": s.wake_revolutions,
            **record,
            "bvi": bvi,
            "wall_time_s": time.perf_counter() - t0,
        }
    return {
        "case": case,
        "criteria": {"load_change_below": LOAD_TOLERANCE, "bvi_change_below_db": BVI_TOLERANCE_DB},
        "base_settings": dataclasses.asdict(base),
        "runs": runs,
        **compare_runs(runs),
        "wall_time_s": time.perf_counter() - t_start,
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``pai-build validate convergence``: prints the report; 0, or 1 without the HART II data."""
    from offline_db_builder.validation.hart2_data import HartDataError, hart2_dir

    p = argparse.ArgumentParser(prog="pai-build validate convergence", description=__doc__.splitlines()[0])
    p.add_argument("--full", action="store_true", help="start from the FULL settings of the case (slow)")
    p.add_argument("--json", action="store_true", help="print the report as one-line JSON")
    p.add_argument("--case", choices=CASES, default="hart2", help="HART II BL point or BO105 at μ 0.15, γ −6°")
    p.add_argument(
        "--average-revolutions", type=int, default=None, metavar="N",
        help="revolutions of the rotor-synchronous average (≥ 8 adds the spread over 4-revolution blocks)",
    )
    add_settings_argument(p)
    args = p.parse_args(list(argv) if argv is not None else None)
    if args.case == "hart2" and not hart2_dir().is_dir():
        print(f"HART II data not found in {hart2_dir()} (set PAI_VALIDATION_DIR)", file=sys.stderr)
        return 1
    base = full_settings(args.case) if args.full else REDUCED[args.case]
    try:
        if args.average_revolutions is not None:
            base = dataclasses.replace(base, average_revolutions=args.average_revolutions)
    except ValueError as exc:
        p.error(str(exc))
    base = apply_settings_overrides(p, base, args)
    try:
        rep = run_study(args.case, base)
    except HartDataError as exc:
        print(str(exc), file=sys.stderr)
        return 1
    print(json.dumps(rep) if args.json else json.dumps(rep, indent=2))
    return 0
