"""One engagement's recorded trajectory: Parquet file and 3-D plot (paper S2 Fig)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from stoop.kernel import REC_COLUMNS

_UNITS = {"t": "s", "x": "m", "y": "m", "z": "m", "vx": "m/s", "vy": "m/s", "vz": "m/s",
          "roll_rate": "rad/s", "lift": "N", "mode": "0 flap, 1 glide", "roll_acc": "rad/s²",
          "acmd_x": "m/s²", "acmd_y": "m/s²", "acmd_z": "m/s²", "ax": "m/s²", "ay": "m/s²",
          "az": "m/s²", "ez_x": "1", "ez_y": "1", "ez_z": "1"}


def _unit(col: str) -> str:
    return _UNITS.get(col.split("_", 1)[-1] if col != "t" else "t", "")


def write_trajectory(rec: np.ndarray, path: Path, summary: dict[str, Any]) -> None:
    """Write trajectory rows (REC_COLUMNS) to Parquet, atomically, with units and summary."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    fields = [
        pa.field(c, pa.float64(), metadata={"unit": _unit(c)}) for c in REC_COLUMNS
    ]
    schema = pa.schema(fields, metadata={"stoop.trace": json.dumps(summary)})
    table = pa.Table.from_arrays([pa.array(rec[:, i]) for i in range(rec.shape[1])], schema=schema)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def plot_trajectory(rec: np.ndarray, path: Path, title: str = "") -> None:
    """3-D paths of falcon and prey, start and end marked (like the paper's S2 Fig)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = {name: i for i, name in enumerate(REC_COLUMNS)}
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    for bird, colour in (("falcon", "#1f3b73"), ("prey", "#5aa9e6")):
        x, y, z = (rec[:, c[f"{bird}_{k}"]] for k in "xyz")
        ax.plot(x, y, z, color=colour, lw=1.2, label=bird)
        ax.scatter(x[:1], y[:1], z[:1], color=colour, marker="o", s=20)
        ax.scatter(x[-1:], y[-1:], z[-1:], color=colour, marker="x", s=30)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("altitude z (m)")
    from matplotlib.lines import Line2D

    # the start/end markers are per bird in its colour: grey proxies say what they mean
    handles, _ = ax.get_legend_handles_labels()
    handles += [Line2D([], [], color="0.4", marker="o", ls="", label="start"),
                Line2D([], [], color="0.4", marker="x", ls="", label="end")]
    ax.legend(handles=handles)
    ax.set_title(title, wrap=True)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
