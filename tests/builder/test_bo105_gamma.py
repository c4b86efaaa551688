"""BO105-like γ sweep of the BVI band (issue 5): band summation and a coarse end-to-end run (full: CLI)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from offline_db_builder.loads.free_wake import FreeWakeSettings
from offline_db_builder.validation import bo105_gamma


def test_bvi_band_is_the_energy_sum_of_the_200_hz_to_1_khz_bands_averaged_over_observers() -> None:
    centres = np.array([160.0, 200.0, 250.0, 315.0, 400.0, 500.0, 630.0, 800.0, 1000.0, 1250.0])
    spl = np.full((2, centres.size), -100.0)
    spl[0, 1:9] = 60.0  # 8 bands of 60 dB inside the band: 60 + 10 lg 8
    spl[1, [0, 9]] = 90.0  # outside the band: does not count
    got = bo105_gamma.bvi_band_level_db(centres, spl)
    expected = 10.0 * math.log10((8 * 1e6 + 8 * 1e-10) / 2.0)
    assert got == pytest.approx(expected, abs=1e-6)


def test_coarse_gamma_sweep_reports_levels_and_logs_each_case() -> None:
    coarse = FreeWakeSettings(wake_step_deg=15.0, load_step_deg=3.0, n_r=10, wake_revolutions=1.0,
                              min_revolutions=2, max_revolutions=5, tolerance=0.05)
    lines: list[str] = []
    rep = bo105_gamma.run_gamma_sweep([0.0, -6.0], coarse, log=lines.append)
    assert [c["gamma_deg"] for c in rep["cases"]] == [0.0, -6.0]
    assert len(lines) == 2 and lines[1].startswith("[2/2] γ = -6.0°")
    for c in rep["cases"]:
        assert math.isfinite(c["bvi_band_db"]) and 40.0 < c["bvi_band_db"] < 130.0
        # interface key: the wake's change over the last revolution (m, ≥ 0; not periodic yet after 2–5)
        assert math.isfinite(c["wake_periodicity_rms_m"]) and c["wake_periodicity_rms_m"] > 0.0
    # descent tilts the tip-path plane back: α_TPP grows by about the change of flight-path angle
    a0, a6 = (c["alpha_tpp_deg"] for c in rep["cases"])
    assert 4.0 < a6 - a0 < 8.0
    assert rep["gamma_of_maximum_deg"] in (0.0, -6.0)
    assert rep["delta_minus6_vs_level_db"] == pytest.approx(
        rep["cases"][1]["bvi_band_db"] - rep["cases"][0]["bvi_band_db"])


def test_coarse_sweep_descent_brings_the_older_vortices_up_to_the_disk() -> None:
    """The free stream through the disk differs by V (sin α_TPP,−6 − sin α_TPP,0) ≈ 32.7 m/s × (sin 3.8° +
    sin 2.2°) = 3.4 m/s between γ = −6° and level flight; over wake ages 180°–360° (0.07–0.14 s at 44.4 rad/s)
    that lifts the vortices by 0.24–0.48 m, 0.9–1.8 chords (kinematics of the skewed wake, Leishman 2006 §13.9).
    The advancing-side crossings of that age band must show it."""
    coarse = FreeWakeSettings(wake_step_deg=15.0, load_step_deg=3.0, n_r=10, wake_revolutions=1.0,
                              min_revolutions=2, max_revolutions=5, tolerance=0.05)
    rep = bo105_gamma.run_gamma_sweep([0.0, -6.0], coarse)
    bands = [c["advancing_miss_by_age"] for c in rep["cases"]]
    for b in bands:
        assert [x["age_deg"] for x in b] == [[0.0, 180.0], [180.0, 360.0], [360.0, 720.0]]
        assert b[1]["crossings"] > 5
    lift = bands[1][1]["median_miss_chords"] - bands[0][1]["median_miss_chords"]
    assert 0.5 < lift < 2.5


def test_sweep_reports_the_spread_of_four_revolution_blocks_with_a_long_average() -> None:
    # eight averaged revolutions: two blocks, their levels bracket the level of the whole average (the energy
    # of the average of two signals is at most the mean energy of the two)
    coarse = FreeWakeSettings(wake_step_deg=15.0, load_step_deg=3.0, n_r=10, wake_revolutions=1.0,
                              min_revolutions=2, max_revolutions=5, tolerance=0.05, average_revolutions=8)
    case = bo105_gamma.run_gamma_sweep([-6.0], coarse)["cases"][0]
    assert case["averaged_revolutions"] == 8 and len(case["bvi_blocks_db"]) == 2
    lo, hi = sorted(case["bvi_blocks_db"])
    assert case["bvi_block_spread_db"] == pytest.approx(hi - lo)
    mean_energy_db = 10.0 * math.log10(0.5 * (10.0 ** (lo / 10.0) + 10.0 ** (hi / 10.0)))
    assert case["bvi_band_db"] <= mean_energy_db + 1e-9
    # the single revolutions and their energy mean: the synchronous average keeps only the part that repeats,
    # so its band cannot exceed the energy mean (Σ|mean p_k|² ≤ mean Σ|p_k|² per band), nor a block's average
    # exceed the energy mean of its revolutions
    single = case["bvi_single_revolutions_db"]
    assert len(single) == 8 and all(math.isfinite(x) for x in single)
    assert case["bvi_energy_mean_db"] == pytest.approx(10.0 * math.log10(np.mean(10.0 ** (np.array(single) / 10.0))))
    assert case["bvi_band_db"] <= case["bvi_energy_mean_db"] + 1e-9
    assert max(case["bvi_blocks_db"]) <= 10.0 * math.log10(np.max([
        np.mean(10.0 ** (np.array(single[i:i + 4]) / 10.0)) for i in (0, 4)])) + 1e-9
    with pytest.raises(SystemExit):
        bo105_gamma.main(["--average-revolutions", "0"])


def test_set_overrides_are_parsed_validated_and_reach_the_settings(capsys: pytest.CaptureFixture[str]) -> None:
    from offline_db_builder.loads.free_wake import FreeWakeSettings, FreeWakeSettingsError
    from offline_db_builder.validation.settings_cli import parse_overrides

    got = parse_overrides(["periodic_relaxation=0.5", "collocation=weissinger", "elastic=false", "cn_max=null"])
    assert got == {"periodic_relaxation": 0.5, "collocation": "weissinger", "elastic": False, "cn_max": None}
    st = FreeWakeSettings().with_overrides(got)
    assert (st.periodic_relaxation, st.collocation, st.elastic, st.cn_max) == (0.5, "weissinger", False, None)
    with pytest.raises(FreeWakeSettingsError, match="KEY=VALUE"):
        parse_overrides(["periodic_relaxation"])
    with pytest.raises(FreeWakeSettingsError, match="unknown"):
        FreeWakeSettings().with_overrides({"wake_step": 5.0})
    # on the command line a bad override is one usage error, before any computation
    for bad, msg in ((["--set", "n_r=2"], "n_r"), (["--set", "no_such=1"], "unknown"), (["--set", "x"], "KEY=VALUE")):
        with pytest.raises(SystemExit) as exc:
            bo105_gamma.main(bad)
        assert exc.value.code == 2 and msg in capsys.readouterr().err
    from offline_db_builder.validation import convergence, hart2

    for run in (hart2.main, lambda a: convergence.main(["--case", "bo105", *a])):
        with pytest.raises(SystemExit) as exc:
            run(["--set", "periodic_relaxation=2"])
        assert exc.value.code == 2 and "periodic_relaxation" in capsys.readouterr().err
