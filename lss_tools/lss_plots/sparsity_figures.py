"""Fig. 1 and 4 of the paper: the sparsity patterns of M, K and Φ per stage, appended blocks shaded.

:func:`stage_matrices` takes a stage's matrices from an assembled structure, :func:`sparsity_figure`
draws them in :data:`lss_plots.figures.PAPER_STYLE` (a pure function, as every figure of
:mod:`lss_plots.figures`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle

from lss_plots.figures import _styled

_ACCENT = "#d95f02"  # appended blocks in the sparsity figure


# -- Fig. 1 and 4: sparsity ----------------------------------------------------


@dataclass
class StageMatrices:
    """The global M, K, Φ of one stage and where each substructure's blocks sit.

    ``dof_blocks[s]`` = (first DOF, DOF count) of substructure s+1;
    ``row_blocks[s]`` = (first row, row count) of the constraint rows
    appended with it (Eq. 5 for s = 0, Eq. 2 after).
    """

    stage: int
    mass: object
    stiffness: object
    constraints: object
    dof_blocks: list[tuple[int, int]]
    row_blocks: list[tuple[int, int]]


def stage_matrices(structure, stage: int | None = None) -> StageMatrices:
    """:class:`StageMatrices` of an :class:`~lss_core.dynamics.assembly.MDMAStructure`."""
    return StageMatrices(
        stage=stage if stage is not None else structure.n_substructures,
        mass=structure.mass_matrix(),
        stiffness=structure.stiffness_matrix(),
        constraints=structure.constraint_matrix(),
        dof_blocks=[(b.dof_offset, b.model.n_dof) for b in structure.blocks],
        row_blocks=[(c.row_offset, c.n_rows) for c in structure.constraints.blocks],
    )


def _split_new(mat, rows: tuple[int, int], cols: tuple[int, int]):
    """(old, new) COO parts of ``mat``: new = entries in the row band or the column band appended last."""
    coo = mat.tocoo()
    new = ((coo.row >= rows[0]) & (coo.row < rows[0] + rows[1])) | (
        (coo.col >= cols[0]) & (coo.col < cols[0] + cols[1])
    )
    return (coo.row[~new], coo.col[~new]), (coo.row[new], coo.col[new])


@_styled
def sparsity_figure(stages: Sequence[StageMatrices], run_label: str, markersize: float = 0.6) -> Figure:
    """Spy plots of M, K and Φ (columns) for each stage (rows), on the axes of the largest stage.

    Blocks present before the stage are outlined in grey; the blocks appended
    at the stage are shaded and drawn in the accent colour, so it is visible
    that each stage appends blocks and never rewrites the existing ones.
    """
    stages = list(stages)
    n_dof = max(s.mass.shape[0] for s in stages)
    n_rows = max(s.constraints.shape[0] for s in stages)
    fig = Figure(figsize=(9.0, 2.75 * len(stages) + 0.9), layout="constrained")
    axes = fig.subplots(len(stages), 3, squeeze=False)
    largest = max(stages, key=lambda s: s.mass.shape[0])
    dof_ticks = [0] + [d0 + nd for d0, nd in largest.dof_blocks]
    row_ticks = [0] + [r0 + nr for r0, nr in largest.row_blocks]
    names = ("mass matrix $\\mathbf{M}$", "stiffness matrix $\\mathbf{K}$", "constraint Jacobian $\\mathbf{\\Phi}$")
    for r, st in enumerate(stages):
        new_dofs = st.dof_blocks[-1]
        new_rows = st.row_blocks[-1]
        for c, (mat, name) in enumerate(zip((st.mass, st.stiffness, st.constraints), names)):
            ax = axes[r, c]
            ax.grid(False)
            for side in ("top", "right"):
                ax.spines[side].set_visible(True)
            is_phi = c == 2
            h_total = n_rows if is_phi else n_dof
            # what exists: previous blocks outlined, the stage's new blocks shaded
            if is_phi:
                for r0, nr in st.row_blocks[:-1]:
                    ax.add_patch(
                        Rectangle(
                            (-0.5, r0 - 0.5),
                            mat.shape[1],
                            nr,
                            fill=False,
                            edgecolor="0.6",
                            linewidth=0.6,
                            linestyle="--",
                        )
                    )
                ax.add_patch(
                    Rectangle(
                        (-0.5, new_rows[0] - 0.5),
                        mat.shape[1],
                        new_rows[1],
                        facecolor=_ACCENT,
                        alpha=0.15,
                        edgecolor=_ACCENT,
                        linewidth=0.8,
                    )
                )
                old, new = _split_new(mat, new_rows, (mat.shape[1], 0))
            else:
                for d0, nd in st.dof_blocks[:-1]:
                    ax.add_patch(
                        Rectangle(
                            (d0 - 0.5, d0 - 0.5), nd, nd, fill=False, edgecolor="0.6", linewidth=0.6, linestyle="--"
                        )
                    )
                d0, nd = new_dofs
                ax.add_patch(
                    Rectangle(
                        (d0 - 0.5, d0 - 0.5), nd, nd, facecolor=_ACCENT, alpha=0.15, edgecolor=_ACCENT, linewidth=0.8
                    )
                )
                old, new = _split_new(mat, new_dofs, new_dofs)
            # the current extent of the matrix
            ax.add_patch(
                Rectangle((-0.5, -0.5), mat.shape[1], mat.shape[0], fill=False, edgecolor="0.15", linewidth=0.7)
            )
            size = 3.0 * markersize if is_phi else markersize  # Φ has few entries: make them visible
            ax.plot(old[1], old[0], linestyle="none", marker="s", markersize=size, color="0.15", markeredgewidth=0)
            ax.plot(new[1], new[0], linestyle="none", marker="s", markersize=size, color=_ACCENT, markeredgewidth=0)
            ax.set_xlim(-0.5, n_dof - 0.5)
            ax.set_ylim(h_total - 0.5, -0.5)
            ax.set_aspect("auto" if is_phi else "equal")
            ax.xaxis.tick_top()
            ax.xaxis.set_label_position("top")
            ax.tick_params(labelsize=7, direction="out", length=2.5)
            ax.set_xticks(dof_ticks)  # block boundaries
            ax.set_yticks(row_ticks if is_phi else dof_ticks)
            if r == 0:
                ax.set_xlabel("DOF (column)", fontsize=7.5)
            if c == 0:
                ax.set_ylabel(f"stage {st.stage}\nDOF (row)", fontsize=8)
            elif is_phi:
                ax.set_ylabel("constraint row", fontsize=7.5)
            ax.set_title(f"{name}: {mat.shape[0]}×{mat.shape[1]}, nnz {mat.nnz}", fontsize=8)
    fig.suptitle(
        f"Sparsity of M, K and Φ at stages {', '.join(str(s.stage) for s in stages)}: blocks are appended, "
        f"never rewritten\n{run_label}",
        fontsize=9.5,
    )
    fig.legend(
        handles=[
            Patch(facecolor=_ACCENT, alpha=0.3, edgecolor=_ACCENT, label="appended at this stage"),
            Patch(fill=False, edgecolor="0.6", linestyle="--", label="blocks of earlier stages (unchanged)"),
        ],
        loc="outside lower center",
        ncol=2,
        fontsize=8,
    )
    return fig
