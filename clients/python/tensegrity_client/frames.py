"""Typed tables of the daemon's CSV replies: pandas DataFrames with numeric dtypes when pandas is
importable, else lists of records (dicts whose numbers are int or float, never strings)."""

from __future__ import annotations

import csv
import io
import math
from typing import Any, TypedDict, Union

# One cell of a parsed CSV row: a number where the text is one, None where it is empty, else the text.
Cell = Union[int, float, str, None]
Record = dict[str, Cell]


class HistoryRecord(TypedDict, total=False):
    """One row of GET /v1/jobs/{id}/history (docs/http.md): one committed generation."""
    generation: int
    evaluations: int
    best_m: float
    best_so_far_m: float
    mean_m: float
    median_m: float
    worst_m: float
    wall_s: float


class CurveRecord(TypedDict, total=False):
    """One row of an experiment's ?table=curves: one arm, run and generation."""
    arm: str
    run: int
    job_id: str
    generation: int
    evaluations: int
    best_so_far_m: float


class JobRecord(TypedDict, total=False):
    """One job of GET /v1/jobs, flattened: its spec's labels, state and progress."""
    id: str
    name: str
    kind: str
    state: str
    tags: list[str]
    generation: int
    evaluations: int
    best_fitness_m: float
    created_at: str
    updated_at: str


# Columns that are identifiers or labels even when they look like numbers.
TEXT_COLUMNS = frozenset({"id", "job_id", "policy_id", "arm", "arm_a", "arm_b", "name", "state", "kind",
                          "created_at", "updated_at", "wilcoxon_absent"})


def parse_cell(text: str) -> Cell:
    """The value of one CSV cell: an int ("12"), a float ("0.5", "1e-05", "nan", "inf"), None for an
    empty cell, else the text as it is ("true" stays a string)."""
    if text == "":
        return None
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        return text
    # float() also takes "infinity" and "nan" in any case; only a number's spelling counts as one.
    if math.isfinite(value) or text.lower().lstrip("+-") in ("inf", "nan", "infinity"):
        return value
    return text


def read_records(text: str) -> list[Record]:
    """The rows of a CSV reply as dicts, numbers parsed (parse_cell), except the TEXT_COLUMNS."""
    rows = []
    for row in csv.DictReader(io.StringIO(text)):
        rows.append({key: (value if key in TEXT_COLUMNS else parse_cell(value)) for key, value in row.items()})
    return rows


def have_pandas() -> bool:
    """Whether pandas is importable (then the *_df methods return DataFrames)."""
    try:
        import pandas  # noqa: F401
    except ImportError:
        return False
    return True


def to_frame(records: list[Record] | list[dict[str, Any]], columns: list[str] | None = None) -> Any:
    """A pandas DataFrame of the records (numeric columns as int64 or float64; an int column with an
    empty cell becomes float64 with NaN), or the records themselves without pandas."""
    if not have_pandas():
        return records
    import pandas
    frame = pandas.DataFrame.from_records(records, columns=columns)
    for column in frame.columns:
        if column in TEXT_COLUMNS or frame[column].dtype != object:
            continue
        values = [v for v in frame[column] if v is not None]
        if values and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            frame[column] = pandas.to_numeric(frame[column])
    return frame


def csv_header(text: str) -> list[str]:
    """The column names of a CSV reply (its first row)."""
    return next(csv.reader(io.StringIO(text)), [])
