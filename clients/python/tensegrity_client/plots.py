"""Plots of a job's learning curve and an experiment's arms (pip install "tensegrity-client[plot]").

matplotlib is imported only when a plot is drawn; without it, MissingPlotDependency says how to get it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from .client import Client


class MissingPlotDependency(ImportError):
    """matplotlib is needed for plots and is not installed."""


def _pyplot() -> Any:
    try:
        import matplotlib.pyplot as pyplot
    except ImportError as error:
        raise MissingPlotDependency(
            "plots need matplotlib: pip install 'tensegrity-client[plot]' (Debian: apt-get install "
            f"python3-matplotlib); {error}") from None
    return pyplot


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    _, created = _pyplot().subplots(figsize=(7, 4.5))
    return created


def _column(rows: Any, name: str) -> list[Any]:
    """A column of a DataFrame or of a list of records."""
    if hasattr(rows, "columns"):
        return list(rows[name]) if name in rows.columns else []
    return [row.get(name) for row in rows]


def plot_history(client: Client | None, job: Any, ax: Axes | None = None) -> Axes:
    """The learning curve of one job against generations: best so far, and the generation's best and
    mean. `job` is a job id (read through client.history_df) or a history frame (or its records)."""
    _pyplot()
    if isinstance(job, (str, int)):
        if client is None:
            raise ValueError("plot_history of a job id needs a client")
        rows = client.history_df(job)
    else:
        rows = job
    ax = _axes(ax)
    generations = _column(rows, "generation")
    for name, label, style in (("best_so_far_m", "best so far", "-"), ("best_m", "generation's best", ":"),
                               ("mean_m", "generation's mean", "--")):
        values = [math.nan if v is None else v for v in _column(rows, name)]
        if values:
            ax.plot(generations, values, style, label=label)
    ax.set_xlabel("generation")
    ax.set_ylabel("distance (m)")
    ax.set_title(f"job {job}" if isinstance(job, (str, int)) else "learning curve")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return ax


def plot_experiment(client: Client, experiment_id: str, ax: Axes | None = None, x: str = "evaluations",
                    band: str = "se") -> Axes:
    """The mean best-so-far of each arm of an experiment with its band, against `x` ("evaluations" or
    "generations"), from the experiment's summary (the daemon's per-arm curves over completed runs).
    band: "se" (mean ± standard error) or "ci95" (mean ± 1.96 SE, the normal approximation)."""
    if x not in ("evaluations", "generations"):
        raise ValueError("x must be 'evaluations' or 'generations'")
    if band not in ("se", "ci95"):
        raise ValueError("band must be 'se' or 'ci95'")
    _pyplot()
    experiment = client.experiment(experiment_id)
    ax = _axes(ax)
    scale = 1.0 if band == "se" else 1.96
    key = "evaluations" if x == "evaluations" else "generation"
    for arm in (experiment.get("summary") or {}).get("arms") or []:
        points = (arm.get("curve") or {}).get(x) or []
        if not points:
            continue
        xs = [p.get(key, p.get("generations")) for p in points]
        ys = [math.nan if p.get("mean_m") is None else p["mean_m"] for p in points]
        se = [(p.get("se_m") or 0.0) * scale for p in points]
        line, = ax.plot(xs, ys, label=f"{arm['arm']} (n={arm.get('completed', 0)})", drawstyle="steps-post")
        ax.fill_between(xs, [a - b for a, b in zip(ys, se)], [a + b for a, b in zip(ys, se)], step="post",
                        alpha=0.2, color=line.get_color())
    ax.set_xlabel("evaluations (simulated episodes)" if x == "evaluations" else "generation")
    ax.set_ylabel("best distance so far (m), mean ± " + ("SE" if band == "se" else "95 % CI"))
    ax.set_title(experiment.get("name") or f"experiment {experiment_id}")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return ax
