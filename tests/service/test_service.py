"""Service wiring with a fake pipeline (no network): newest state wins, priority, staleness, hot reload.

The fake pipeline is a test double beside the real ``pai_service.pipeline.Pipeline`` (exercised in
``tests/integration``); it records what the service asks of it so the lifecycle rules can be checked exactly.
"""

from __future__ import annotations

import asyncio
import json
import os
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pai_service.api.view import point_source_footprint
from pai_service.service import Service
from pai_service.settings import load_settings
from pai_service.state import FlightState


@dataclass
class FakeResult:
    indicator: dict[str, Any]
    alert: dict[str, Any]
    alert_changed: bool


class FakePipeline:
    """Indicator = a function of the state; alert "caution" when roll > 0.2 rad; can be slowed down."""

    def __init__(self, settings: Any, database: dict[str, Any]) -> None:
        self.database = database
        self.updates: list[FlightState] = []
        self.no_data_calls: list[float | None] = []
        self.level = "none"
        self.delay_s = 0.0
        self.fail_next = False

    def _alert(self, level: str, t: float | None) -> tuple[dict[str, Any], bool]:
        changed = level != self.level
        self.level = level
        return {"level": level, "message": level, "source_time_s": t}, changed

    def update(self, state: FlightState) -> FakeResult:
        if self.delay_s:
            time.sleep(self.delay_s)
        if self.fail_next:
            self.fail_next = False
            raise RuntimeError("synthetic failure")
        self.updates.append(state)
        alert, changed = self._alert("caution" if state.roll_rad > 0.2 else "none", state.source_time_s)
        ind = {
            "state": "ok",
            "source_time_s": state.source_time_s,
            "source_noise_index_db": 10.0 * state.roll_rad,
            "la_under_dba": 70.0,
            "db_version": self.database["version"],
        }
        return FakeResult(ind, alert, changed)

    def no_data(self, source_time_s: float | None) -> FakeResult:
        self.no_data_calls.append(source_time_s)
        alert, changed = self._alert("no_data", source_time_s)
        return FakeResult({"state": "no_data", "source_time_s": source_time_s}, alert, changed)

    def swap_database(self, database: dict[str, Any]) -> None:
        if database.get("vehicle") != self.database.get("vehicle"):
            raise ValueError(f"vehicle {database.get('vehicle')!r} != {self.database.get('vehicle')!r}")
        self.database = database

    def footprint(self, metric: str) -> Any:
        if not self.updates:
            raise LookupError("no update yet")
        return point_source_footprint(metric, source_time_s=self.updates[-1].source_time_s)

    def hemisphere(self, approach: str) -> dict[str, Any]:
        return {"approach": approach, "spl_db": np.zeros((2, 2))}

    def receptors(self) -> list[dict[str, Any]]:
        return []

    def status(self) -> dict[str, Any]:
        return {"updates": len(self.updates)}


def _json_loader(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text())  # a bad file raises ValueError: refused


def make_state(t: float, source: str = "mavlink", roll: float = 0.0) -> FlightState:
    return FlightState(
        source_time_s=t,
        source=source,
        latitude_deg=48.0,
        longitude_deg=11.0,
        altitude_msl_m=500.0,
        velocity_ned_m_s=np.array([30.0, 0.0, 0.0]),
        roll_rad=roll,
        pitch_rad=0.0,
        yaw_rad=0.0,
    )


class Running:
    """A Service running on its own loop in a background thread."""

    def __init__(self, service: Service) -> None:
        self.service = service
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()
        assert service.wait_started(10.0), f"service did not start: {self.error!r}"

    def _run(self) -> None:
        try:
            asyncio.run(self.service.run(install_signal_handlers=False))
        except BaseException as exc:  # noqa: BLE001 - surfaced to the test
            self.error = exc
            self.service._started.set()

    def stop(self) -> float:
        t0 = time.monotonic()
        self.service.request_stop()
        self.thread.join(5.0)
        assert not self.thread.is_alive()
        return time.monotonic() - t0


def wait_for(cond: Any, timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.01)
    return bool(cond())


@pytest.fixture()
def service_env(tmp_path: Path) -> Any:
    db = tmp_path / "db.json"
    db.write_text(json.dumps({"vehicle": "bo105", "version": 1}))
    settings = load_settings(
        None,
        {
            "database": str(db),
            "zenoh.enabled": False,
            "http.enabled": False,
            "mavlink.url": None,
            "estimation.stale_after_s": 0.3,
            "database_poll_s": 0.05,
        },
    )
    pipelines: list[FakePipeline] = []

    def factory(s: Any, d: dict[str, Any]) -> FakePipeline:
        p = FakePipeline(s, d)
        pipelines.append(p)
        return p

    service = Service(settings, pipeline_factory=factory, database_loader=_json_loader)
    running = Running(service)
    assert running.error is None, running.error
    yield service, pipelines[0], db
    running.stop()


