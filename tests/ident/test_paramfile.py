"""ident.paramfile: written files are valid TOML for any source text, and merge."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.errors import ConfigError
from cfindi.ident.paramfile import load, read_params, write_params


def test_source_with_control_characters_round_trips(tmp_path) -> None:
    # a log path with a tab, a newline and a backslash-quote: the former writer escaped only
    # backslash and quote, and wrote a file tomllib could not read back
    src = 'flight\t1\nC:\\logs\\"a".csv'
    p = write_params(tmp_path / "p.toml", {"ctrlINDI.g1_p": 0.0071}, source=src,
                     estimator="effectiveness")
    d = load(p)
    assert d["meta"]["logs"] == [src]
    assert read_params(p) == {"ctrlINDI.g1_p": 0.0071}


def test_numpy_values_are_written_as_numbers_and_merge(tmp_path) -> None:
    p = tmp_path / "p.toml"
    write_params(p, {"ctrlINDI.g1_p": np.float64(0.0071)}, ci95={"ctrlINDI.g1_p": np.float32(1e-4)})
    write_params(p, {"ctrlINDI.act_dyn_p": np.float64(0.031)}, not_uploadable={"K_thr": np.int64(3)})
    d = load(p)
    assert d["params"] == {"ctrlINDI.act_dyn_p": 0.031, "ctrlINDI.g1_p": 0.0071}
    assert d["not_uploadable"]["K_thr"] == 3 and isinstance(d["not_uploadable"]["K_thr"], int)
    assert d["ci95"]["ctrlINDI.g1_p"] == pytest.approx(1e-4, rel=1e-6)


def test_non_finite_value_is_refused_and_nothing_written(tmp_path) -> None:
    p = tmp_path / "p.toml"
    with pytest.raises(ConfigError, match="non-finite"):
        write_params(p, {"ctrlINDI.g1_p": float("nan")})
    assert not p.exists()
