"""Identification panel on a generated log: estimators in a worker, fits drawn, accept -> INDI
panel, parameter file written, upload against the mock."""
from __future__ import annotations

import pytest
from PySide6 import QtCore

from cfindi.ident.paramfile import read_params
from cfindi.logs import write_log
from tests.ident.synth import linear_log
from tests.ui.conftest import connect
from tests.ui.pixels import color_mask, grab, widget_rect_in
from cfindi.ui.viewmodels.ident_figures import effectiveness_figures

LEFT = QtCore.Qt.MouseButton.LeftButton
TRUTH_G1 = (0.0072, 0.0070, 0.00175)


@pytest.fixture(scope="module")
def logfile(tmp_path_factory):
    # g2 = 8.7e-8 rad/s^2 per (unit/s) = the firmware default ctrlINDI.g2 (4.3475e-5 per unit per 2 ms step)
    log = linear_log(g1=TRUTH_G1, g2=8.7e-8, tau=0.045, duration=10.0, seed=3)
    return write_log(tmp_path_factory.mktemp("ident") / "gen.csv", log.time, log.columns, log.meta)


def _run(qtbot, win, path):
    ip = win.panels["IdentPanel"]
    win.show_dock("Identification")
    ip.path.setText(str(path))
    with qtbot.waitSignal(ip.estimated, timeout=30000) as blocker:
        qtbot.mouseClick(ip.run_btn, LEFT)
    return ip, blocker.args[0]


def test_estimate_view_fits_accept_save_upload(qtbot, window, mock_cf, logfile, tmp_path):
    win = window
    connect(qtbot, win, mock_cf.uri)
    ip, outcome = _run(qtbot, win, logfile)
    assert not outcome["errors"], outcome["errors"]
    assert ip.progress.value() == 100
    eff = outcome["results"]["effectiveness"]
    for a, g in zip(eff.axes, TRUTH_G1):
        assert a.g1 == pytest.approx(g, rel=0.05)  # what the estimator gives; the GUI shows it
    assert "ctrlINDI.g1_p" in ip.summary.toPlainText()
    titles = [ip.figure_box.itemText(i) for i in range(ip.figure_box.count())]
    assert any(t.startswith("Fig 3-5") for t in titles)
    assert any(t.startswith("Fig 3-7") for t in titles) and any(t.startswith("Fig 3-8") for t in titles)
    # the roll fit figure is drawn: measured (blue) and fit (orange) curves have pixels
    ip.figure_box.setCurrentIndex(0)
    qtbot.wait(50)
    x0, y0, x1, y1 = widget_rect_in(win, ip.figure.canvas)
    img = grab(win, "ident_panel_fit")[y0:y1, x0:x1].copy()
    img[:60, -260:] = 255  # legend corner
    assert color_mask(img, "#0072B2").sum() > 200 and color_mask(img, "#D55E00").sum() > 100
    fig7 = next(i for i, t in enumerate(titles) if t.startswith("Fig 3-7"))
    ip.figure_box.setCurrentIndex(fig7)
    grab(ip.figure, "ident_fig_3_7")
    # accept into the INDI panel, save a file, upload with read-back
    qtbot.mouseClick(ip.accept_btn, LEFT)
    indi = win.panels["IndiPanel"]
    assert float(indi.edited_values()["ctrlINDI.g1_p"]) == pytest.approx(eff.axis("p").g1, rel=1e-6)
    out = tmp_path / "ident.toml"
    ip.save_file(str(out))
    assert read_params(out)["ctrlINDI.g1_q"] == pytest.approx(eff.axis("q").g1, rel=1e-6)
    qtbot.mouseClick(indi.upload_btn, LEFT)
    qtbot.waitUntil(lambda: indi.status_of("ctrlINDI.g1_p").startswith("read back")
                    or bool(win.test_errors), timeout=30000)
    assert not win.test_errors, (win.test_errors, indi.message.toPlainText())
    onboard = mock_cf.server.call(lambda: mock_cf.core.params.get("ctrlINDI.g1_p"))
    assert onboard == pytest.approx(eff.axis("p").g1, rel=1e-5)
    assert not win.test_errors, win.test_errors


def test_bad_log_error_shown(qtbot, window, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,foo\n0,1\n0.01,2\n")
    ip = window.panels["IdentPanel"]
    ip.path.setText(str(bad))
    qtbot.mouseClick(ip.run_btn, LEFT)
    qtbot.waitUntil(lambda: bool(window.test_errors), timeout=30000)
    assert any("identification" in e for e in window.test_errors)
    assert ip.run_btn.isEnabled()


def test_figures_viewmodel_is_pure(logfile):
    from cfindi.ident.effectiveness import estimate_effectiveness
    from cfindi.logs import read_log

    figs = effectiveness_figures(estimate_effectiveness(read_log(logfile)))
    assert len(figs) == 4 and all(len(p[0].curves) >= 1 for _, p in figs)