def test_starts_with_no_data_then_updates_and_recovers_after_staleness(service_env: Any) -> None:
    service, pipe, _ = service_env
    assert service.indicator()["state"] == "no_data"
    assert pipe.no_data_calls == [None]
    service.offer(make_state(1.0))
    assert wait_for(lambda: service.indicator()["state"] == "ok")
    assert service.indicator()["source_time_s"] == 1.0
    assert service.status()["input_fresh"] is True
    # silence longer than stale_after_s: "no data" with the last source time, never the old value as fresh
    assert wait_for(lambda: service.status()["updates"]["stale_events"] == 1, 2.0)
    # until the watchdog's Pipeline.no_data result is stored, indicator()'s safety net already reports "no_data"
    # (flag stale_input); then the computed no-data indicator replaces it
    assert wait_for(lambda: service.indicator()["state"] == "no_data", 2.0)
    assert service.indicator()["alert"]["level"] == "no_data"
    assert wait_for(lambda: len(pipe.no_data_calls) >= 2, 2.0)
    assert wait_for(lambda: "stale_input" not in service.indicator().get("flags", []), 2.0)
    assert service.indicator()["state"] == "no_data"
    assert service.status()["healthy"] is False
    service.offer(make_state(2.0))
    assert wait_for(lambda: service.indicator()["state"] == "ok")
    assert service.indicator()["source_time_s"] == 2.0


def test_newest_state_wins_when_computation_falls_behind(service_env: Any) -> None:
    service, pipe, _ = service_env
    pipe.delay_s = 0.1
    for k in range(10):
        service.offer(make_state(10.0 + k))
    assert wait_for(lambda: service.indicator().get("source_time_s") == 19.0, 3.0)
    computed = [s.source_time_s for s in pipe.updates]
    assert computed[-1] == 19.0
    assert len(computed) < 10  # intermediate states were skipped...
    dropped = service.status()["updates"]["dropped_updates"]
    assert dropped == 10 - len(computed)  # ...and counted


def test_mavlink_has_priority_over_zenoh_while_fresh(service_env: Any) -> None:
    service, pipe, _ = service_env
    service.offer(make_state(1.0, "mavlink"))
    assert wait_for(lambda: service.indicator().get("source_time_s") == 1.0)
    service.offer(make_state(500.0, "zenoh"))
    time.sleep(0.1)
    assert service.indicator()["source_time_s"] == 1.0
    assert service.status()["updates"]["dropped_lower_priority"] == 1
    # once MAVLink is stale, Zenoh takes over
    time.sleep(0.35)
    service.offer(make_state(501.0, "zenoh"))
    assert wait_for(lambda: service.indicator().get("source_time_s") == 501.0)
    assert service.indicator()["input_source"] == "zenoh"


def test_failing_update_publishes_no_data_and_is_counted(service_env: Any) -> None:
    service, pipe, _ = service_env
    service.offer(make_state(1.0))
    assert wait_for(lambda: service.indicator()["state"] == "ok")
    pipe.fail_next = True
    service.offer(make_state(2.0))
    assert wait_for(lambda: service.indicator()["state"] == "no_data")
    assert service.status()["updates"]["update_errors"] == 1
    assert "synthetic failure" in service.status()["updates"]["last_error"]
    assert service.status()["healthy"] is False
    service.offer(make_state(3.0))
    assert wait_for(lambda: service.indicator()["state"] == "ok")
    assert service.status()["healthy"] is True


def _replace_atomically(path: Path, text: str) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def test_database_hot_reload_and_bad_replacement_refused(service_env: Any) -> None:
    service, pipe, db = service_env
    _replace_atomically(db, json.dumps({"vehicle": "bo105", "version": 2}))
    assert wait_for(lambda: pipe.database["version"] == 2)
    assert service.status()["database"]["reloads"] == 1
    # a corrupt file: refused, old kept, updates continue on it
    _replace_atomically(db, "{not json")
    assert wait_for(lambda: service.status()["database"]["refused"] == 1)
    assert pipe.database["version"] == 2
    assert "JSONDecodeError" in service.status()["database"]["last_error"]
    # a foreign database (pipeline refuses): refused too
    _replace_atomically(db, json.dumps({"vehicle": "ec135", "version": 3}))
    assert wait_for(lambda: service.status()["database"]["refused"] == 2)
    service.offer(make_state(5.0))
    assert wait_for(lambda: service.indicator().get("db_version") == 2)
    # a good one again is accepted
    _replace_atomically(db, json.dumps({"vehicle": "bo105", "version": 4}))
    assert wait_for(lambda: pipe.database["version"] == 4)
    assert "last_error" not in service.status()["database"]


