"""The figures script draws every promised PNG from a trace, and refuses bad traces."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, run_mil

matplotlib = pytest.importorskip("matplotlib")
PNGS = ["states.png", "phase.png", "control.png", "perturbation.png", "estimates.png",
        "wheel.png", "torque_speed.png"]
# the drive at its current limit now and then, the momentum loop leaning
LIMITED = ("paper_constant_60s", "--duration", "15", "--set", "motor.current_max_a=2.0")


def _figures(*args):
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "tools"))
    return subprocess.run([sys.executable, "-m", "iwip_tools.figures", *args],
                          capture_output=True, text=True, env=env, cwd=ROOT)


def test_all_figures_drawn(tmp_path):
    trace = tmp_path / "paper_sine.csv"
    run_mil("paper_sine", "--trace", str(trace))
    r = _figures(str(trace), "--out", str(tmp_path / "fig"))
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == [str(tmp_path / "fig" / n) for n in PNGS]
    import matplotlib.image as mpimg
    for name in PNGS:
        p = tmp_path / "fig" / name
        img = mpimg.imread(p)
        assert img.shape[0] > 300 and img.shape[1] > 300
        # not a blank canvas: many distinct colours were drawn
        assert len(np.unique(img.reshape(-1, img.shape[-1])[::97], axis=0)) > 20


def test_module_docstring_lists_every_png():
    from iwip_tools import figures
    for name in PNGS:
        assert f"  {name}" in figures.__doc__, name
    assert len(figures.FIGURES) == len(PNGS)


@pytest.fixture
def drawn(monkeypatch, tmp_path):
    """Run a figure function in-process; return {png name: the figure} before
    it is closed."""
    from iwip_tools import figures
    figs = {}
    real = figures._save

    def keep(fig, out, name):
        figs[name] = fig  # closing it (pyplot) leaves the Figure and its artists
        return real(fig, out, name)
    monkeypatch.setattr(figures, "_save", keep)
    return figs


def _trace(tmp_path, *args):
    from iwip_tools import trace
    p = tmp_path / "run.csv"
    _, summary = run_mil(*args, "--trace", str(p))
    return trace.load(str(p)), trace.record(str(p)), summary


def _hlines(ax):
    """y of the horizontal lines drawn across the axes (axhline)."""
    out = []
    for ln in ax.get_lines():
        y = np.asarray(ln.get_ydata(), float)
        x = np.asarray(ln.get_xdata(), float)
        if len(y) == 2 and y[0] == y[1] and list(x) == [0.0, 1.0]:
            out.append(float(y[0]))
    return sorted(out)


def test_wheel_figure_draws_the_speed_limit_and_shades_the_limited_periods(tmp_path, drawn):
    from iwip_tools import figures
    d, rec, summary = _trace(tmp_path, *LIMITED)
    lim = rec["drive"]["wheel_speed_limit_rad_s"]
    assert lim == pytest.approx(summary["wheel_speed_limit_rad_s"])
    figures.fig_wheel(d, str(tmp_path), "x", rec["drive"])
    limited = (d["drive_bits"].astype(int) & 0x0C) != 0
    assert limited.any()
    wheel, current = drawn["wheel.png"].axes
    assert _hlines(wheel) == pytest.approx([-lim, -0.8 * lim, 0.8 * lim, lim])
    labels = wheel.get_legend_handles_labels()[1]
    assert any("667 rad/s" in s for s in labels) and "80% of it" in labels
    assert "drive at current/voltage limit" in labels
    # the wheel speed itself, in rad/s, with its peak in the legend
    speed = [ln for ln in wheel.get_lines() if ln.get_label().startswith(r"$\dot\theta_2$")]
    assert len(speed) == 1 and np.allclose(speed[0].get_ydata(), d["theta2_dot"])
    peak = np.max(np.abs(d["theta2_dot"]))
    assert f"peak |$\\dot\\theta_2$| {peak:.0f} rad/s, {peak / lim:.0%} of the limit" \
        in speed[0].get_label()
    # the shaded spans cover exactly the limited periods [t, t + Te)
    spans = figures._limited_spans(d)
    covered = np.zeros(len(d), bool)
    for t0, t1 in spans:
        covered |= (d["t"] >= t0 - 1e-9) & (d["t"] < t1 - 1e-9)
    assert np.array_equal(covered, limited)
    assert len(wheel.patches) == len(spans) == len(current.patches)
    # the motor current against its limit (2.0 A set by LIMITED)
    assert _hlines(current) == pytest.approx([-2.0, 2.0])
    assert current.get_ylabel() == "motor current $i$ [A]"
    # the tracking panel: reference + lean, dashed, where the firmware leaned
    figures.fig_states(d, str(tmp_path), "x", rec["drive"])
    assert np.count_nonzero(d["lean"]) > 0
    ax = drawn["states.png"].axes[0]
    lean = [ln for ln in ax.get_lines() if ln.get_label() == "reference + lean"]
    assert len(lean) == 1 and lean[0].get_linestyle() == "--"
    assert np.allclose(lean[0].get_ydata(), (d["theta1_ref"] + d["lean"]) * 180 / np.pi)


def test_ideal_trace_has_no_limit_lines_and_no_lean(tmp_path, drawn):
    from iwip_tools import figures
    d, rec, _ = _trace(tmp_path, "ideal_sine")
    assert rec["drive"]["wheel_speed_limit_rad_s"] == math.inf
    figures.fig_states(d, str(tmp_path), "x", rec["drive"])
    figures.fig_wheel(d, str(tmp_path), "x", rec["drive"])
    # the ideal drive: no limit, no motor current panel, nothing shaded
    assert len(drawn["wheel.png"].axes) == 1
    assert _hlines(drawn["wheel.png"].axes[0]) == []
    assert not drawn["wheel.png"].axes[0].patches
    labels = [ln.get_label() for ln in drawn["states.png"].axes[0].get_lines()]
    assert "reference + lean" not in labels and "reference" in labels


def test_torque_speed_envelope_and_points(tmp_path, drawn):
    from iwip_tools import figures
    d, rec, _ = _trace(tmp_path, *LIMITED)
    drv = rec["drive"]
    figures.fig_torque_speed(d, str(tmp_path), "x", drv)
    assert os.path.exists(tmp_path / "torque_speed.png")
    ax = drawn["torque_speed.png"].axes[0]
    kt, r, vbus, imax = (drv[k] for k in ("kt_nm_per_a", "resistance_ohm", "vbus_v",
                                          "current_max_a"))
    assert _hlines(ax) == pytest.approx([-kt * imax * 1e3, 0.0, kt * imax * 1e3])
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    up = lines[r"supply $K_t(v_{bus} - K_t\omega)/R$"]
    lo = lines[r"supply $-K_t(v_{bus} + K_t\omega)/R$"]
    w = np.asarray(up.get_xdata())
    assert w[0] == pytest.approx(-1.1 * vbus / kt) and w[-1] == pytest.approx(1.1 * vbus / kt)
    assert np.allclose(up.get_ydata(), kt * (vbus - kt * w) / r * 1e3)
    assert np.allclose(lo.get_ydata(), -kt * (vbus + kt * w) / r * 1e3)
    # the operating points: t_motor of row k against the wheel speed of row k + 1
    pts = np.vstack([c.get_offsets() for c in ax.collections if c.get_label() in
                     ("operating points", "at current/voltage limit")])
    assert len(pts) == len(d) - 1
    want = np.column_stack([d["theta2_dot"][1:], d["t_motor"][:-1] * 1e3])
    assert np.allclose(np.sort(pts, axis=0), np.sort(want, axis=0))
    red = [c for c in ax.collections if c.get_label() == "at current/voltage limit"][0]
    assert len(red.get_offsets()) == np.count_nonzero(d["drive_bits"][:-1].astype(int) & 0x0C)
    # the limit was hit within those periods: at their ends the torque is at
    # it or just off it; elsewhere it is below
    lim = kt * imax * 1e3
    at = np.abs(np.asarray(red.get_offsets())[:, 1])
    assert np.all(at <= lim * (1 + 1e-9)) and np.all(at > 0.95 * lim)
    assert np.mean(np.isclose(at, lim, rtol=1e-9)) > 0.5
    blue = [c for c in ax.collections if c.get_label() == "operating points"][0]
    assert np.all(np.abs(np.asarray(blue.get_offsets())[:, 1]) < lim)


def test_torque_speed_of_the_ideal_drive_says_no_envelope(tmp_path, drawn):
    from iwip_tools import figures
    d, rec, _ = _trace(tmp_path, "ideal_sine")
    figures.fig_torque_speed(d, str(tmp_path), "x", rec["drive"])
    ax = drawn["torque_speed.png"].axes[0]
    assert ax.get_legend().get_title().get_text() == "ideal drive: no envelope"
    assert not [ln for ln in ax.get_lines() if "supply" in ln.get_label()]
    assert sum(len(c.get_offsets()) for c in ax.collections) == len(d) - 1


def test_bad_traces_exit_2(tmp_path):
    missing = _figures(str(tmp_path / "nope.csv"), "--out", str(tmp_path))
    assert missing.returncode == 2 and "cannot read" in missing.stderr
    wrong = tmp_path / "wrong.csv"
    wrong.write_text("a,b\n1,2\n")
    r = _figures(str(wrong), "--out", str(tmp_path))
    assert r.returncode == 2 and "missing columns" in r.stderr
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    r = _figures(str(empty), "--out", str(tmp_path))
    assert r.returncode == 2


def test_an_older_trace_without_the_drive_columns_still_draws(tmp_path):
    """A trace of before the motor model: no drive line, c2 the command."""
    from iwip_tools import trace
    src = tmp_path / "new.csv"
    run_mil("ideal_sine", "--trace", str(src), "--duration", "1")
    d = trace.load(str(src))
    keep = [c for c in d.dtype.names if c not in
            ("i_motor", "v_motor", "t_motor", "drive_bits", "lean", "wheel_err")]
    old = tmp_path / "old.csv"
    with open(old, "w") as f:
        f.write(",".join(keep) + "\n")
        for row in d:
            f.write(",".join(repr(float(row[c])) for c in keep) + "\n")
    r = _figures(str(old), "--out", str(tmp_path / "fig"))
    assert r.returncode == 0, r.stderr
    for name in PNGS:
        assert (tmp_path / "fig" / name).exists()


def test_a_torn_last_row_is_dropped_with_a_warning(tmp_path, capsys):
    """kill -9 of a running iwip-sim leaves TRACE.part with a half-written last
    row: the loader returns the complete rows and says so; a bad row inside the
    file is still an error."""
    from iwip_tools import trace
    src = tmp_path / "full.csv"
    run_mil("ideal_sine", "--trace", str(src), "--duration", "1")
    text = src.read_text()
    full = trace.load(str(src))
    capsys.readouterr()
    torn = tmp_path / "torn.csv.part"
    torn.write_text(text[:-1][: text[:-1].rfind("\n") + 12])  # 11 chars of the last row
    d = trace.load(str(torn))
    assert len(d) == len(full) - 1
    assert np.array_equal(d["theta1"], full["theta1"][:-1])
    assert "dropped a torn last row" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    lines = text.splitlines(keepends=True)
    lines[-5] = lines[-5][:11] + "\n"
    bad.write_text("".join(lines))
    with pytest.raises(trace.TraceError, match="malformed"):
        trace.load(str(bad))
    r = _figures(str(torn), "--out", str(tmp_path / "fig"))
    assert r.returncode == 0 and "torn last row" in r.stderr, r.stderr


def _all_drawn(tmp_path, drawn, *scenario):
    """Every figure of one MIL trace, drawn in-process: {png: Figure}."""
    from iwip_tools import figures
    trace = tmp_path / "t.csv"
    run_mil(*scenario, "--trace", str(trace))
    assert figures.main([str(trace), "--out", str(tmp_path / "fig")]) == 0
    return drawn


def _curves(ax):
    """(x, y) arrays of the data curves and scatters in ax (not the axhline/axvline
    rules, whose x or y is in axes coordinates)."""
    out = []
    for ln in ax.get_lines():
        x, y = np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)
        if len(x) == 2 and (list(x) == [0.0, 1.0] or list(y) == [0.0, 1.0]):
            continue
        out.append((x, y))
    for c in ax.collections:
        off = np.asarray(c.get_offsets(), float)
        if off.ndim == 2 and len(off) > 1:
            out.append((off[:, 0], off[:, 1]))
    return out


def test_help_lists_exactly_the_pngs_written(tmp_path):
    trace = tmp_path / "paper_sine.csv"
    run_mil("paper_sine", "--trace", str(trace))
    h = _figures("--help")
    assert h.returncode == 0
    listed = [w for w in h.stdout.split() if w.endswith(".png")]
    r = _figures(str(trace), "--out", str(tmp_path / "fig"))
    assert r.returncode == 0, r.stderr
    written = sorted(os.listdir(tmp_path / "fig"))
    assert listed == PNGS and sorted(listed) == written
    assert "wheel.png" in written


@pytest.mark.parametrize("scenario", ["paper_sine", "ideal_sine"])
def test_one_unit_per_axis_family_on_every_axis(tmp_path, drawn, scenario):
    """Every axis says its unit in brackets; the pendulum's angles in deg, deg/s,
    deg/s^2 wherever they are drawn, the wheel's speed in rad/s, and no figure
    mixes rad and deg."""
    figs = _all_drawn(tmp_path, drawn, scenario)
    assert sorted(figs) == sorted(PNGS)
    units = {"[deg]", "[deg/s]", "[deg/s$^2$]", "[rad/s]", "[mN m]", "[A]", "[s]", "[%]", "[1]"}
    for png, fig in figs.items():
        seen = set()
        for ax in fig.axes:
            for label in (ax.get_xlabel(), ax.get_ylabel()):
                if not label and ax.get_shared_x_axes().get_siblings(ax) != [ax]:
                    continue  # an inner axis of a shared column: labelled below
                if not label and png == "control.png" and label == ax.get_ylabel():
                    continue  # the histogram shares the Psi zoom's y axis
                got = [u for u in units if u in label]
                assert len(got) == 1, (png, label)
                seen.add(got[0])
        if png in ("wheel.png", "torque_speed.png"):
            assert not seen & {"[deg]", "[deg/s]", "[deg/s$^2$]"}, (png, seen)
        else:
            assert "[rad/s]" not in seen, (png, seen)
        assert not any("rad" in s for s in seen) or png in ("wheel.png", "torque_speed.png")
    # the pendulum's rate axis is in deg/s and holds theta1' * 180/pi
    from iwip_tools import trace
    d = trace.load(str(tmp_path / "t.csv"))
    rate = figs["states.png"].axes[1]
    assert rate.get_ylabel().endswith("[deg/s]")
    ach = [ln for ln in rate.get_lines() if ln.get_label() == "achieved"][0]
    assert np.allclose(ach.get_ydata(), d["theta1_dot"] * 180 / np.pi)
    ph = figs["phase.png"].axes[0]
    assert ph.get_xlabel().endswith("[deg]") and ph.get_ylabel().endswith("[deg/s]")


def test_legends_are_off_the_data(tmp_path, drawn):
    """No plotted point of a figure falls inside any of its legends (display
    coordinates, after drawing), and no legend overlaps an axes."""
    figs = _all_drawn(tmp_path, drawn, "paper_sine")
    n = 0
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    for png, fig in figs.items():
        r = FigureCanvasAgg(fig).get_renderer()  # pyplot's close left a bare canvas
        fig.draw(r)
        for ax in fig.axes:
            leg = ax.get_legend()
            if leg is None:
                continue
            n += 1
            box = leg.get_window_extent(r)
            for other in fig.axes:
                assert not box.overlaps(other.get_window_extent(r)), (png, ax.get_ylabel())
                for x, y in _curves(other):
                    ok = np.isfinite(x) & np.isfinite(y)
                    xy = other.transData.transform(np.column_stack([x[ok], y[ok]]))
                    inside = ((xy[:, 0] > box.x0) & (xy[:, 0] < box.x1)
                              & (xy[:, 1] > box.y0) & (xy[:, 1] < box.y1))
                    assert not inside.any(), (png, ax.get_ylabel(), other.get_ylabel())
    assert n >= 12  # every panel with more than one thing drawn has one


def test_no_panel_is_drawn_twice(tmp_path, drawn):
    """No two panels, in one figure or across figures, plot the same curves."""
    figs = _all_drawn(tmp_path, drawn, "paper_sine")
    seen = {}
    for png, fig in figs.items():
        for i, ax in enumerate(fig.axes):
            sig = tuple(sorted(np.round(y[np.isfinite(y)], 9).tobytes() for _, y in _curves(ax)))
            if not sig:
                continue
            assert sig not in seen, (png, i, ax.get_ylabel(), seen.get(sig))
            seen[sig] = (png, i, ax.get_ylabel())
    assert len(seen) >= 12


def test_titles_say_what_is_drawn(tmp_path, drawn):
    figs = _all_drawn(tmp_path, drawn, "paper_sine")
    titles = {png: " ".join(a.get_title() for a in f.axes) for png, f in figs.items()}
    assert "estimates against the truth" in titles["estimates.png"]
    assert "estimation errors" not in titles["estimates.png"]
    assert "wheel speed" in titles["wheel.png"] and "speed limit" in titles["wheel.png"]
    assert "perturbation" in titles["perturbation.png"]
    assert "tracking error" in titles["perturbation.png"]
    assert "phase portrait" in titles["phase.png"]
    for png, t in titles.items():
        assert t.startswith("paper_sine: "), (png, t)


def test_psi_is_a_zoom_and_a_histogram_not_a_band(tmp_path, drawn):
    """control.png's Psi: a PSI_ZOOM_S window drawn period by period (each sample a
    marker) and the distribution of the whole run, shares summing to 100 %."""
    from iwip_tools import figures, trace
    figs = _all_drawn(tmp_path, drawn, "paper_constant_60s")
    d = trace.load(str(tmp_path / "t.csv"))
    ax = figs["control.png"].axes
    zoom = [a for a in ax if a.get_ylabel().startswith(r"$\Psi$")]
    hist = [a for a in ax if a.get_xlabel() == "share of periods [%]"]
    assert len(zoom) == 1 and len(hist) == 1
    z, h = zoom[0], hist[0]
    x0, x1 = z.get_xlim()
    assert x1 - x0 == pytest.approx(figures.PSI_ZOOM_S)
    (ln,) = z.get_lines()
    assert ln.get_marker() == "." and len(ln.get_xdata()) <= 101
    sel = (d["t"] >= x0) & (d["t"] <= x1)
    assert np.allclose(ln.get_ydata(), d["psi"][sel])
    bars = h.patches
    assert len(bars) == 40
    assert sum(b.get_width() for b in bars) == pytest.approx(100.0)
    ys = [b.get_y() for b in bars]
    assert min(ys) == pytest.approx(-1.0) and max(b.get_y() + b.get_height() for b in bars) \
        == pytest.approx(1.0)
    # the zoom's window is shaded on the u and torque panels
    shaded = [a for a in ax if a not in (z, h) and a.patches]
    assert len(shaded) == 2
    for a in shaded:
        span = a.patches[0]  # axvspan: a Rectangle, x in data, y in axes coordinates
        assert (span.get_x(), span.get_x() + span.get_width()) == pytest.approx((x0, x1))
