"""lfpid.book.plots: every public figure function draws what it is given on small synthetic inputs."""
import inspect

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from lfpid import responseplot, schedule
from lfpid.book import plots, transferplot
from lfpid.labels import convergence_band
from lfpid.rate import DT
from lfpid.released import Factor
from lfpid.worth import quartile_band
from lfpid.trace import Trace

RNG_SEED = 7


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def _drawn(ax) -> int:
    """Artists drawn in an axes: lines, collections (scatter, contour, fill), patches (bars, hist), images."""
    return len(ax.lines) + len(ax.collections) + len(ax.patches) + len(ax.images)


def _check(fig, axes: int | None = None):
    assert isinstance(fig, matplotlib.figure.Figure)
    if axes is not None:
        assert len(fig.axes) == axes
    for ax in fig.axes:
        assert _drawn(ax) > 0, ax.get_title() or ax.get_xlabel()
    fig.canvas.draw()                                         # renders without error
    return fig


def _trace(rng, steps=50, n=3, revolute=(True, True, False)):
    q_ref = rng.normal(0, 0.3, (steps, n))
    return Trace(q_ref, q_ref + rng.normal(0, 0.01, (steps, n)), rng.normal(0, 1, (steps, n)), None, True, steps,
                 np.array(revolute))


FIGURE_MODULES = (plots, transferplot, responseplot)


def _figures():
    return [f for m in FIGURE_MODULES for name, f in inspect.getmembers(m, inspect.isfunction)
            if f.__module__ == m.__name__ and not name.startswith("_")]


def test_every_public_function_has_a_smoke_test():
    public = {f.__name__ for f in _figures()}
    tested = {name[len("test_"):] for name in globals() if name.startswith("test_")} & public
    assert public == tested, public - tested


def test_memberships():
    fig = _check(plots.memberships(schedule.membership_curves()), axes=3)
    for ax in fig.axes:
        assert len(ax.lines) == 3
        assert max(line.get_ydata().max() for line in ax.lines) == pytest.approx(1.0)


def test_gain_surface():
    g = np.linspace(-2, 2, 9)
    e, de = np.meshgrid(g, g)
    fig = _check(plots.gain_surface(schedule.GainSurface(e, de, np.stack([0.1 * e, -0.1 * e, 0.2 * de]))))
    assert len(fig.axes) == 4                                 # K_p, K_i, K_d and the colour bar
    assert all(len(ax.collections) > 0 for ax in fig.axes[:3])


def test_tracking_errors():
    rng = np.random.default_rng(RNG_SEED)
    traces = {"franka": {"PID": _trace(rng), "LF-PID": _trace(rng)}, "kuka": {"PID": _trace(rng)}}
    fig = _check(plots.tracking_errors(traces), axes=2)
    assert [len(ax.lines) for ax in fig.axes] == [2, 1]
    np.testing.assert_allclose(fig.axes[1].lines[0].get_xdata(), np.arange(50) * DT)


def test_factor_histograms():
    rng = np.random.default_rng(RNG_SEED)
    recs = [{"factors": {k: float(v) for k, v in zip(plots.FACTOR_LABELS, rng.uniform(0.8, 1.2, 5))}}
            for _ in range(12)]
    fig = _check(plots.factor_histograms({"pre-filter": recs, "post-filter": recs[:8]}, bins=4),
                 axes=len(plots.FACTOR_LABELS))
    assert all(len(ax.patches) == 2 * 4 for ax in fig.axes)


@pytest.mark.parametrize("log", [False, True])
def test_per_robot_histogram(log):
    rng = np.random.default_rng(RNG_SEED)
    fig = _check(plots.per_robot_histogram({"franka": rng.uniform(1, 9, 10), "kuka": rng.uniform(2, 5, 6)},
                                           "RMSE (deg)", bins=5, log=log), axes=1)
    assert len(fig.axes[0].patches) == 10
    assert fig.axes[0].get_xscale() == ("log" if log else "linear")


