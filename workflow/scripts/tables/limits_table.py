"""Table (chapter 5): the system limits of the jump sweep, per robot and motion point.

Reads the penalty-mode solutions of the sweep points (``data/solutions/{robot}/{point}/
penalty.json`` + ``.npz``; the JSON's ``sweep`` block names the experiment, the swept config key
and its value). Per plan and limit kind (joint position, joint velocity, torque), as classified by
wbto.analysis.limits.classify from the saved arrays: $\\checkmark$ satisfied; ($\\checkmark$)
satisfied with reserve concerns (the torque of one joint held within 1 % of its limit for longer
than ``reserve_ms`` in one contiguous run of running knots); otherwise the number of joints that
exceed the limit. In mode penalty only the torque box is applied (hard), so the joint position
and velocity limits can be exceeded. A plan that did not converge or does not meet its task does
not count: its cells carry a dagger. Rows: robot (input order), then experiment (input order),
then the swept value. No run times (byte-identical rebuilds).
"""
import logging

from wbto.analysis import latex, limits, tables
from wbto.analysis.io import log_of, logged
from wbto.analysis.limits import load_plans, point_label

KIND_COLUMNS = ["joint position", "joint velocity", "torque"]
HEADER = ["robot", "motion"] + KIND_COLUMNS + ["plan"]
DAGGER = "$^\\dagger$"
log = logging.getLogger("wbto.tables.limits")


def limit_value(result: dict):
    """The raw cell of one limit kind (a limits.classify entry): 'satisfied', 'reserve', or
    the number of joints that exceed the limit."""
    return result["status"] if result["status"] in ("satisfied", "reserve") else \
        int(result["joints"])


def limit_cell(value) -> str:
    """A limit cell in LaTeX (a table formatter)."""
    if value == "satisfied":
        return "$\\checkmark$"
    if value == "reserve":
        return "($\\checkmark$)"
    return f"{value} joint" + ("" if value == 1 else "s")


def limit_rows(plans: list, reserve_ms: float = 50.0, at_limit_fraction: float = 0.99) -> tuple:
    """(rows, indices of the rows that do not count) of ``plans``: a list of (robot, sweep
    block, meta, arrays or None), ordered by robot and experiment (first appearance) and then
    by the swept value; raw cells as in HEADER."""
    order = limits.order_plans(plans)
    rows, uncounted = [], []
    for robot, sweep, meta, arrays in order:
        result = limits.classify(meta, arrays, reserve_ms=reserve_ms,
                                 at_limit_fraction=at_limit_fraction)
        counted = limits.counts(meta)
        if not counted:
            uncounted.append(len(rows))
        rows.append([robot, point_label(sweep)] + [limit_value(result[k]) for k in limits.KINDS]
                    + [latex.status(meta)])
        kinds = ", ".join(f"{k} {result[k]['status']} ({', '.join(result[k]['names']) or '-'})"
                          for k in limits.KINDS)
        runs = {j: round(ms, 3) for j, ms in result["torque"]["longest_at_limit_ms"].items()}
        log.info("%s %s: %s; longest runs at the torque limit (ms): %s%s", robot,
                 sweep.get("point"), kinds, runs, "" if counted else " (not counted)")
    return rows, uncounted


def limits_table(df, uncounted=(), reserve_ms: float = 50.0,
                 at_limit_fraction: float = 0.99) -> str:
    """The LaTeX table of the frame ``df`` (rows of :func:`limit_rows`; the cells of the rows
    ``uncounted`` get a dagger; the caption states the reserve rule's parameters)."""
    caption = ("System limits of the jump sweep (mode penalty: only the torque box is applied, "
               "the joint position and velocity limits are read off the plan). $\\checkmark$: "
               "the limit is respected at every knot; ($\\checkmark$): respected, but the torque "
               f"of a joint stays within {100 * (1 - at_limit_fraction):g}\\,\\% of its limit "
               "for more than "
               f"{reserve_ms:g}\\,ms in one go (reserve concerns); otherwise the number of "
               "joints that exceed the limit. " + DAGGER + ": the plan did not converge or does "
               "not meet its task and does not count.")
    cells = [([row], c, lambda v: limit_cell(v) + DAGGER) for row in uncounted
             for c in KIND_COLUMNS]
    cells += [([row], "plan", lambda v: v + DAGGER) for row in uncounted]
    return tables.latex_table(df, "llccc" + "l", caption, "tab:jump:limits",
                              {c: limit_cell for c in KIND_COLUMNS}, math_columns=["motion"],
                              cell_formats=cells)


def main(smk) -> None:
    with logged(log_of(smk)):
        reserve_ms = float(smk.params.reserve_ms)
        fraction = float(smk.params.at_limit_fraction)
        plans = load_plans(smk.input.solutions, smk.input.arrays)
        rows, uncounted = limit_rows(plans, reserve_ms, fraction)
        df = tables.frame(rows, HEADER)
        tables.write(smk.output.tex, smk.output.csv,
                     limits_table(df, uncounted, reserve_ms, fraction), df)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821 (injected by Snakemake)
