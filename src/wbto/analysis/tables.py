"""Generated tables: one DataFrame per table, rendered to LaTeX by pandas and written as CSV.

A table script builds a :class:`pandas.DataFrame` of raw values (numbers as numbers, text
unescaped, ``None`` for a missing value) and hands the same frame to :func:`latex_table` (the
``.tex`` the thesis includes) and to :func:`write_csv` (the ``.csv`` beside it that the CI checks
compare), so that the two cannot differ.

The LaTeX comes from :meth:`pandas.io.formats.style.Styler.to_latex`: booktabs rules
(``hrules``), the per-column formats of ``formats``, ``--`` for a missing value and LaTeX escaping
of every cell and header by pandas. Column labels are plain text in which ``$...$`` is math
(``escape="latex-math"``: e.g. ``peak $\\sum F_z$ (BW)``); data cells are escaped as text
(``escape="latex"``) unless their column is named in ``math_columns``. A formatter (callable)
receives the cell already escaped and returns LaTeX, so it may add markup (``$\\checkmark$``).

What pandas does not do and this module does around its tabular: the float environment with the
caption *below* the tabular (Styler puts it above), the font size, the ``\\resizebox`` wrapper and
the ``\\cmidrule`` under the groups of a two-level header (a :class:`pandas.MultiIndex`). The
CSV rounds floats as the figure sidecars do (:func:`wbto.analysis.sidecar.round_sig`).
"""
from __future__ import annotations

import math

import pandas as pd

from wbto.analysis import latex, sidecar

#: what a missing value (None, NaN) shows in a table
NA_REP = "--"
#: escaping of the data cells (text) and of the column labels (text with $...$ math)
ESCAPE_DATA = "latex"
ESCAPE_MATH = "latex-math"
#: float placement of every generated table
POSITION = "htbp"
#: significant digits of a float in a table's CSV: more than the figures' sidecars
#: (sidecar.DIGITS), so that the CSV holds at least what the table shows (costs to 4
#: decimals, e.g. 1334.2038 against 1334.2584 of the two modes)
CSV_DIGITS = 8


def frame(rows: list, columns: list) -> pd.DataFrame:
    """A table frame of ``rows`` (lists of raw cells) under ``columns``, of dtype object: ints
    stay ints and ``None`` stays ``None`` in a column with missing values (no float upcast), so
    that the CSV writes ``3``, not ``3.0``. ``columns``: labels, or a two-level
    :class:`pandas.MultiIndex` (a header with groups)."""
    if not isinstance(columns, pd.Index):
        columns = list(columns)
    return pd.DataFrame(rows, columns=columns, dtype=object)


def styler(df: pd.DataFrame, formats: dict | None = None, math_columns=(), cell_formats=()):
    """The :class:`~pandas.io.formats.style.Styler` of ``df``: index hidden, ``formats``
    (column -> format string or callable) applied, data escaped (columns of ``math_columns``
    with their ``$...$`` kept), column labels escaped with their math kept. ``cell_formats``:
    (row labels, column, formatter) for single cells that a column's format does not fit
    (e.g. a value shown in parentheses)."""
    formats = dict(formats or {})
    math_columns = [c for c in df.columns if c in set(math_columns)]
    text_columns = [c for c in df.columns if c not in set(math_columns)]
    style = df.style.hide(axis="index")
    for columns, escape in ((text_columns, ESCAPE_DATA), (math_columns, ESCAPE_MATH)):
        if not columns:
            continue
        style = style.format(None, subset=columns, escape=escape, na_rep=NA_REP)
        own = {c: f for c, f in formats.items() if c in columns}
        if own:
            style = style.format(own, escape=escape, na_rep=NA_REP)
    for rows, column, formatter in cell_formats:
        escape = ESCAPE_MATH if column in set(math_columns) else ESCAPE_DATA
        style = style.format(formatter, subset=(list(rows), [column]), escape=escape,
                             na_rep=NA_REP)
    return style.format_index(escape=ESCAPE_MATH, axis="columns")


