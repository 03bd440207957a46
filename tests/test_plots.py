"""Figures with user text in them: a dollar sign is a dollar sign."""

from gyrodesign import plots


def test_dollar_signs_in_titles_and_labels_are_text(tmp_path):
    """An unbalanced '$' in a study title or a variant name made savefig raise (mathtext)."""
    fig, axes = plots.new_axes()
    axes[0, 0].plot([0, 1], [0, 1], label="costs $5")
    axes[0, 0].legend()
    plots.save_figure(fig, tmp_path / "f.png", title="a $x title with $ signs $")
    assert (tmp_path / "f.png").read_bytes().startswith(b"\x89PNG")
