"""The similarity matrix of objects in the knowledge base, and its Fig. 13A-style heat map.

One function draws the heat map for both ``artprof similarity-matrix`` and
``artprof demo``::

    import artprof
    from artprof.plots import plot_similarity_matrix, similarity_matrix

    with artprof.Prolog() as prolog:
        names = ["artprof:Apple", "artprof:Orange", "artprof:Football"]
        matrix = similarity_matrix(prolog, names)
    plot_similarity_matrix(["apple", "orange", "football"], matrix, "sim.png")

matplotlib is imported only when a plot is drawn (``pip install artprof[sim]``), with
the non-interactive Agg backend, so this module imports without it.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

__all__ = ["format_matrix", "plot_similarity_matrix", "similarity_matrix"]


class _SimilarityClient(Protocol):
    def similarity(self, a: str, b: str) -> dict[str, object]: ...


def similarity_matrix(client: _SimilarityClient, objects: Sequence[str]) -> list[list[float]]:
    """SIM(a, b) (``GET /similarity``) for every ordered pair of ``objects`` (classes or
    individuals, full IRIs or ``prefix:local``); row i, column j is SIM(objects[i],
    objects[j])."""
    matrix: list[list[float]] = []
    for a in objects:
        row = []
        for b in objects:
            value = client.similarity(a, b)["similarity"]
            row.append(float(value))  # type: ignore[arg-type]
        matrix.append(row)
    return matrix


def format_matrix(labels: Sequence[str], matrix: Sequence[Sequence[float]]) -> str:
    """The matrix as an aligned text table (two decimals)."""
    width = max(6, *(len(label) for label in labels))
    lines = [" " * width + "".join(f" {label[:width]:>{width}}" for label in labels)]
    for label, row in zip(labels, matrix, strict=True):
        lines.append(f"{label:<{width}}" + "".join(f" {v:>{width}.2f}" for v in row))
    return "\n".join(lines)


def plot_similarity_matrix(
    labels: Sequence[str],
    matrix: Sequence[Sequence[float]],
    path: str | Path,
    *,
    title: str = "SIM(row object, column object), Eq. 1",
    note: str | None = None,
) -> Path:
    """Write a heat map of ``matrix`` to ``path`` (PNG) as in Fig. 13A: darker cells are
    less similar; each cell is annotated with its value. The axes and the colour bar say
    what is compared (row i, column j is SIM(labels[i], labels[j])); ``note`` goes
    under the plot, e.g. how this similarity differs from another one shown nearby."""
    import matplotlib

    matplotlib.use("Agg")  # no display: the demo and the CLI run headless
    import matplotlib.pyplot as plt

    n = len(labels)
    fig, ax = plt.subplots(figsize=(1.1 * n + 2.8, 1.0 * n + 2.2), dpi=100)
    # "gray": low values are dark, high values light — the paper's reading of Fig. 13A.
    image = ax.imshow(matrix, cmap="gray", vmin=0.0, vmax=1.0)
    ax.set_xticks(range(n), labels=list(labels), rotation=35, ha="right")
    ax.set_yticks(range(n), labels=list(labels))
    for i in range(n):
        for j in range(n):
            value = matrix[i][j]
            ax.text(
                j,
                i,
                f"{value:.2f}",
                ha="center",
                va="center",
                color="black" if value > 0.5 else "white",
                fontsize=9,
            )
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("b (column)")
    ax.set_ylabel("a (row)")
    fig.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label="SIM(a, b)")
    if note:
        fig.text(0.5, 0.01, textwrap.fill(note, 70), ha="center", va="bottom", fontsize=8)
    fig.tight_layout(rect=(0, 0.08 if note else 0, 1, 1))
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
