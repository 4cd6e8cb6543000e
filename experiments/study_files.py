"""Studies users define in files, and run folders that record how to repeat a run.

``--scenario FILE.toml``, ``--processing FILE.toml`` and ``--score FILE.toml`` hold the fields
of :class:`ScenarioConfig`, :class:`ProcessingConfig` and :class:`ScoreConfig` (validated as
their ``from_dict`` does: unknown keys and bad values are refused, naming the file). Every run
folder gets the resolved ``scenario.toml``, ``processing.toml`` and ``score.toml`` — files the
same options read back — and ``run.json`` with the command line, the package versions and the
project's version.
"""

from __future__ import annotations

import json
import math
import platform
import sys
import tomllib
from dataclasses import fields
from importlib import metadata
from pathlib import Path

from railenv.errors import RailenvValueError, file_error

#: Packages whose versions a run records.
RECORDED_PACKAGES = ("railenv", "numpy", "scipy", "pandas", "gymnasium", "optuna", "torch",
                     "stable-baselines3", "sb3-contrib", "dask", "distributed")


def read_fields(path: str | Path | None) -> dict:
    """The table of a config file (``{}`` for None), or our error naming the file."""
    if path is None:
        return {}
    path = Path(path)
    if not path.is_file():
        raise RailenvValueError(f"{path}: no such config file")
    try:
        values = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise RailenvValueError(f"{path}: not valid TOML ({error})") from None
    return values


def load_config(path: str | Path, cls, **defaults):
    """``cls.from_dict`` of a config file's fields over ``defaults``; errors name the file."""
    try:
        return cls.from_dict({**defaults, **read_fields(path)})
    except (ValueError, TypeError) as error:
        raise file_error(path, error) from None


def config_fields(config) -> dict:
    """A config's fields as plain TOML values (tuples as arrays; the vehicle as it was given:
    a preset name or a TOML path)."""
    out = {}
    for f in fields(config):
        value = getattr(config, f.name)
        if f.name == "vehicle":
            value = config.vehicle_spec
        out[f.name] = _plain(value)
    return {k: v for k, v in out.items() if v is not None}


def _plain(value):
    if hasattr(value, "to_dict") and callable(value.to_dict):  # e.g. ModelFormConfig
        return _plain(value.to_dict())
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, str):
        return value.item()
    if isinstance(value, bool | int | float | str) or value is None:
        return value
    return repr(value)  # e.g. a spectrum object: recorded, not re-readable


def to_toml(values: dict) -> str:
    """TOML of a table of scalars, arrays and (nested) tables."""
    scalars = {k: v for k, v in values.items() if not isinstance(v, dict)}
    tables = {k: v for k, v in values.items() if isinstance(v, dict)}
    lines = [f"{_key(k)} = {_value(v)}" for k, v in scalars.items()]
    for name, table in tables.items():
        lines += ["", f"[{_key(name)}]"]
        for k, v in table.items():
            lines.append(f"{_key(k)} = {_value(v)}")
    return "\n".join(lines) + "\n"


def _key(key: str) -> str:
    return key if key.replace("_", "").isalnum() else json.dumps(key)


def _value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        if isinstance(value, float) and not math.isfinite(value):
            return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise RailenvValueError(f"cannot write {value!r} as TOML")


def _versions() -> dict:
    out = {"python": platform.python_version()}
    for name in RECORDED_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def record_run(folder: Path, *, scenario=None, processing=None, score=None,
               argv: list[str] | None = None) -> list[Path]:
    """Write the resolved configs (TOML, readable by ``--scenario`` etc.) and ``run.json``
    (command line, versions) into a run folder; returns the paths written."""
    import railenv

    folder = Path(folder)
    written = []
    for name, config in (("scenario", scenario), ("processing", processing),
                         ("score", score)):
        if config is None:
            continue
        path = folder / f"{name}.toml"
        path.write_text(to_toml(config_fields(config)), encoding="utf-8")
        written.append(path)
    run = {"command": ["railenv", *(sys.argv[1:] if argv is None else argv)],
           "project_version": railenv.__version__, "versions": _versions(),
           "platform": platform.platform()}
    path = folder / "run.json"
    path.write_text(json.dumps(run, indent=2), encoding="utf-8")
    return [*written, path]
