"""`roller-twin paper` and `roller-twin transient` end to end (quick grids), via the dispatcher."""
import csv
import re

import numpy as np
import pytest

from roller_twin.cli.main import main


@pytest.fixture(scope="module")
def paper_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert main(["paper", "--out", str(out), "--quick"]) == 0
    return out


def _read(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def test_every_figure_has_png_and_csv(paper_dir):
    for fig in ("3", "4", "5", "7", "9", "12"):
        png = paper_dir / f"fig{fig}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        csvs = list(paper_dir.glob(f"fig{fig}*.csv"))
        assert csvs
        for c in csvs:
            header, data = _read(c)
            assert data.shape[0] > 3 and data.shape[1] == len(header)
            assert np.all(np.isfinite(data))


def test_figure_data_follow_the_paper(paper_dir):
    # Fig. 3: more apparent soil mass -> lower resonance and lower peak
    header, d = _read(paper_dir / "fig3.csv")
    f = d[:, 0]
    peaks = [(f[np.argmax(d[:, header.index(f"amplitude_mm_ms{r}")])],
              np.max(d[:, header.index(f"amplitude_mm_ms{r}")])) for r in ("0", "0.2", "0.62")]
    assert peaks[0][0] > peaks[1][0] > peaks[2][0] and peaks[0][1] > peaks[1][1] > peaks[2][1]
    # Fig. 4: Fe = m0e0 Omega^2 (17 / 65 kN in the paper), contact kept / lost
    for name, amp, lost in (("contact", 17.06, False), ("loss", 66.77, True)):
        header, d = _read(paper_dir / f"fig4_{name}.csv")
        assert np.max(d[:, header.index("eccentric_force_kN")]) == pytest.approx(amp, rel=2e-3)
        fc = d[:, header.index("contact_force_kN")]
        assert (np.min(fc) <= 1e-9) == lost
        np.testing.assert_allclose(fc, d[:, header.index("contact_force_eq3_kN")], atol=1e-6)
    # Fig. 5: low m0e0 stays in contact, high m0e0 loses contact; phase rises 10 -> 45 Hz
    header, d = _read(paper_dir / "fig5.csv")
    assert np.all(d[:, header.index("separated_fraction_low")] == 0)
    assert np.any(d[:, header.index("separated_fraction_high")] > 0)
    ph = d[:, header.index("phase_bot_deg_low")]
    assert ph[0] < 40 and ph[-1] > 150 and np.all(np.diff(ph) > 0)


def test_summary_compares_with_the_paper(paper_dir):
    text = (paper_dir / "summary.md").read_text()
    for fig in ("Fig. 3", "Fig. 4", "Fig. 5", "Fig. 7", "Fig. 9", "Fig. 12"):
        assert f"## {fig}" in text
    assert "resonance falls with ms: **yes**" in text
    m = re.search(r"End peak amplitudes at ([\d.]+) / ([\d.]+) Hz \(mean ([\d.]+) Hz\) vs paper "
                  r"~29 Hz; rocking resonance ([\d.]+) Hz", text)
    assert m and 28.5 <= float(m.group(3)) <= 30.0 and 29.0 <= float(m.group(4)) <= 30.0
    m = re.search(r"transient (\d+)–(\d+) % \(paper 20–150 %\), settling ([\d.]+)–([\d.]+) cycles",
                  text)
    assert m and 10 <= float(m.group(1)) <= 30 and 90 <= float(m.group(2)) <= 160
    m = re.search(r"curved drum \+ hardening: in contact the bottom peak exceeds the top by "
                  r"(-?\d+)–(\d+) %", text)
    assert m and 0 <= int(m.group(1)) <= int(m.group(2)) <= 10


def test_paper_rejects_unknown_figure(tmp_path, capsys):
    assert main(["paper", "--out", str(tmp_path), "--figures", "3,8"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown 8" in err[0]


def test_transient_cli_table_csv_and_plot(tmp_path, capsys):
    csv_path, png = tmp_path / "t.csv", tmp_path / "t.png"
    rc = main(["transient", "--steps=-50,50", "--phases", "4", "--cycles", "15",
               "--csv", str(csv_path), "--plot", str(png)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "(paper 20-150 %)" in out
    header, d = _read(csv_path)
    assert d.shape == (8, len(header))
    assert sorted(set(d[:, 0])) == [-50.0, 50.0] and sorted(set(d[:, 1])) == [0, 90, 180, 270]
    assert png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("argv, words", [
    (["transient", "--steps", "abc"], "not a number"),
    (["transient", "--steps", "0"], "not 0"),
    (["transient", "--ks", "-1"], "ks"),
    (["transient", "--tolerance", "0"], "tolerance"),
])
def test_transient_cli_errors_are_clear(argv, words, capsys):
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err


def test_fig9_nonlinear_soil_makes_the_bottom_peak_larger(paper_dir):
    # a constant ks gives equal peaks in contact; a soil that stiffens with deflection (power law
    # k2 > 1, Lundberg curved drum) makes the upward (bottom) peak exceed the downward (top) one
    # near and above resonance (paper Fig. 9). Far below resonance the response is quasi-static,
    # z = P^-1(W + Fe): the acceleration at the bottom is -f'(1) Omega^2 with f' the compliance,
    # smaller where the soil is stiffer, so there the bottom peak is the smaller one.
    header, d = _read(paper_dir / "fig9_low.csv")
    col = lambda name: d[:, header.index(name)]
    f = col("frequency_hz")
    np.testing.assert_allclose(col("bottom_mm_constant"), col("top_mm_constant"), rtol=1e-6)
    ratios = {}
    for law in ("hardening", "curved_drum", "curved_drum_hardening"):
        assert np.all(col(f"separated_fraction_{law}") == 0)
        ratios[law] = col(f"bottom_mm_{law}") / col(f"top_mm_{law}")
        assert np.all(ratios[law][f >= 20.0] > 1.0) and np.all(ratios[law][f <= 10.0] < 1.0)
    # combining the two nonlinearities gives the largest asymmetry near resonance (20-30 Hz)
    near = (f >= 20.0) & (f <= 30.0)
    assert np.all(ratios["curved_drum_hardening"][near] > ratios["curved_drum"][near])
    assert np.all(ratios["curved_drum_hardening"][near] > ratios["hardening"][near])
    # loss of contact: the nonlinear laws raise the bottom peak over the constant-ks model; the
    # combined one by the 10-20 % the paper finds constant ks short of the measured bottom,
    # while every model keeps the (over-predicted) top peak
    header, d = _read(paper_dir / "fig9_high.csv")
    lost = col("separated_fraction_constant") > 0
    assert np.any(lost)
    for law in ("hardening", "curved_drum", "curved_drum_hardening"):
        assert np.max(col(f"bottom_mm_{law}")) > np.max(col("bottom_mm_constant"))
        assert np.max(col(f"top_mm_{law}")) == pytest.approx(np.max(col("top_mm_constant")), rel=0.01)
    gain = np.max(col("bottom_mm_curved_drum_hardening")) / np.max(col("bottom_mm_constant"))
    assert 1.10 < gain < 1.20


def test_fig5_loss_of_contact_dots_are_in_a_legend(tmp_path, monkeypatch):
    """Issue 22: the legend sat on the low-m0e0 panel, which has no loss of contact, so the red
    dots of the high-m0e0 panel were unexplained. Every labelled series is in its panel's legend."""
    from matplotlib.figure import Figure

    seen = []
    save = Figure.savefig

    def record(fig, *args, **kwargs):
        for ax in fig.axes:
            labels = [ln.get_label() for ln in ax.get_lines() if not ln.get_label().startswith("_")]
            legend = ax.get_legend()
            seen.append((labels, [t.get_text() for t in legend.get_texts()] if legend else []))
        return save(fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", record)
    assert main(["paper", "--out", str(tmp_path / "p"), "--quick", "--figures", "5"]) == 0
    assert any("loss of contact" in labels for labels, _ in seen)
    for labels, legend in seen:
        assert legend == labels, (labels, legend)
