"""Sweep figures: the ratio table behind the heat maps, and that the figures draw."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from apfc.sweep import plots  # noqa: E402


def synthetic_rows():
    """E_A = (1 + x) * y for the PID and (1 + x) * y * c for the adaptive law, c = x - y:
    the ratio adaptive / PID is x - y; one adaptive run diverged."""
    rows = []
    for x in (1.0, 2.0, 3.0):
        for y in (0.1, 0.2):
            for controller, factor in (("pid", 1.0), ("adaptive", x - y)):
                diverged = controller == "adaptive" and x == 3.0 and y == 0.2
                rows.append({"run_id": f"{x}-{y}-{controller}", "x": x, "y": y,
                             "controller": controller, "plant": "pinocchio",
                             "status": "diverged" if diverged else "ok", "message": "",
                             "E_A": np.nan if diverged else (1 + x) * y * factor,
                             "friction_share": 0.1, "wall_time_s": 0.01, "worker": "w"})
    return pd.DataFrame(rows)


def test_ratio_table_divides_per_point_and_leaves_diverged_points_empty():
    table = plots.ratio_table(synthetic_rows(), "x", "y", "adaptive", "pid")
    assert list(table.columns) == [1.0, 2.0, 3.0] and list(table.index) == [0.1, 0.2]
    for y in table.index:
        for x in table.columns:
            if (x, y) == (3.0, 0.2):
                assert np.isnan(table.loc[y, x])
            else:
                assert table.loc[y, x] == pytest.approx(x - y)


def test_the_figures_draw(tmp_path):
    frame = synthetic_rows()
    figure = plots.ratio_maps(frame, "x", "y", [("adaptive", "pid")], "x", "y", marks=[(0, 0)])
    assert plots.save(figure, tmp_path / "map.png").endswith("map.png")
    figure = plots.distributions({"a": frame}, ("pid", "adaptive"))
    labels = [t.get_text() for t in figure.axes[0].get_xticklabels()]
    assert "16.7 % diverged" in labels[1]  # 1 of 6 adaptive runs
    plots.save(figure, tmp_path / "dist.png")
    assert (tmp_path / "map.png").stat().st_size > 0 and (tmp_path / "dist.png").stat().st_size > 0


def test_colorbar_ticks_the_log_ratio_scale_at_fixed_values():
    import matplotlib.pyplot as plt

    table = plots.ratio_table(synthetic_rows(), "x", "y", "adaptive", "pid")
    figure, axes = plt.subplots(1, 2)
    image = plots.heatmap(axes[0], table, "t", "x", "y")
    bar = plots.colorbar(figure, image, axes, "ratio")
    assert bar.ax.get_ylabel() == "ratio"
    np.testing.assert_allclose(bar.get_ticks(), [1 / 30, 0.1, 0.3, 1, 3, 10, 30])
    figure.canvas.draw()
    assert [t.get_text() for t in bar.ax.get_yticklabels()] == [
        "0.0333", "0.1", "0.3", "1", "3", "10", "30"]
    assert len(bar.ax.yaxis.get_minorticklocs()) == 0
    plt.close(figure)
