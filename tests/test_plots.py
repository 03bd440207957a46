"""Figures: user text stays text (a dollar sign is a dollar sign), legends sit below the axes,
mode names sit on their tracks apart, variant legends carry their units."""

from pathlib import Path

import numpy as np
import pytest

import gyrodesign as gd
from gyrodesign import plots


def test_dollar_signs_in_titles_and_labels_are_text(tmp_path):
    """An unbalanced '$' in a study title or a variant name made savefig raise (mathtext)."""
    fig, axes = plots.new_axes()
    axes[0, 0].plot([0, 1], [0, 1], label="costs $5")
    axes[0, 0].legend()
    plots.save_figure(fig, tmp_path / "f.png", title="a $x title with $ signs $")
    assert (tmp_path / "f.png").read_bytes().startswith(b"\x89PNG")


def test_a_log_axis_keeps_its_powers_of_ten(tmp_path):
    """Tick labels are mathtext (10^k on a log axis): escaping user text must not show them
    as raw '$\\mathdefault{10^{1}}$'."""
    fig, axes = plots.new_axes()
    ax = axes[0, 0]
    ax.plot([1, 10, 100], [1, 2, 3], label="a $5 rotor")
    ax.set_xscale("log")
    ax.legend()
    plots.save_figure(fig, tmp_path / "log.png")
    labels = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
    assert labels and all(t.startswith("$") and "10^" in t for t in labels), labels
    # the legend moved below the axes on saving, its text still as written
    assert ax.get_legend() is None
    assert fig.legends[0].get_texts()[0].get_text() == r"a \$5 rotor"


def test_a_figure_legend_goes_below_the_axes_once_per_label(tmp_path):
    """One legend for the figure, below the axes (never over data), each label once, the
    same style for a variant in every panel; the saved figure keeps it in its frame."""
    fig, axes = plots.new_axes(1, 2, size=(3.0, 2.0))
    for ax in axes[0]:
        for k, name in enumerate(("a", "b")):
            ax.plot([0, 1], [k, k + 1], label=name, **plots.variant_style(k))
        ax.legend()
    plots.legend_below(fig)
    assert all(ax.get_legend() is None for ax in fig.axes)
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["a", "b"]
    assert legend.get_bbox_to_anchor().y0 <= fig.bbox.y0 + 1e-9          # at the bottom edge
    styles = {(line.get_label(), line.get_color(), line.get_linestyle())
              for ax in fig.axes for line in ax.get_lines()}
    assert len(styles) == 2                                            # one look per variant
    plots.save_figure(fig, tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 0


def test_field_labels_name_the_quantity():
    from gyrodesign.vehicle.io import field_label, field_unit

    assert field_label("gyroscope.swing_stiffness") == "swing spring k_s"
    assert field_unit("gyroscope.swing_stiffness") == "N m/rad"
    assert field_label("gyroscope.angular_momentum") == "angular momentum I_g Omega"
    assert field_label("gyroscope.no_such_field") == "gyroscope.no_such_field"


def _naive_places(modes):
    """Each name at its track's fastest oscillation (the placement before issue 19)."""
    out = {}
    for m in modes:
        ev = m.eigenvalues[~np.isnan(m.eigenvalues)]
        j = int(np.argmax(np.abs(ev.imag)))
        out[m.label] = (ev.real[j], abs(ev.imag[j]))
    return out


def _closest(places, modes):
    ev = np.concatenate([m.eigenvalues[~np.isnan(m.eigenvalues)] for m in modes])
    span = np.array([np.ptp(ev.real), np.ptp(np.abs(ev.imag))])
    pts = np.array(list(places.values()))
    d = np.linalg.norm((pts[:, None] - pts[None]) / span, axis=-1)
    np.fill_diagonal(d, np.inf)
    return d.min()


@pytest.mark.parametrize("name, stabiliser", [("reference", "none"), ("scooter", "none"),
                                              ("reference", "passive"), ("scooter", "passive")])
def test_mode_names_on_a_root_locus_sit_on_their_tracks_apart(name, stabiliser):
    """Each name is placed on a point of its own track, and the two closest names are at
    least 3 % of the plotted span apart -- where naming every track at its peak put the real
    roots' names on one spot of the real axis."""
    vehicle = gd.with_stabiliser(gd.load_vehicle(name), stabiliser)
    modes = plots._visible(gd.vehicle_modes(vehicle, np.linspace(0.5, 80.0, 200)), False)
    places = plots.label_places(modes)
    assert set(places) == {m.label for m in modes}
    for m in modes:
        ev = m.eigenvalues[~np.isnan(m.eigenvalues)]
        x, y, _ = places[m.label]
        assert np.min(np.abs(ev.real - x) + np.abs(np.abs(ev.imag) - y)) < 1e-12
    anchors = {name: p[:2] for name, p in places.items()}
    assert _closest(anchors, modes) >= 0.03
    assert _closest(anchors, modes) >= _closest(_naive_places(modes), modes)
    # no two names' text boxes overlap: apart along an axis, or lifted to different lines
    ev = np.concatenate([m.eigenvalues[~np.isnan(m.eigenvalues)] for m in modes])
    span = np.array([np.ptp(ev.real), np.ptp(np.abs(ev.imag))])
    items = list(places.values())
    for i, (x, y, lift) in enumerate(items):
        for u, v, other in items[i + 1:]:
            assert (abs(x - u) >= plots.LABEL_BOX[0] * span[0]
                    or abs(y - v) >= plots.LABEL_BOX[1] * span[1] or lift != other)


def test_a_variant_legend_carries_the_unit_of_the_field_it_sets():
    """"k_s = 160" sets gyroscope.swing_stiffness to 160: its legend says N m/rad; "k_s = 0",
    the free gyroscope with no override, takes its siblings' unit; a factor ("C_a x 0.5",
    which sets no field to 0.5) and a name without a number stay as written."""
    from gyrodesign.studies import load_study

    studies = Path(__file__).resolve().parents[1] / "studies"
    stiffness = load_study(studies / "fig06a_swing_stiffness.toml", design=False)
    assert [stiffness.legend(v.name) for v in stiffness.variants] == [
        "k_s = 0 N m/rad", "k_s = 160 N m/rad", "k_s = 400 N m/rad", "k_s = 1000 N m/rad"]
    axis = load_study(studies / "fig06c_swing_axis.toml", design=False)
    assert axis.legend("alpha = 30") == "alpha = 30 deg"
    trail = load_study(studies / "capsize_pneumatic_trail.toml", design=False)
    assert trail.legend("C_a x 0.5") == "C_a x 0.5"
    assert trail.legend("no aligning moment") == "no aligning moment"