def test_convergence():
    rng = np.random.default_rng(RNG_SEED)
    hist = {r: [np.minimum.accumulate(rng.uniform(1, 10, m)).tolist() for m in (20, 18, 25)]
            for r in ("franka", "kuka")}
    fig = _check(plots.convergence({r: convergence_band(h) for r, h in hist.items()}), axes=1)
    ax = fig.axes[0]
    assert len(ax.lines) == 2 and len(ax.collections) == 2
    assert len(ax.lines[0].get_xdata()) == 18                 # the shortest history


def test_pca_projection():
    rng = np.random.default_rng(RNG_SEED)
    z = rng.normal(size=(8, 2))
    kept = np.array([True, True, False, True, True, True, False, True])
    fig = _check(plots.pca_projection(z, ["franka"] * 4 + ["kuka"] * 4, kept), axes=1)
    # one scatter of kept variants per robot, one of crosses per robot with a rejected one
    assert len(fig.axes[0].collections) == 4
    assert sum(len(c.get_offsets()) for c in fig.axes[0].collections) == 8


def test_training_curves():
    h = {"train_loss": [1.0, 0.5, 0.3], "val_loss": [1.2, 0.6, 0.7], "best_epoch": 1}
    fig = _check(plots.training_curves({"joint": h, "dof": h}), axes=1)
    assert len(fig.axes[0].lines) == 2 * 3                    # train, validation and the best epoch, per model


def test_prediction_vs_label():
    rng = np.random.default_rng(RNG_SEED)
    label = rng.uniform(size=30)
    fig = _check(plots.prediction_vs_label(label + rng.normal(0, 0.05, 30), label, ["a"] * 10 + ["b"] * 20), axes=1)
    assert len(fig.axes[0].collections) == 2 and len(fig.axes[0].lines) == 1


def test_ppo_dashboard():
    steps = np.arange(1, 4) * 1024
    rng = np.random.default_rng(RNG_SEED)
    df = pd.DataFrame({"time/total_timesteps": steps,
                       **{col: rng.uniform(0.1, 1.0, 3) for _, col in plots.DASHBOARD}})
    df.loc[0, "train/value_loss"] = np.nan                    # SB3 logs no update before the first rollout
    fig = _check(plots.ppo_dashboard({"franka": df, "laikago": df}), axes=8)
    assert all(len(ax.lines) == 2 for ax in fig.axes)
    entropy = fig.axes[3].lines[0]
    np.testing.assert_allclose(entropy.get_ydata(), -df["train/entropy_loss"])   # the entropy, not its loss
    assert len(fig.axes[1].lines[0].get_xdata()) == 2         # the NaN row is dropped


def test_adaptation_panels():
    rng = np.random.default_rng(RNG_SEED)
    before = rng.normal(0, 2.0, (2, 40, 3))
    after = before * 0.8
    rows = [{"name": f"j{k}", "Meta-LF-PID": 2.0, "Meta-LF-PID+RL": 1.6, "improvement (%)": 20.0} for k in (1, 2, 3)]
    fig = _check(plots.adaptation_panels(before, after, rows, DT), axes=5)   # 4 panels + twin axis
    bars = fig.axes[2].patches
    assert len(bars) == 6 and [b.get_height() for b in bars] == [2.0] * 3 + [1.6] * 3
    improvement = fig.axes[4].lines[0].get_ydata()
    np.testing.assert_allclose(improvement, 20.0)


def test_ceiling():
    fig = _check(plots.ceiling({"franka": np.array([2.0, 5.0, 9.0]), "laikago": np.array([1.0, 3.0])},
                               {"franka": np.array([10.0, 5.0, -1.0]), "laikago": np.array([0.5, 0.1])}), axes=1)
    assert len(fig.axes[0].collections) == 2
    assert fig.axes[0].get_xlabel() == "Meta-LF-PID per-joint MAE (deg)"
    cv = plots.ceiling({"franka": np.array([0.3])}, {"franka": np.array([2.0])}, x_label="CV of per-joint MAE")
    assert cv.axes[0].get_xlabel() == "CV of per-joint MAE"            # chapter 07 draws the CV, not the MAE