def group_rules(df: pd.DataFrame) -> str:
    """The ``\\cmidrule`` line under the groups of a two-level header (a MultiIndex of
    columns; a group labelled '' gets none), which Styler does not write; '' otherwise."""
    if df.columns.nlevels < 2:
        return ""
    rules, start = [], 0
    top = [c[0] for c in df.columns]
    for i in range(1, len(top) + 1):
        if i == len(top) or top[i] != top[start]:
            if top[start]:
                rules.append(f"\\cmidrule(lr){{{start + 1}-{i}}}")
            start = i
    return " ".join(rules)


def tabular(df: pd.DataFrame, column_format: str, formats: dict | None = None,
            math_columns=(), cell_formats=(), multicol_align: str = "c") -> str:
    """The booktabs ``tabular`` of ``df`` (see :func:`styler`), without a float around it; a
    two-level header gets :func:`group_rules` under its first row."""
    text = styler(df, formats, math_columns, cell_formats).to_latex(
        column_format=column_format, hrules=True, multicol_align=multicol_align)
    rules = group_rules(df)
    if rules:
        lines = text.split("\n")
        lines.insert(lines.index("\\toprule") + 2, rules)
        text = "\n".join(lines)
    return text.rstrip("\n")


def float_env(body: str, caption: str, label: str, size: str = "\\small",
              resize: str | None = None) -> str:
    """``body`` (a tabular) in a ``table`` float: centred, in font ``size`` (None: the text's),
    scaled to the width ``resize`` (e.g. ``\\linewidth``) when given, the caption below it.

    Styler.to_latex would put the caption above the tabular and offers no font size or
    ``\\resizebox``; ``caption`` is LaTeX (escape its data with :func:`latex.escape`)."""
    lines = [f"\\begin{{table}}[{POSITION}]", "\\centering"]
    if size:
        lines.append(size)
    lines += [f"\\resizebox{{{resize}}}{{!}}{{%", body + "}"] if resize else [body]
    lines += [f"\\caption{{{caption}}}", f"\\label{{{label}}}", "\\end{table}"]
    return "\n".join(lines)


def latex_table(df: pd.DataFrame, column_format: str, caption: str, label: str,
                formats: dict | None = None, math_columns=(), size: str = "\\small",
                resize: str | None = None, cell_formats=()) -> str:
    """The LaTeX table of ``df``: :func:`tabular` in :func:`float_env`."""
    return float_env(tabular(df, column_format, formats, math_columns, cell_formats), caption,
                     label, size, resize)


def csv_cell(value):
    """A raw cell as the CSV writes it: floats rounded to :data:`CSV_DIGITS` significant digits
    (sidecar.round_sig, byte-stable), a
    missing value (None, NaN) empty, a tuple (e.g. one value per step) as 'a / b', everything
    else as ``str``."""
    if isinstance(value, tuple):
        return " / ".join(str(csv_cell(v)) for v in value)
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    rounded = sidecar.round_sig(value, CSV_DIGITS)
    return "" if rounded is None else rounded


def csv_rows(df: pd.DataFrame) -> list:
    """The header and the rows of ``df`` as CSV cells (:func:`csv_cell`); a column of a
    two-level header is named 'group: name' ('name' when its group is '')."""
    header = [(f"{c[0]}: {c[1]}" if c[0] else str(c[1])) if isinstance(c, tuple) else str(c)
              for c in df.columns]
    return [header] + [[csv_cell(v) for v in row] for row in df.itertuples(index=False)]


def write_csv(path, frames) -> None:
    """Write ``frames`` as the CSV sidecar ``path``: one frame as it is (its header, then its
    rows), or a dict {part: frame} of several tables under the header ``table, cells``, each
    part's rows (its header first) prefixed by the part's name."""
    if isinstance(frames, pd.DataFrame):
        rows = csv_rows(frames)
        sidecar.write_csv(path, rows[0], rows[1:])
        return
    rows = [[name] + row for name, df in frames.items() for row in csv_rows(df)]
    sidecar.write_csv(path, ["table", "cells"], rows)


def write(tex_path, csv_path, text: str, frames) -> None:
    """The table ``text`` (from :func:`latex_table` of ``frames``) and the CSV of ``frames``."""
    latex.write(tex_path, text)
    write_csv(csv_path, frames)
