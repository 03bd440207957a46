"""Figures (matplotlib, Agg): one function per figure kind; each takes ``ax=`` and returns it.

Styles follow the paper: root loci are imaginary against real part with a
circle at the lowest speed (0.5 m/s) and a diamond at 20 m/s (Figs. 5, 6, 9, 10).
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.text  # noqa: E402
import numpy as np  # noqa: E402

from .files import atomic_write_bytes  # noqa: E402
from .text import plain  # noqa: E402
from .vehicle.io import field_label, field_unit  # noqa: E402

__all__ = ["root_locus", "label_places", "mode_properties", "bode_magnitude", "design_map", "label_axes",
           "legend_below", "save_figure", "new_axes", "variant_style"]

# eight line styles a reader tells apart (variants beyond eight repeat them with a new colour)
LINESTYLES = ("-", "--", ":", "-.", (0, (6, 2)), (0, (3, 1, 1, 1, 1, 1)), (0, (1, 3)),
              (0, (8, 2, 2, 2)))

_HIDDEN = ("tyre",)  # fast tyre relaxation modes leave the paper's axes; drawn only on request


def new_axes(nrows: int = 1, ncols: int = 1, size=(6.4, 4.8)):
    fig, axes = plt.subplots(nrows, ncols, figsize=(size[0] * ncols, size[1] * nrows),
                             squeeze=False)
    return fig, axes


def _visible(sweep, include_tyres: bool):
    return [m for m in sweep.modes if include_tyres or not m.label.startswith(_HIDDEN)]


# the span of a mode's name on a root locus, as fractions of the plotted real and imaginary
# spans (a dozen characters at 8 pt on a 7-inch figure; one line high)
LABEL_BOX = (0.13, 0.045)
LABEL_LINE = 10     # points between lifted names


def label_places(modes, candidates: int = 24) -> dict[str, tuple[float, float, int]]:
    """Where each mode's name goes on a root locus, (x, y, lift): a point of its own track
    (NaN where the track is another's conjugate, analysis.modes), chosen greedily,
    fastest-oscillating mode first, as far as possible from the names already placed in
    axes-normalised distance (a name at the peak of each track put the real roots' names on
    one spot of the real axis); among points equally clear, the one highest on the track.
    A name whose text would still cover another's (``LABEL_BOX`` of the plotted span) is
    raised by ``lift`` lines."""
    tracks = [(m.label, m.eigenvalues[~np.isnan(m.eigenvalues)]) for m in modes]
    tracks = [(name, ev) for name, ev in tracks if ev.size]
    if not tracks:
        return {}
    every = np.concatenate([ev for _, ev in tracks])
    span = np.array([np.ptp(every.real), np.ptp(np.abs(every.imag))])
    span = np.where(span > 0, span, 1.0)
    placed: dict[str, tuple[float, float, int]] = {}
    for name, ev in sorted(tracks, key=lambda t: -np.abs(t[1].imag).max()):
        pick = ev[np.unique(np.linspace(0, ev.size - 1, min(candidates, ev.size)).astype(int))]
        points = np.column_stack([pick.real, np.abs(pick.imag)])
        if placed:
            others = np.array([p[:2] for p in placed.values()])
            gap = np.linalg.norm((points[:, None, :] - others[None]) / span, axis=-1).min(axis=1)
        else:
            gap = np.zeros(len(points))
        best = np.lexsort((-points[:, 1], -np.round(gap, 2)))[0]
        x, y = float(points[best, 0]), float(points[best, 1])
        lift = 0     # text lines the name is raised by, above names its text would cover
        while any(abs(x - px) < LABEL_BOX[0] * span[0] and abs(y - py) < LABEL_BOX[1] * span[1]
                  and lift == pl for px, py, pl in placed.values()):
            lift += 1
        placed[name] = (x, y, lift)
    return placed


def root_locus(sweep, ax=None, label: str | None = None, style: str = "-", colour=None,
               include_tyres: bool = False, marker_speeds=(0.5, 20.0), annotate: bool = True):
    """Imaginary (rad/s) against real part (1/s) of every tracked mode over the sweep."""
    if ax is None:
        _, axes = new_axes()
        ax = axes[0, 0]
    modes = _visible(sweep, include_tyres)
    places = label_places(modes) if annotate else {}
    for k, mode in enumerate(modes):
        ev = mode.eigenvalues
        line, = ax.plot(ev.real, np.abs(ev.imag), linestyle=style, color=colour, lw=1.3,
                        label=label if (label and k == 0) else None)
        c = line.get_color()
        for speed, marker in zip(marker_speeds, ("o", "D")):
            i = int(np.argmin(np.abs(sweep.speeds - speed)))
            if abs(sweep.speeds[i] - speed) <= 0.5 * max(np.diff(sweep.speeds).max(), 1e-9):
                ax.plot(ev.real[i], abs(ev.imag[i]), marker, color=c, ms=5, mfc="none")
        if mode.label in places:
            x, y, lift = places[mode.label]
            ax.annotate(mode.label, (x, y), fontsize=8, color=c,
                        xytext=(3, 3 + LABEL_LINE * lift), textcoords="offset points")
    ax.axvline(0.0, color="0.4", lw=0.8)
    ax.set_xlabel("real part (1/s)")
    ax.set_ylabel("imaginary part (rad/s)")
    ax.grid(True, alpha=0.3)
    if label:
        ax.legend(fontsize=8)
    return ax


def mode_properties(sweep, axes=None, include_tyres: bool = False):
    """Real part, frequency (Hz) and damping ratio of each mode against speed (three axes)."""
    if axes is None:
        _, grid = new_axes(3, 1, size=(6.4, 2.8))
        axes = grid[:, 0]
    for mode in _visible(sweep, include_tyres):
        axes[0].plot(sweep.speeds, mode.eigenvalues.real, label=mode.label)
        axes[1].plot(sweep.speeds, mode.frequency_hz, label=mode.label)
        axes[2].plot(sweep.speeds, mode.damping_ratio, label=mode.label)
    for ax, ylabel in zip(axes, ("real part (1/s)", "frequency (Hz)", "damping ratio")):
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0].axhline(0.0, color="0.4", lw=0.8)
    axes[2].axhline(0.0, color="0.4", lw=0.8)
    axes[-1].set_xlabel("speed (m/s)")
    axes[0].legend(fontsize=7, ncol=3)
    return axes


def bode_magnitude(frequencies_hz, magnitude, ax=None, label=None, style="-"):
    """|G| (dB) against frequency (Hz), log axis."""
    if ax is None:
        _, axes = new_axes()
        ax = axes[0, 0]
    ax.semilogx(frequencies_hz, 20 * np.log10(np.maximum(magnitude, 1e-300)), style, label=label)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("magnitude (dB)")
    ax.grid(True, which="both", alpha=0.3)
    if label:
        ax.legend(fontsize=8)
    return ax


def design_map(result, ax=None, chosen=None):
    """Least damping ratio over the speed range on the design grid; the stability boundary
    bold; ``chosen`` (x, y) marked: the design the study's vehicle has."""
    if ax is None:
        _, axes = new_axes()
        ax = axes[0, 0]
    zeta = np.clip(result.worst_damping, -0.15, 0.15)
    mesh = ax.pcolormesh(result.x, result.y, zeta, cmap="RdYlGn", vmin=-0.15, vmax=0.15,
                         shading="nearest")
    ax.figure.colorbar(mesh, ax=ax, label="least damping ratio over the speed range")
    if result.stable.any() and (~result.stable).any():
        ax.contour(result.x, result.y, result.worst_real, levels=[0.0], colors="k", linewidths=2)
    ax.set_xlabel(f"{field_label(result.x_field)} ({field_unit(result.x_field)})")
    ax.set_ylabel(f"{field_label(result.y_field)} ({field_unit(result.y_field)})")
    if chosen is not None:
        x0, y0 = chosen
        ax.plot([x0], [y0], "*", color="k", mfc="w", ms=14,
                label=f"the vehicle's design: {x0:.4g} {field_unit(result.x_field)}, "
                      f"{y0:.4g} {field_unit(result.y_field)}")
        legend_below(ax.figure)
    ax.set_title(f"{result.modes} modes, speeds {result.speeds[0]:g}-{result.speeds[-1]:g} m/s; "
                 "black: stability boundary", fontsize=9)
    return ax


def variant_style(k: int) -> dict:
    """The colour and line style of the ``k``-th variant: the same in every panel, so that a
    reader matches a curve across panels by its look."""
    return {"color": f"C{k % 10}", "linestyle": LINESTYLES[k % len(LINESTYLES)]}


def marker_legend(ax, marker_speeds=(0.5, 20.0)) -> list:
    """Proxy entries for the root-locus speed markers (circle, diamond)."""
    return [ax.plot([], [], marker, color="0.3", mfc="none", ls="none",
                    label=f"{speed:g} m/s")[0]
            for speed, marker in zip(marker_speeds, ("o", "D"))]


def legend_below(fig) -> None:
    """One legend for the whole figure, below its axes so that it never covers data: the
    labelled lines of every axes, each label once (``save_figure`` keeps it in the frame)."""
    seen: dict = {}
    for ax in fig.axes:
        for handle, text in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(text, handle)
        if ax.get_legend() is not None:
            ax.get_legend().remove()
    if seen:
        fig.legend(list(seen.values()), list(seen), loc="upper center",
                   bbox_to_anchor=(0.5, 0.0), ncol=min(len(seen), 4), fontsize=8,
                   frameon=False)


def label_axes(ax, xlabel: str, ylabel: str, legend: bool = True):
    """Axis labels, a light grid and (optionally) a small legend."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(fontsize=8)
    return ax


def _as_written(fig) -> None:
    """Every title, label and legend text of ``fig`` shown as written: they carry names from
    files (study titles, variant names), so control characters go and a '$' is a dollar
    sign, not mathtext (an unbalanced one made savefig raise).  Tick labels keep their
    mathtext (a log axis writes 10^k with it): the formatter sets them at draw time."""
    ticks = {id(t) for ax in fig.axes for t in (*ax.get_xticklabels(), *ax.get_yticklabels())}
    for text in fig.findobj(matplotlib.text.Text):
        if id(text) not in ticks:
            text.set_text(plain(text.get_text()).replace("$", r"\$"))


def save_figure(fig, path, title: str | None = None, svg: bool = False) -> None:
    """Write a figure as PNG (or SVG when the path says so; with ``svg`` both, the SVG
    beside) atomically, then close it.  Legends drawn inside the axes become one legend below
    them (``legend_below``).  No date in the metadata and fixed SVG ids, so the same figure
    gives the same bytes."""
    if title:
        fig.suptitle(title, fontsize=10)
    if any(ax.get_legend() is not None for ax in fig.axes):
        legend_below(fig)       # a legend inside the axes covers data (issue 19, item 7)
    _as_written(fig)
    fig.tight_layout()
    path = str(path)
    targets = [path] + ([path[:-4] + ".svg"] if svg and path.endswith(".png") else [])
    for target in targets:
        buf = io.BytesIO()
        fmt = "svg" if target.endswith(".svg") else "png"
        # SVG text kept as text (searchable, a tenth faster than glyph paths)
        with matplotlib.rc_context({"svg.hashsalt": "gyrodesign", "svg.fonttype": "none"}):
            # a figure legend below the axes (``legend_below``) is kept in the frame
            fig.savefig(buf, format=fmt, dpi=120, bbox_inches="tight" if fig.legends else None,
                        metadata={"Date": None} if fmt == "svg" else None)
        atomic_write_bytes(target, buf.getvalue())
    plt.close(fig)
