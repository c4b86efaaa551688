"""``--set KEY=VALUE`` overrides of the free-wake settings for the ``pai-build validate`` commands.

Each value is read as JSON (``0.5``, ``24``, ``true``, ``null``) and otherwise kept as text (``weissinger``), then
applied to the command's ``FreeWakeSettings`` with their validation: ``--set periodic_relaxation=0.5
--set collocation=weissinger``. An unknown key or a value out of range stops the command with one error.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from typing import Any

from offline_db_builder.loads.free_wake import FreeWakeSettings, FreeWakeSettingsError

__all__ = ["add_settings_argument", "apply_settings_overrides", "parse_overrides"]


def parse_overrides(items: Sequence[str]) -> dict[str, Any]:
    """``["KEY=VALUE", ...]`` → {key: value}, values read as JSON where they are JSON, else as text."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise FreeWakeSettingsError(f"--set {item!r}: expected KEY=VALUE")
        try:
            value: Any = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        out[key.strip()] = value
    return out


def add_settings_argument(parser: argparse.ArgumentParser) -> None:
    """Add the repeatable ``--set KEY=VALUE`` option."""
    parser.add_argument(
        "--set", dest="settings_overrides", action="append", default=[], metavar="KEY=VALUE",
        help="override a free-wake setting (a FreeWakeSettings field; repeatable), e.g. --set periodic_relaxation=0.5",
    )


def apply_settings_overrides(
    parser: argparse.ArgumentParser, settings: FreeWakeSettings, args: argparse.Namespace
) -> FreeWakeSettings:
    """The settings with the ``--set`` overrides of ``args``; a bad override is a usage error of ``parser``."""
    try:
        return settings.with_overrides(parse_overrides(args.settings_overrides))
    except FreeWakeSettingsError as exc:
        parser.error(str(exc))