def test_robustness_panels():
    scenarios = ["none", "random_force", "payload", "param_uncertainty", "mixed"]
    rep = pd.DataFrame({"Meta-LF-PID": [7.5, 25.8, 67.1, 35.9, 88.0], "Meta-LF-PID+RL": [6.3, 25.0, 61.7, 29.0, 82.4]},
                       index=scenarios)
    rep["improvement (%)"] = 100 * (rep["Meta-LF-PID"] - rep["Meta-LF-PID+RL"]) / rep["Meta-LF-PID"]
    rng = np.random.default_rng(RNG_SEED)
    per_seed = pd.DataFrame(rng.normal(5, 2, (12, 5)), index=range(12), columns=scenarios)
    average = per_seed.mean(axis=1)
    average[5] = np.nan                                               # a failed seed
    fig = _check(plots.robustness_panels(rep, per_seed, average, rep_seed=3), axes=4)
    assert len(fig.axes[0].patches) == 10 and len(fig.axes[1].patches) == 5
    assert fig.axes[2].get_title() == "(c) all seeds, 1 failed (not shown)"
    assert list(fig.axes[2].lines[0].get_xdata()) == [average[3]] * 2


def test_decomposition():
    def rows(maes):
        return [Factor(f"s{k}", {}, {}, "book" if k < 2 else "released", m, True, 1, []) for k, m in enumerate(maes)]
    fig = _check(plots.decomposition({"franka": rows([0.2, 2.0, 3.9, float("nan"), 3.7]),
                                      "laikago": rows([0.2, 0.3, 0.3, 0.2])}, paper={"franka": 7.51}), axes=2)
    franka = fig.axes[0]
    heights = [p.get_height() for p in franka.patches]
    np.testing.assert_allclose(heights, [0.2, 2.0, 3.9, np.nan, 3.7])
    assert franka.patches[0].get_facecolor() != franka.patches[2].get_facecolor()       # the metric's colour
    stopped, paper = franka.lines[0], franka.lines[1]
    assert list(stopped.get_xdata()) == [3] and list(paper.get_ydata()) == [7.51, 7.51]
    assert len(fig.axes[1].lines) == 1 and len(fig.axes[1].lines[0].get_xdata()) == 0     # nothing stopped, no paper line


def test_rl_settings():
    rows = [{"platform": p, "setting": s, "adapted": a, "improvement (%)": i}
            for p, s, a, i in (("franka", "paper", "scales", 16.6), ("franka", "book", "scales", 4.3),
                               ("franka", "released", "gains", -0.1), ("franka", "released", "scales", 0.5),
                               ("laikago", "paper", "scales", 2.1), ("laikago", "book", "scales", -0.2))]
    fig = _check(plots.rl_settings(rows), axes=2)
    np.testing.assert_allclose([p.get_height() for p in fig.axes[0].patches], [16.6, 4.3, -0.1, 0.5])
    assert len(fig.axes[1].patches) == 2
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()][2] == "released\ngains"
    colours = [p.get_facecolor() for p in fig.axes[0].patches]
    assert colours[2] == colours[3] != colours[1] != colours[0]           # one colour per setting


def test_ratio_ecdf():
    ratios = {"Meta-LF-PID": np.array([0.8, 1.5, 3.0, np.inf]), "default PID": np.array([5.0, 9.0, np.nan, 12.0])}
    fig = _check(transferplot.ratio_ecdf(ratios, 2.0), axes=1)
    lines = fig.axes[0].lines
    assert len(lines) == 3 and lines[2].get_xdata()[0] == 2.0                 # two curves and the goal
    meta_y = lines[0].get_ydata()
    assert np.nanmax(meta_y) == 0.75                                         # a failed robot keeps it below 1
    assert np.nanmax(lines[1].get_ydata()) == 1.0                            # nan (DE failed) is left out


