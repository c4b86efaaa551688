"""BVI-band sweep over the flight-path angle for the BO105-like vehicle (issue 5, second must-show item).

``pai-build validate bo105_gamma [--full] [--json] [--gammas -12,-9,-6,-3,0] [--average-revolutions N]
[--set KEY=VALUE ...]``

At μ = 0.15 the vehicle is trimmed in steady flight for each γ (``trim.trim_steady_flight``), the free-wake
loads
are computed (``loads.free_wake``) and the Farassat 1A levels
(``acoustics.hemisphere.compute_levels_at_points``,
compact sources) on the 150 m sphere in the sector below the advancing side and ahead (hemisphere azimuth
0°–90°
from the nose towards starboard, elevation 15°–60° down). The BVI-band level is the energy sum of the
one-third-octave bands 200 Hz–1 kHz (≈ 7–35 × BPF), energy-averaged over the sector.

Each case also reports ``advancing_miss_by_age``: the tip vortices crossing the blades on the advancing side
(ψ = 20°–120°, r ≥ 0.5 R) in the last revolution, per wake-age band (0–180°, 180–360°, 360–720°), with their
count, median miss distance h/c (vortex above the blade > 0) and the count within half a chord
(``loads.wake.miss_distance``). It shows which vortices a descent brings to the disk.

``bvi_band_by_region_db`` splits the band by where on the disk the impulsive loading is: for each region of
``loads.source_regions.SOURCE_REGIONS`` (advancing_inboard ψ 20–70°, r < 0.8 R; advancing_mid ψ 20–70°,
0.8–0.9 R; advancing_tip ψ 20–120°, r ≥ 0.9 R; lateral ψ 70–120°, r < 0.9 R; front_and_retreating, the rest)
the band level with the loads' harmonics above 12/rev kept only there.

``wake_periodicity_rms_m`` is the last revolution's RMS change of the tip-vortex markers from the same azimuth
one revolution before (``FreeWakeResult.wake_periodicity_rms_m``; zero for a periodic wake).

With 2 or more averaged revolutions each case reports ``bvi_single_revolutions_db``, the band of each averaged
revolution alone, and ``bvi_energy_mean_db``, their energy mean: the level a one-third-octave analyser
integrates over many revolutions, aperiodic part included, while ``bvi_band_db`` (the band of the
rotor-synchronous average, the metric of the HART II carpets) keeps only the part that repeats.

With 8 or more averaged revolutions each case also reports ``bvi_blocks_db`` (the band of consecutive
4-revolution averages) and ``bvi_block_spread_db`` (their range): the cycle-to-cycle variation of the wake,
against which differences between cases and runs have to be read.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from offline_db_builder.loads.free_wake import FreeWakeSettings, free_wake_model, free_wake_solution, to_blade_loads
from offline_db_builder.loads.source_regions import SOURCE_REGIONS, loads_impulsive_only_in
from offline_db_builder.loads.wake.miss_distance import advancing_miss_by_age, tip_vortex_crossings
from offline_db_builder.loads.wake.solver import FreeWakeResult, block_averaged_results
from offline_db_builder.validation.convergence import block_metrics
from offline_db_builder.validation.settings_cli import add_settings_argument, apply_settings_overrides

__all__ = ["SECTOR_AZIMUTH_DEG", "SECTOR_ELEVATION_DEG", "bvi_band_level_db", "main", "run_gamma_sweep"]

SECTOR_AZIMUTH_DEG = np.arange(0.0, 91.0, 15.0)
SECTOR_ELEVATION_DEG = np.arange(15.0, 61.0, 15.0)
BAND_LO_HZ, BAND_HI_HZ = 200.0, 1000.0

REDUCED = FreeWakeSettings(wake_step_deg=10.0, load_step_deg=1.0, n_r=16, wake_revolutions=1.5,
                           min_revolutions=4, max_revolutions=10, tolerance=0.02)
#: The reported version: the default free wake with a 24-revolution rotor-synchronous average. Level flight
#: does not repeat from one revolution to the next (4-revolution blocks of one run span 77.5–87.5 dB with the
#: prescribed far wake and the vectorised kernel, 20 Dec 2026; the single loud revolutions have their
#: steepest loading change on the tip panel at ψ = 65–75°); 24 revolutions bring it within about ±1 dB of its
#: running mean. With the prescribed far wake γ = −6° is nearly periodic (blocks 86.2–88.2 dB; without it
#: they spanned 81.7–88.3 dB).
FULL = FreeWakeSettings(average_revolutions=24)


def bvi_band_level_db(center_hz: np.ndarray, spl_db: np.ndarray) -> float:
    """Energy sum of the bands with centres in [200 Hz, 1 kHz], energy-averaged over the observers. [dB]"""
    sel = (center_hz >= BAND_LO_HZ * 0.99) & (center_hz <= BAND_HI_HZ * 1.01)
    e = np.sum(10.0 ** (spl_db[:, sel] / 10.0), axis=1)
    return float(10.0 * np.log10(np.mean(e)))


def _band_of_result(
    result: FreeWakeResult, *, model: Any, rotor: Any, shaft_rad: float, points_hub: np.ndarray, acoustic: Any
) -> dict[str, float]:
    """BVI-band level of a solver record (for the block averages of ``convergence.block_metrics``). [dB]"""
    from offline_db_builder.acoustics.hemisphere import compute_levels_at_points

    blade = to_blade_loads(result, model, rotor, shaft_tilt_forward_rad=shaft_rad)
    lv = compute_levels_at_points(blade, points_hub, settings=acoustic)
    return {"bvi_band_db": bvi_band_level_db(lv.center_hz, lv.spl_db)}


def run_gamma_sweep(
    gammas_deg: Sequence[float],
    settings: FreeWakeSettings,
    mu: float = 0.15,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Trim, free-wake loads and sector BVI-band level for each γ (JSON-ready report); ``log`` gets a line per
    finished case."""
    from offline_db_builder.acoustics import observers
    from offline_db_builder.acoustics.hemisphere import AcousticSettings, compute_levels_at_points
    from offline_db_builder.trim import trim_steady_flight
    from offline_db_builder.vehicle import load_vehicle

    vehicle = load_vehicle(None)
    m = vehicle.to_dict()["main_rotor"]
    speed = mu * float(m["omega_rad_s"]) * float(m["radius_m"])
    pts_body = observers.sphere_points_body(150.0, SECTOR_AZIMUTH_DEG, SECTOR_ELEVATION_DEG)
    rows: list[dict[str, Any]] = []
    for g in gammas_deg:
        t0 = time.perf_counter()
        trim = trim_steady_flight(vehicle, speed_m_s=speed, gamma_rad=math.radians(g))
        loads, res = free_wake_solution(vehicle, trim, settings, record_markers=True)
        assert res.tip_marker_history is not None
        crossings = tip_vortex_crossings(
            res.tip_marker_history,
            math.radians(settings.wake_step_deg),
            res.psi_rad,
            res.r_m,
            res.z_m,
            float(m["radius_m"]),
            first_age_index=max(1, round(settings.near_wake_deg / settings.wake_step_deg)),
        )
        pts_hub = observers.body_to_hub(pts_body, loads.shaft_tilt_forward_rad)
        acoustic = AcousticSettings(source_model="compact")
        lv = compute_levels_at_points(loads, pts_hub, settings=acoustic)
        by_region = {}
        for name, (psi_win, r_win) in SOURCE_REGIONS.items():
            lr = compute_levels_at_points(loads_impulsive_only_in(loads, psi_win, r_win), pts_hub, settings=acoustic)
            by_region[name] = bvi_band_level_db(lr.center_hz, lr.spl_db)
        band = functools.partial(
            _band_of_result, model=free_wake_model(vehicle, trim, settings), rotor=m,
            shaft_rad=loads.shaft_tilt_forward_rad, points_hub=pts_hub, acoustic=acoustic,
        )
        spread = {k: v["bvi_band_db"] for k, v in block_metrics(res, band).items()}
        single: dict[str, Any] = {}
        if res.averaged_revolutions >= 2:
            per_rev = [band(r)["bvi_band_db"] for r in block_averaged_results(res, 1)]
            single = {
                "bvi_single_revolutions_db": per_rev,
                "bvi_energy_mean_db": float(10.0 * np.log10(np.mean(10.0 ** (np.asarray(per_rev) / 10.0)))),
            }
        td = trim.as_dict()
        rows.append({
            "gamma_deg": float(g),
            "alpha_tpp_deg": td.get("alpha_tpp_deg"),
            "ct": td.get("ct"),
            "bvi_band_db": bvi_band_level_db(lv.center_hz, lv.spl_db),
            "oaspl_db": float(10.0 * np.log10(np.mean(10.0 ** (lv.oaspl_db / 10.0)))),
            "tip_zigzag_rms_chords": res.tip_zigzag_rms_m / float(m["chord_m"]),
            "wake_periodicity_rms_m": res.wake_periodicity_rms_m[-1] if res.wake_periodicity_rms_m else None,
            "advancing_miss_by_age": advancing_miss_by_age(crossings, float(m["chord_m"])),
            "bvi_band_by_region_db": by_region,
            "converged": res.converged,
            "revolutions": res.revolutions,
            "averaged_revolutions": res.averaged_revolutions,
            **spread,
            **single,
            "wall_time_s": time.perf_counter() - t0,
        })
        if log is not None:
            r = rows[-1]
            log(f"[{len(rows)}/{len(gammas_deg)}] γ = {g:+.1f}°: BVI band {r['bvi_band_db']:.1f} dB, "
                f"{r['revolutions']} revolutions{'' if r['converged'] else ' (not converged)'}, "
                f"{r['wall_time_s']:.0f} s")
    levels: dict[float, float] = {float(r["gamma_deg"]): float(r["bvi_band_db"]) for r in rows}
    best = max(levels, key=lambda k: levels[k])
    out: dict[str, Any] = {"mu": mu, "cases": rows, "gamma_of_maximum_deg": best}
    if -6.0 in levels and 0.0 in levels:
        out["delta_minus6_vs_level_db"] = levels[-6.0] - levels[0.0]
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``pai-build validate bo105_gamma``."""
    p = argparse.ArgumentParser(prog="pai-build validate bo105_gamma", description=__doc__.splitlines()[0])
    p.add_argument("--full", action="store_true")
    p.add_argument("--json", action="store_true")
    p.add_argument("--gammas", default="0,-3,-6,-9,-12", help="comma-separated flight-path angles [deg]")
    p.add_argument("--average-revolutions", type=int, default=None, metavar="N",
                   help="revolutions of the rotor-synchronous average of the loads (default: the settings')")
    add_settings_argument(p)
    args = p.parse_args(list(argv) if argv is not None else None)
    gammas = [float(x) for x in args.gammas.split(",") if x.strip()]
    settings = FULL if args.full else REDUCED
    if args.average_revolutions is not None:
        try:
            settings = dataclasses.replace(settings, average_revolutions=args.average_revolutions)
        except ValueError as exc:
            p.error(str(exc))
    settings = apply_settings_overrides(p, settings, args)
    rep = run_gamma_sweep(gammas, settings, log=lambda m: print(m, file=sys.stderr, flush=True))
    print(json.dumps(rep) if args.json else json.dumps(rep, indent=2))
    return 0
