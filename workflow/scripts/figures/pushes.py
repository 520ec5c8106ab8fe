"""Figure (chapter 6): the largest lateral push each controller survives, per motion and robot.

Reads the push-study JSONs only (data/pushes/{robot}/{experiment}/{solver}/{controller}.json).
One panel per push situation (``hold``: during the final hold; ``double_support``: after the
first touchdown that ends a step). A bar is the largest survived push as a fraction of the
robot's weight; a bar at 0 with a cross: the robot falls without any push; an arrow tip at the
top: it survived the largest push tried (``upper``); no bar: the situation does not apply.
"""
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from wbto.analysis import plotting, sidecar
from wbto.analysis.difficulty import survived_push
from wbto.analysis.io import load_json, log_of, logged


def collect(paths) -> dict:
    """{(robot, experiment): {controller: push JSON}} in input order."""
    runs = {}
    for path in paths:
        p = Path(path)
        robot, experiment = p.parents[2].name, p.parents[1].name
        runs.setdefault((robot, experiment), {})[p.stem] = load_json(p)
    return runs


def bar_value(study: dict, at: str):
    """(height, marker) of one situation: the survived fraction and how the bisection ended."""
    value, case = survived_push(study, at)
    if case == "not_applicable":
        return None, "n/a"
    if case == "falls_unpushed":
        return 0.0, "falls"
    return float(value or 0.0), case


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    controllers = list(snakemake.params.controllers)
    situations = list(snakemake.params.situations)
    runs = collect(snakemake.input.pushes)
    labels = [f"{robot}\n{experiment}" for robot, experiment in runs]
    plotting.use_style()
    fig, axes = plt.subplots(len(situations), 1, sharex=True, squeeze=False,
                             figsize=(plotting.TEXT_WIDTH_IN, 1.0 + 1.6 * len(situations)))
    x = np.arange(len(runs))
    width = 0.8 / max(len(controllers), 1)
    upper = max((float(m.get("upper", 1.0)) for r in runs.values() for m in r.values()),
                default=1.0)
    data = {}
    for ax, at in zip(axes[:, 0], situations):
        for i, name in enumerate(controllers):
            heights, xs = [], []
            for j, (key, by_controller) in enumerate(runs.items()):
                meta = by_controller.get(name)
                if meta is None:
                    continue
                height, marker = bar_value(meta, at)
                data.setdefault(f"{key[0]}/{key[1]}", {}).setdefault(at, {})[name] = {
                    "largest_survived": height, "case": marker}
                if height is None:
                    continue
                pos = x[j] - 0.4 + (i + 0.5) * width
                heights.append(height)
                xs.append(pos)
                if marker == "falls":
                    ax.plot(pos, 0.0, "x", color=plotting.controller_color(i), markersize=4)
                elif marker == "survives_upper":
                    ax.plot(pos, height, "^", color=plotting.controller_color(i), markersize=4)
            ax.bar(xs, heights, width=width, color=plotting.controller_color(i),
                   label=name if at == situations[0] else None)
        ax.set_ylim(0.0, 1.08 * upper)
        ax.set_ylabel("push / weight")
        ax.set_title(f"push during the {'final hold' if at == 'hold' else 'double support'}")
    axes[-1, 0].set_xticks(x)
    axes[-1, 0].set_xticklabels(labels, rotation=90, fontsize=6)
    axes[0, 0].legend(loc="upper right", ncol=len(controllers))
    plotting.save(fig, snakemake.output.pdf, dpi=snakemake.params.dpi)
    sidecar.write(snakemake.output.json, {"figure": "pushes", "upper": upper, "runs": data})
