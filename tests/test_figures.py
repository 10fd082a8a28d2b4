import numpy as np

from insertkit.evaluation.figures import plot_insertion_traces, plot_wrench_traces


def test_wrench_figure(tmp_path):
    t = np.linspace(0, 3, 300)
    w = np.zeros((300, 6))
    w[:, 2] = 9 * (1 - np.exp(-t))
    out = plot_wrench_traces({"gac": (t, w), "stiffness": (t, 2 * w)}, tmp_path / "a" / "f3.png", predicted_force_n=9, force_limit_n=30)
    assert out.exists() and out.stat().st_size > 20_000


def test_trace_figure(tmp_path):
    runs = [{"attempt_xy": [[0.006, 0.004], [0.004, 0.002], [0.0, 0.0]], "success": True}, {"attempt_xy": [[-0.008, 0.001]], "success": False}]
    out = plot_insertion_traces(runs, tmp_path / "t.png", hole_radius_m=0.011, peg_radius_m=0.010)
    assert out.exists() and out.stat().st_size > 10_000
