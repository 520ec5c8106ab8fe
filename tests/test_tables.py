"""The generated tables' module (wbto.analysis.tables): one DataFrame gives the LaTeX (pandas'
Styler: booktabs, formats, escaping) and the CSV beside it. No pipeline run."""
import math

import pandas as pd
import pytest

from wbto.analysis import latex, sidecar, tables

MATH_HEADER = "peak $\\sum F_z$ (BW)"


@pytest.fixture
def df():
    return tables.frame([["jump_forward & 50%", 1.23456, 2e-5, 3, "x $\\geq$ 1"],
                         ["rh5", float("nan"), None, None, "y_1"]],
                        ["name", MATH_HEADER, "viol.", "iter.", "note_x"])


def body_rows(text: str) -> list:
    """The data rows of a tabular (between \\midrule and \\bottomrule), split into cells."""
    lines = text.split("\\midrule\n", 1)[1].split("\\bottomrule", 1)[0].strip().splitlines()
    return [[c.strip() for c in line.rstrip("\\").strip().split(" & ")] for line in lines]


def test_booktabs_caption_label_and_resize(df):
    text = tables.latex_table(df, "lrrrl", "A caption.", "tab:x", resize="\\linewidth")
    for rule in ("\\toprule", "\\midrule", "\\bottomrule"):
        assert text.count(rule) == 1
    assert "\\begin{tabular}{lrrrl}" in text
    assert "\\resizebox{\\linewidth}{!}{%" in text and text.index("\\end{tabular}}") > 0
    assert text.index("\\end{tabular}") < text.index("\\caption{A caption.}")
    assert "\\label{tab:x}" in text and text.startswith("\\begin{table}[htbp]")
    assert "\\resizebox" not in tables.latex_table(df, "lrrrl", "c", "tab:y")


def test_data_escaped_and_math_header_kept(df):
    text = tables.tabular(df, "lrrrl")
    assert "jump\\_forward \\& 50\\%" in text
    assert MATH_HEADER in text and "note\\_x" in text  # math kept, text escaped
    assert "x \\$\\textbackslash geq\\$ 1" in text  # data: text, its $ and \\ escaped
    kept = tables.tabular(df, "lrrrl", math_columns=["note_x"])
    assert "x $\\geq$ 1" in kept and "y\\_1" in kept


def test_missing_values_and_formats(df):
    text = tables.tabular(df, "lrrrl", formats={MATH_HEADER: "{:.2f}", "viol.": latex.num})
    rows = body_rows(text)
    assert rows[0][1:4] == ["1.23", "$2.00 \\times 10^{-5}$", "3"]
    assert rows[1][1:4] == ["--", "--", "--"]


def test_formatter_receives_the_escaped_cell():
    df = tables.frame([["a_b"]], ["c"])
    text = tables.tabular(df, "l", formats={"c": lambda s: f"\\texttt{{{s}}}"})
    assert "\\texttt{a\\_b}" in text


def test_csv_and_latex_from_the_same_frame(df, tmp_path):
    tables.write_csv(tmp_path / "t.csv", df)
    rows = sidecar.read_csv(tmp_path / "t.csv")
    assert rows[0] == list(df.columns)
    assert rows[1] == ["jump_forward & 50%", "1.23456", "2e-05", "3", "x $\\geq$ 1"]
    assert rows[2] == ["rh5", "", "", "", "y_1"]  # missing: empty (the table shows '--')
    latex_rows = body_rows(tables.tabular(df, "lrrrl", formats={MATH_HEADER: "{:.4g}"}))
    assert len(latex_rows) == len(rows) - 1
    for csv_row, tex_row in zip(rows[1:], latex_rows):
        for a, b in zip(csv_row[1:4], tex_row[1:4]):
            assert (a == "" and b == "--") or math.isclose(float(a), float(b), rel_tol=1e-3) \
                or b.startswith("$")


def test_csv_of_several_tables(df, tmp_path):
    other = tables.frame([["a", 1]], ["quantity", "value"])
    tables.write_csv(tmp_path / "t.csv", {"first": df, "second": other})
    rows = sidecar.read_csv(tmp_path / "t.csv")
    assert rows[0] == ["table", "cells"]
    assert rows[1] == ["first"] + list(df.columns)
    assert rows[4:] == [["second", "quantity", "value"], ["second", "a", "1"]]


def test_frame_keeps_ints_and_none():
    df = tables.frame([[1, None], [2, 0.5]], ["a", "b"])
    assert isinstance(df["a"].iloc[0], int) and df["b"].iloc[0] is None
    assert isinstance(df, pd.DataFrame)


def test_grouped_header_and_cell_formats(tmp_path):
    columns = pd.MultiIndex.from_tuples([("", "robot"), ("max. violation", "cop_x"),
                                         ("max. violation", "$\\tau$ (N$\\,$m)")])
    df = tables.frame([["talos", 0.5, 2.0], ["rh5", 0.25, 3.0]], columns)
    tau = ("max. violation", "$\\tau$ (N$\\,$m)")
    text = tables.tabular(df, "lrr", formats={tau: "{:.1f}"},
                          cell_formats=[([1], tau, lambda v: f"({v:.1f})")])
    lines = text.splitlines()
    assert lines[2] == " & \\multicolumn{2}{c}{max. violation} \\\\"
    assert lines[3] == "\\cmidrule(lr){2-3}"
    assert lines[4] == "robot & cop\\_x & $\\tau$ (N$\\,$m) \\\\"
    assert body_rows(text) == [["talos", "0.500000", "2.0"], ["rh5", "0.250000", "(3.0)"]]
    tables.write_csv(tmp_path / "g.csv", df)
    assert sidecar.read_csv(tmp_path / "g.csv")[0] == [
        "robot", "max. violation: cop_x", "max. violation: $\\tau$ (N$\\,$m)"]