def test_reload_database_api_refuses_missing_file(service_env: Any, tmp_path: Path) -> None:
    service, pipe, _ = service_env
    with pytest.raises(ValueError, match="no such database file"):
        service.reload_database(tmp_path / "absent.h5")
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"vehicle": "bo105", "version": 7}))
    out = service.reload_database(other)
    assert out["reloaded"] is True and pipe.database["version"] == 7


def test_subscribe_streams_indicator_and_alert_events(service_env: Any) -> None:
    service, _, _ = service_env
    events: list[dict[str, Any]] = []
    loop = service._loop
    assert loop is not None

    async def collect() -> None:
        async for event in service.subscribe():
            events.append(event)
            if sum(e["type"] == "alert" for e in events) >= 1 and any(
                e["type"] == "indicator" and e["data"]["source_time_s"] == 3.0 for e in events
            ):
                return

    fut = asyncio.run_coroutine_threadsafe(collect(), loop)
    time.sleep(0.05)
    service.offer(make_state(3.0, roll=0.5))  # caution
    fut.result(3.0)
    alerts = [e["data"]["level"] for e in events if e["type"] == "alert"]
    assert alerts == ["caution"]


def test_missing_database_is_one_clear_error(tmp_path: Path) -> None:
    settings = load_settings(
        None,
        {
            "database": str(tmp_path / "nope.h5"),
            "zenoh.enabled": False,
            "http.enabled": False,
            "mavlink.url": None,
        },
    )
    service = Service(settings, pipeline_factory=FakePipeline, database_loader=_json_loader)
    with pytest.raises(Exception, match="does not exist"):
        asyncio.run(service.run(install_signal_handlers=False))


def test_stale_input_never_presented_as_fresh_while_an_update_hangs(service_env: Any) -> None:
    service, pipe, _ = service_env
    service.offer(make_state(1.0))
    assert wait_for(lambda: service.indicator()["state"] == "ok")
    assert service.indicator()["input_age_s"] < 0.3
    pipe.delay_s = 1.2  # the next update hangs longer than stale_after_s (0.3 s)
    service.offer(make_state(2.0))
    time.sleep(0.6)
    ind = service.indicator()
    assert ind["state"] == "no_data" and "stale_input" in ind["flags"] and ind["alert"]["level"] == "no_data"
    assert ind["source_time_s"] == 1.0 and ind["input_age_s"] > 0.3
    pipe.delay_s = 0.0
    t = [3.0]

    def fresh_input_ok() -> bool:  # input flowing again at 100 Hz
        service.offer(make_state(t[0]))
        t[0] += 0.01
        return bool(service.indicator()["state"] == "ok")

    assert wait_for(fresh_input_ok, 5.0)
    assert service.indicator()["source_time_s"] > 3.0


def test_update_rate_cap_coalesces_faster_input(tmp_path: Path) -> None:
    db = tmp_path / "db.json"
    db.write_text(json.dumps({"vehicle": "bo105", "version": 1}))
    settings = load_settings(
        None,
        {"database": str(db), "zenoh.enabled": False, "http.enabled": False, "mavlink.url": None,
         "update_rate_hz": 10.0},
    )  # fmt: skip
    pipes: list[FakePipeline] = []

    def factory(s: Any, d: dict[str, Any]) -> FakePipeline:
        pipes.append(FakePipeline(s, d))
        return pipes[-1]

    service = Service(settings, pipeline_factory=factory, database_loader=_json_loader)
    running = Running(service)
    try:
        t0 = time.monotonic()
        k = 0
        while time.monotonic() - t0 < 1.0:  # 100 Hz input for 1 s
            service.offer(make_state(1.0 + 0.01 * k))
            k += 1
            time.sleep(0.01)
        last = 1.0 + 0.01 * (k - 1)
        assert wait_for(lambda: service.indicator().get("source_time_s") == last, 2.0)
        n = len(pipes[0].updates)
        assert 8 <= n <= 13, n  # about 10 updates in 1 s, the newest state each time
        assert service.status()["updates"]["dropped_updates"] == k - n
    finally:
        running.stop()
