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
