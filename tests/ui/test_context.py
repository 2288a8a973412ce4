"""Where the GUI writes its files: $CFINDI_OUT, and never over an earlier flight's file."""
from __future__ import annotations

from cfindi.ui.context import default_out_dir, fresh_path


def test_out_dir_and_fresh_paths(tmp_path, monkeypatch):
    monkeypatch.setenv("CFINDI_OUT", str(tmp_path / "o"))
    assert default_out_dir("flights") == tmp_path / "o" / "flights"
    monkeypatch.delenv("CFINDI_OUT")
    monkeypatch.chdir(tmp_path)
    assert default_out_dir("gui") == tmp_path / "out" / "gui"
    a = fresh_path(tmp_path, "flight-offboard", ".csv")
    assert a.parent == tmp_path and a.suffix == ".csv" and a.name.startswith("flight-offboard-")
    a.write_text("")
    b = fresh_path(tmp_path, "flight-offboard", ".csv")  # same second: a new name
    b.write_text("")
    c = fresh_path(tmp_path, "flight-offboard", ".csv")
    assert len({a, b, c}) == 3 and not c.exists()
