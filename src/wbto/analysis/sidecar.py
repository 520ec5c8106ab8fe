"""Sidecar numbers of the figures and tables: what each one shows, as small byte-stable files.

Every figure script writes ``{name}.json`` next to ``{name}.pdf`` with the numbers it plots (the
extrema of its key series, the crossings of the limits it draws, counts) and the status of the
plan(s) it shows; every table script writes its cells as ``{name}.csv`` next to ``{name}.tex``.
Floats are rounded to :data:`DIGITS` significant digits so that a rebuild writes the same bytes.
The CI check (``workflow/ci/check.py``) compares them with ``tests/expected/``.
"""
from __future__ import annotations

import csv
import io
import json
import math
import textwrap
from pathlib import Path

import numpy as np

DIGITS = 4  # significant digits of every float in a sidecar


def round_sig(value, digits: int = DIGITS):
    """``value`` with every float rounded to ``digits`` significant digits (recursively);
    NaN -> None, +-inf -> "inf"/"-inf", numpy scalars/arrays -> Python numbers/lists."""
    if isinstance(value, dict):
        return {str(k): round_sig(v, digits) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [round_sig(v, digits) for v in value]
    if isinstance(value, np.ndarray):
        return round_sig(value.tolist(), digits)
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        if math.isnan(value):
            return None
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        if value == 0.0:
            return 0.0
        rounded = float(f"{value:.{digits - 1}e}")
        return 0.0 if rounded == 0.0 else rounded
    return value


def dumps(data) -> str:
    return json.dumps(round_sig(data), indent=1, sort_keys=True, allow_nan=False) + "\n"


def sidecar_path(figure_path) -> Path:
    return Path(figure_path).with_suffix(".json")


def write(path, data) -> None:
    """Write the (rounded) sidecar JSON ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dumps(data))


# --- the plan a figure shows ------------------------------------------------------------------

def plan_info(meta: dict) -> dict:
    """Status of a plan from its solution JSON (or ``plan_status`` of a validation JSON):
    ``status``, ``task_achieved`` (None if the solution JSON does not say) and ``ok``."""
    status = meta.get("status", meta.get("plan_status"))
    achieved = meta.get("task_achieved")
    return {"status": status, "task_achieved": achieved,
            "ok": status == "converged" and achieved is not False}


def plan_warning(meta: dict, label: str = "") -> str:
    """'' for a converged plan whose task is achieved, else a new title line, e.g.
    '\\n[NOT CONVERGED: max_iterations; TASK NOT ACHIEVED (apex)]' (``label``, e.g. the solver
    mode, in front of it)."""
    info = plan_info(meta)
    if info["ok"]:
        return ""
    parts = []
    if info["status"] != "converged":
        parts.append(f"NOT CONVERGED: {info['status']}")
    if info["task_achieved"] is False:
        errors = meta.get("task_errors")
        parts.append("TASK NOT ACHIEVED" + (f" ({_errors_text(errors)})" if errors else ""))
    return f"\n[{label + ': ' if label else ''}{'; '.join(parts)}]"


def plan_warning_wrapped(meta: dict, width: int) -> str:
    """:func:`plan_warning` (without label) wrapped to lines of at most ``width`` characters,
    for a figure title; '' for a plan that counts."""
    text = plan_warning(meta).strip()
    return "\n" + "\n".join(textwrap.wrap(text, width)) if text else ""


def _errors_text(errors) -> str:
    if isinstance(errors, dict):
        return ", ".join(str(k) for k in sorted(errors))
    if isinstance(errors, (list, tuple)):
        return ", ".join(str(e) for e in errors)
    return str(errors)


# --- numbers of a series ----------------------------------------------------------------------

def extrema(values) -> dict:
    """min, max and max |.| of a series (NaNs ignored; None when empty)."""
    a = np.asarray(values, float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"min": None, "max": None, "absmax": None}
    return {"min": float(a.min()), "max": float(a.max()), "absmax": float(np.abs(a).max())}


def crossings(values, lower=None, upper=None, tol: float = 1e-9) -> int:
    """Number of samples beyond the (finite) lower/upper limit."""
    a = np.asarray(values, float)
    count = 0
    if lower is not None and np.isfinite(lower):
        count += int(np.sum(a < float(lower) - tol))
    if upper is not None and np.isfinite(upper):
        count += int(np.sum(a > float(upper) + tol))
    return count


# --- tables -----------------------------------------------------------------------------------

def write_csv(path, header: list, rows: list) -> None:
    """The cells of a table as CSV (``\\n`` line ends): the raw cells of a table's DataFrame
    (wbto.analysis.tables.write_csv), or the LaTeX values of the macros."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([str(h) for h in header])
    writer.writerows([[str(c) for c in row] for row in rows])
    path.write_text(buffer.getvalue())


def read_csv(path) -> list:
    with open(path, newline="") as f:
        return [row for row in csv.reader(f)]
