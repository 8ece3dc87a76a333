"""`roller-twin sweep` in-process: exact CSV columns, values, PNG, errors."""
import csv
import math

import numpy as np
import pytest

from roller_twin.cli.main import main
from roller_twin.model.sweep import SWEEP_COLUMNS, parse_frequencies

COLUMNS = ["frequency_hz", "top_mm", "bottom_mm", "phase_bot_deg", "separated_fraction",
           "fc_min_kn", "fc_max_kn"]


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def test_sweep_contract_columns_and_values(tmp_path, capsys):
    out = tmp_path / "sweep.csv"
    png = tmp_path / "sweep.png"
    rc = main(["sweep", "--model", "3dof", "--ks", "58e6", "--cs", "210e3", "--m0e0", "0.98",
               "--freq", "10:45:5", "--out", str(out), "--plot", str(png)])
    assert rc == 0
    header, data = _read(out)
    assert header == COLUMNS and list(SWEEP_COLUMNS) == COLUMNS
    np.testing.assert_allclose(data[:, 0], [10, 15, 20, 25, 30, 35, 40, 45])
    # low eccentric: linear contact response, top == bottom, no separation
    np.testing.assert_allclose(data[:, 1], data[:, 2], rtol=1e-6)
    assert np.all(data[:, 4] == 0) and np.all(data[:, 5] > 0)
    assert np.all(np.diff(data[:, 3]) > 0)
    # 10 Hz point against the analytic 2DOF amplitude
    md, mf, kdf = 2638.0, 4565.0, 3.4e6
    w = 2 * math.pi * 10
    cdf = kdf * 0.16 / w
    a11 = 58e6 + kdf - w * w * 1.2 * md + 1j * w * (210e3 + cdf)
    a12 = -(kdf + 1j * w * cdf)
    a22 = kdf - w * w * mf + 1j * w * cdf
    Zd = 0.98 * w * w * a22 / (a11 * a22 - a12 * a12)
    assert data[0, 1] == pytest.approx(1e3 * abs(Zd), rel=1e-6)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    err = capsys.readouterr().err
    assert "sweep:" in err and "8/8" in err       # progress on stderr


def test_sweep_high_eccentric_options(tmp_path):
    out = tmp_path / "high.csv"
    rc = main(["sweep", "--m0e0", "2.32", "--freq", "24,27", "--ms-ratio", "0.2", "--soil", "power",
               "--k2", "1.06", "--out", str(out), "--quiet"])
    assert rc == 0
    _, data = _read(out)
    assert np.all(data[:, 4] > 0.1)                 # loses contact near resonance
    assert np.all(data[:, 5] == 0)                  # Fc min is 0 during flight
    assert np.all(data[:, 1] > data[:, 2])          # free flight: top peak exceeds bottom
    rc = main(["sweep", "--m0e0", "2.32", "--freq", "25", "--soil", "lundberg", "--E", "80e6",
               "--nu", "0.3", "--drum-length", "2.0", "--out", str(out), "--quiet", "--overwrite"])
    assert rc == 0 and _read(out)[1].shape == (1, 7)
    # the combined law takes both --k2 and --E/--nu; hardening raises the bottom peak
    rows = {}
    for law, extra in (("lundberg", []), ("lundberg+power", ["--k2", "1.06"])):
        rc = main(["sweep", "--m0e0", "2.32", "--freq", "30", "--soil", law, "--E", "100e6",
                   "--nu", "0.25", "--out", str(out), "--quiet", "--overwrite"] + extra)
        assert rc == 0
        rows[law] = _read(out)[1][0]
    assert rows["lundberg+power"][2] > rows["lundberg"][2]


@pytest.mark.parametrize("argv, word", [
    (["--ks", "0"], "ks"),
    (["--freq", "0:10:1"], "frequenc"),
    (["--freq", "abc"], "frequencies"),
    (["--k2", "-1", "--soil", "power"], "k2"),
    (["--drum-length", "0", "--soil", "lundberg"], "drum_length"),
    (["--m0e0", "nan"], "eccentric_moment"),
    (["--k2", "1.06"], "--soil power or lundberg+power only"),
    (["--E", "50e6", "--soil", "power"], "--soil lundberg or lundberg+power only"),
])
def test_sweep_bad_input_is_one_clear_error(tmp_path, capsys, argv, word):
    rc = main(["sweep", "--out", str(tmp_path / "x.csv"), "--quiet"] + argv)
    assert rc == 1
    err = capsys.readouterr().err
    assert "error" in err and word in err and "Traceback" not in err


def test_parse_frequencies():
    np.testing.assert_allclose(parse_frequencies("10:12:0.5"), [10, 10.5, 11, 11.5, 12])
    np.testing.assert_allclose(parse_frequencies("20, 25,30"), [20, 25, 30])
    with pytest.raises(ValueError):
        parse_frequencies("10:5:1")