def test_ratio_by_feature():
    import pandas as pd
    df = pd.DataFrame({"DOF": [3, 6, 9], "friction max": [0.0, 0.1, 2.0], "A /DE": [1.2, np.inf, 0.9],
                       "B /DE": [4.0, 5.0, 6.0]})
    fig = _check(transferplot.ratio_by_feature(df, ["A", "B"]), axes=2)
    crosses = [c for c in fig.axes[0].collections if len(c.get_offsets())]
    assert sorted(len(c.get_offsets()) for c in crosses) == [1, 2, 3]         # A: 2 finite + 1 failed; B: 3


def test_budget_curves():
    rng = np.random.default_rng(RNG_SEED)
    x = np.array([8, 16, 40, 232])
    starts = ("warm at the prediction", "warm at the default PID", "DE from scratch")
    ratios = {s: np.minimum.accumulate(rng.uniform(1, 5, (6, x.size)), axis=1) for s in starts}
    ratios[starts[2]][0, 0] = np.nan                                          # a robot without a value there
    bands = {s: quartile_band(r) for s, r in ratios.items()}
    fig = _check(transferplot.budget_curves(bands, x, zero_shot=quartile_band(rng.uniform(1, 3, 6))), axes=1)
    ax = fig.axes[0]
    mine = [line for line in ax.lines if line.get_label() in starts]
    assert [line.get_label() for line in mine] == list(starts)                # one line per start
    np.testing.assert_array_equal(mine[0].get_xdata(), x)
    np.testing.assert_allclose(mine[0].get_ydata(), np.median(ratios[starts[0]], axis=0))
    np.testing.assert_allclose(mine[2].get_ydata()[0], np.median(ratios[starts[2]][1:, 0]))  # its NaN left out
    assert ax.get_yscale() == "log"
    assert ax.collections[-1].get_offsets()[0][0] == 0                        # the zero-shot at 0 evaluations
    bare = _check(transferplot.budget_curves({starts[0]: bands[starts[0]]}, x, goal=None), axes=1)
    assert len(bare.axes[0].lines) == 1


def test_every_figure_function_draws_in_the_book_style():
    from lfpid.figstyle import PALETTE, styled
    public = _figures()
    unstyled = [f.__name__ for f in public if not hasattr(f, "__wrapped__")]
    assert public and not unstyled, unstyled
    with plt.rc_context({"figure.facecolor": (1, 1, 1, 0)}):       # the inline backend's transparent default
        fig = plots.memberships(schedule.membership_curves())
        line = fig.axes[0].lines[0]
        assert fig.get_facecolor() == (1.0, 1.0, 1.0, 1.0)
        assert matplotlib.colors.to_hex(line.get_color()) == PALETTE[0].lower()
    assert styled(lambda: plt.rcParams["figure.facecolor"])() == "white"


def test_tracking():
    tr = _trace(np.random.default_rng(0))
    fig = _check(responseplot.tracking(tr, ["a", "b", "c"], np.array([1.0, 2.0, 3.0])), axes=9)
    assert fig.axes[2].get_ylabel() == "torque (N m)" and fig.axes[8].get_ylabel() == "torque (N)"   # c is prismatic
    assert len(fig.axes[5].lines) == 3                        # torque and its two limits


def test_steps():
    from lfpid.response import StepInfo
    t = np.arange(50)
    q_ref = np.zeros((50, 2))
    q_ref[1:, 1] = 0.1
    q = q_ref * (1 - np.exp(-t / 5.0))[:, None]
    tr = Trace(q_ref, q, np.zeros((50, 2)), None, True, 50, np.array([True, True]))
    info = StepInfo("j2", 0.1, 0.05, 0.1, 0.0, 1.0, True)
    fig = _check(responseplot.steps([tr], [info]), axes=1)
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), q[:, 1] / 0.1)
    assert "j2: rise 50 ms" in fig.axes[0].get_legend().get_texts()[0].get_text()
