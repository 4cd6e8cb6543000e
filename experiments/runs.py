"""Run folders, scenario seeds, layout arguments and table files shared by the commands."""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.stats

from railenv.errors import RailenvValueError
from railenv.sensors import Layout

logger = logging.getLogger(__name__)


def run_folder(out: Path, command: str) -> Path:
    """``out/command`` (created); the commands overwrite the files they write there."""
    folder = Path(out) / command
    for parent in (Path(out), folder):
        if parent.exists() and not parent.is_dir():
            raise RailenvValueError(f"--out {out}: {parent} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise RailenvValueError(f"--out {out}: cannot create {folder} ({error.strerror})") \
            from None
    return folder


def scenario_seeds(seed: int, n: int) -> list[int]:
    """``n`` independent scenario seeds derived from the command's ``--seed``."""
    if n < 1:
        raise RailenvValueError(f"--scenarios {n}: need at least 1 scenario")
    return [int(s) for s in np.random.SeedSequence(seed).generate_state(n) % (2**31 - 1)]


def parse_layouts(spec: str, vehicle) -> list[Layout]:
    """``poor,augmented,my_layout.toml`` → layouts (presets or TOML files, validated)."""
    layouts = []
    for item in (s.strip() for s in spec.split(",")):
        if not item:
            continue
        if item.endswith(".toml"):
            path = Path(item)
            if not path.exists():
                raise RailenvValueError(f"--layouts: layout file {item!r} does not exist")
            layouts.append(Layout.from_toml(path, vehicle))
        else:
            layouts.append(Layout.preset(item, vehicle))
    if not layouts:
        raise RailenvValueError("--layouts is empty; give e.g. poor,augmented")
    names = [layout.name for layout in layouts]
    if len(set(names)) != len(names):
        raise RailenvValueError(f"--layouts names repeat: {names}")
    return layouts


def write_table(table: pd.DataFrame, folder: Path, stem: str) -> list[Path]:
    """Write ``stem.csv`` and ``stem.parquet``; returns the paths."""
    csv, parquet = folder / f"{stem}.csv", folder / f"{stem}.parquet"
    table.to_csv(csv, index=False)
    table.to_parquet(parquet, index=False)
    return [csv, parquet]


def mean_interval(values: pd.Series, level: float = 0.95) -> tuple[float, float, float]:
    """(mean, lower, upper) of a Student-t interval; a single value gives a zero-width one."""
    x = np.asarray(values, dtype=float)
    mean = float(np.mean(x))
    if x.size < 2:
        return mean, mean, mean
    half = float(scipy.stats.t.ppf(0.5 + level / 2, x.size - 1) * np.std(x, ddof=1)
                 / np.sqrt(x.size))
    return mean, mean - half, mean + half


def markdown_table(table: pd.DataFrame, float_format: str = "{:.4g}") -> str:
    """A GitHub Markdown table (no tabulate dependency)."""
    def cell(v):
        return float_format.format(v) if isinstance(v, float | np.floating) else str(v)

    header = "| " + " | ".join(map(str, table.columns)) + " |"
    rule = "| " + " | ".join("---" for _ in table.columns) + " |"
    rows = ["| " + " | ".join(cell(v) for v in row) + " |" for row in table.itertuples(False)]
    return "\n".join([header, rule, *rows])


class Interrupted(Exception):  # noqa: N818 - it is not an error: the user stopped the run
    """Ctrl-C stopped :func:`map_in_order`: ``results`` holds the tasks finished before it,
    in order (``total`` tasks were asked for)."""

    def __init__(self, results: list, total: int) -> None:
        super().__init__(f"interrupted after {len(results)} of {total} tasks")
        self.results, self.total = results, total


def map_in_order(function: Callable, tasks: Sequence, *, client=None,
                 progress: bool = True, desc: str = "scenarios") -> list:
    """``[function(t) for t in tasks]``: in this process, or on a Dask ``client``
    (:func:`experiments.cluster.dask_client`) with the results gathered in task order, so they
    do not depend on the workers. Ctrl-C raises :class:`Interrupted` with the finished
    results (on Dask the pending tasks are cancelled)."""
    from tqdm import tqdm

    bar = tqdm(total=len(tasks), desc=desc, disable=not progress, unit="scenario")
    try:
        if client is not None:
            from experiments.cluster import gather_in_order

            futures = client.map(function, list(tasks), pure=False)
            return gather_in_order(client, futures, bar)
        results: list = []
        try:
            for task in tasks:
                results.append(function(task))
                bar.update()
        except KeyboardInterrupt:
            raise Interrupted(results, len(tasks)) from None
        return results
    finally:
        bar.close()
