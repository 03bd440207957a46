"""Figures with user text in them: a dollar sign is a dollar sign."""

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
    assert ax.get_legend().get_texts()[0].get_text() == r"a \$5 rotor"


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
