"""`roller-twin paper --out DIR`: regenerate the paper's Figs. 3, 4, 5, 7, 9 and 12.

van Susante & Mooney (2008), J. Eng. Mech. 134(8). Each figure is written as ``figN.png`` and
CSV data (``figN*.csv``); ``summary.md`` sets what the model gives next to what the paper reports.
Steady states come from the shooting solver (:mod:`roller_twin.model.steady_state`, 3DOF with
loss of contact), rocking from :mod:`roller_twin.model.rocking` (4DOF, contact), transients
from :mod:`roller_twin.model.transient` (2DOF). Progress goes to stderr. ``--quick`` uses coarse
grids (for smoke tests); the full run takes well under a minute.

Amplitudes are drum acceleration peaks divided by Omega^2 (mm), as in the paper; phase lag
phi_bot is the lag of the drum's lowest point behind the eccentric's lowest point.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from ..model.machine import ECCENTRIC_MOMENT_HIGH, ECCENTRIC_MOMENT_LOW

NAME = "paper"
HELP = "regenerate the paper's Figs. 3, 4, 5, 7, 9 and 12 (PNG + CSV + summary.md)"
FIGURES = ("3", "4", "5", "7", "9", "12")

LOW, HIGH = ECCENTRIC_MOMENT_LOW, ECCENTRIC_MOMENT_HIGH  # DD138 eccentric moments, kg*m


def add_arguments(parser) -> None:
    parser.add_argument("--out", type=Path, required=True, help="output directory (created; written whole or "
                        "not at all)")
    parser.add_argument("--overwrite", action="store_true", help="replace --out if it holds an earlier run")
    parser.add_argument("--figures", default=",".join(FIGURES),
                        help=f"comma-separated subset of {','.join(FIGURES)} (default: all)")
    parser.add_argument("--quick", action="store_true", help="coarse grids (smoke test)")


class _Progress:
    def __init__(self):
        self.t0 = time.monotonic()

    def __call__(self, text: str) -> None:
        print(f"paper [{time.monotonic() - self.t0:6.1f} s] {text}", file=sys.stderr, flush=True)


def _write_csv(path: Path, header: list[str], columns: list, fmt: str = "%.6g") -> None:
    data = np.column_stack([np.asarray(c, dtype=float) for c in columns])
    np.savetxt(path, data, delimiter=",", header=",".join(header), comments="", fmt=fmt)


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _peak_freq(f: np.ndarray, a: np.ndarray) -> tuple[float, float]:
    """Grid maximum refined by a parabola through its neighbours: (frequency, value)."""
    j = int(np.argmax(a))
    if 0 < j < len(a) - 1:
        y0, y1, y2 = a[j - 1], a[j], a[j + 1]
        den = y0 - 2 * y1 + y2
        if den < 0:
            off = 0.5 * (y0 - y2) / den
            return float(f[j] + off * (f[j + 1] - f[j])), float(y1 - 0.25 * (y0 - y2) * off)
    return float(f[j]), float(a[j])


def _sweep(freqs, m0e0, soil, progress=None, label=""):
    """3DOF steady-state sweep: arrays top_mm, bottom_mm, phase_deg, separated, steady."""
    from ..model.steady_state import steady_response

    rows = []
    for i, f in enumerate(freqs):
        r = steady_response(soil=soil, frequency=float(f), eccentric_moment=m0e0)
        rows.append((r.top_mm, r.bottom_mm, r.phase_bot_deg, r.separated_fraction,
                     float(r.steady)))
        if progress and (i + 1) % 20 == 0:
            progress(f"{label} {i + 1}/{len(freqs)} frequencies")
    return [np.array(c) for c in zip(*rows)]


# ---------------------------------------------------------------------------------------------
def fig3(out: Path, quick: bool, progress) -> str:
    from ..model.soil import SoilParams

    ratios = (0.0, 0.1, 0.2, 0.36, 0.62)  # none; Kroeber; this paper; Pietzsch & Poppy; Quibel
    freqs = np.arange(10.0, 45.01, 2.5 if quick else 0.5)
    cols, header, rows = [freqs], ["frequency_hz"], []
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for r in ratios:
        top, bot, ph, sep, _ = _sweep(freqs, LOW, SoilParams(ks=58e6, cs=210e3, ms_ratio=r))
        cols += [bot, sep]
        header += [f"amplitude_mm_ms{r:g}", f"separated_fraction_ms{r:g}"]
        fr, pk = _peak_freq(freqs, bot)
        rows.append((r, fr, pk, float(np.max(sep))))
        ax.plot(freqs, bot, label=f"ms = {r:g} md")
        progress(f"fig 3: ms = {r:g} md done")
    _write_csv(out / "fig3.csv", header, cols)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|drum acc| / Omega^2 (mm)")
    ax.set_title("Fig. 3: apparent soil mass, contact (m0e0 0.98, ks 58 MN/m, cs 210 kN*s/m)",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "fig3.png", dpi=110)
    plt.close(fig)
    lower_f = all(b[1] < a[1] for a, b in zip(rows, rows[1:]))
    lower_a = all(b[2] < a[2] for a, b in zip(rows, rows[1:]))
    lines = ["## Fig. 3 — apparent soil mass (3DOF steady state, contact)",
             "", "Paper: more apparent soil mass lowers the resonance frequency and its peak; "
             "ms = 0.2 md matched the measured amplitudes.", "",
             "| ms / md | resonance (Hz) | peak amplitude (mm) | max separated fraction |",
             "|---|---|---|---|"]
    lines += [f"| {r:g} | {fr:.2f} | {pk:.3f} | {sp:.2f} |" for r, fr, pk, sp in rows]
    lines += ["", f"Model: resonance falls with ms: **{'yes' if lower_f else 'NO'}**; peak falls "
              f"with ms: **{'yes' if lower_a else 'NO'}**."]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
def _orbit_history(soil, frequency, m0e0, cycles=2, n=400):
    from ..model.integrate import ModelSetup, run_segments
    from ..model.steady_state import steady_response

    r = steady_response(soil=soil, frequency=frequency, eccentric_moment=m0e0)
    orb = r.orbit
    setup = ModelSetup(soil=soil, model="3dof")
    om = orb.omega
    T = cycles * 2 * math.pi / om
    t = np.arange(cycles * n) * (T / (cycles * n))
    res = run_segments(setup, orb.y_start, orb.mode_start, np.array([0.0, T]), om, orb.theta_start, m0e0,
                       orb.ks, orb.cs, t)
    m = setup.machine
    theta = orb.theta_start + om * t
    fe = m0e0 * om * om * np.sin(theta)
    drum_inertia = -m.drum_mass * res.acc[:, 0]
    frame_inertia = -m.frame_mass * res.acc[:, 1]
    static = np.full_like(t, (m.drum_mass + m.frame_mass) * m.gravity)
    fc_eq3 = fe + static + drum_inertia + frame_inertia
    # start the plot where the eccentric is at theta = 0 for readability
    return r, t, theta, fe, drum_inertia, frame_inertia, static, res.fc, fc_eq3


def fig4(out: Path, quick: bool, progress) -> str:
    from ..model.soil import SoilParams

    soil = SoilParams(ks=72e6, cs=230e3, ms_ratio=0.2)
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    lines = ["## Fig. 4 — contact force and its components (3DOF, ks 72 MN/m, cs 230 kN*s/m, "
             "ms 0.2 md)", "",
             "Fc = Fe + (md + mf) g − md z̈d − mf z̈f (Eq. 3); z down, compression positive.", "",
             "| case | Fe amplitude (kN), paper | static weight (kN), paper | separated fraction "
             "| Fc min/max (kN) | max abs(Fc − Eq. 3) (N) |", "|---|---|---|---|---|---|"]
    for ax, (name, f, me, paper_fe) in zip(axes, (("contact", 21.0, LOW, 17.0),
                                                  ("loss", 27.0, HIGH, 65.0))):
        r, t, th, fe, di, fi, st, fc, fc3 = _orbit_history(soil, f, me, n=200 if quick else 400)
        _write_csv(out / f"fig4_{name}.csv",
                   ["time_s", "eccentric_angle_rad", "eccentric_force_kN", "drum_inertia_kN",
                    "frame_inertia_kN", "static_weight_kN", "contact_force_kN", "contact_force_eq3_kN"],
                   [t, np.mod(th, 2 * math.pi), fe / 1e3, di / 1e3, fi / 1e3, st / 1e3, fc / 1e3,
                    fc3 / 1e3])
        ax.plot(t * 1e3, fe / 1e3, label="eccentric force")
        ax.plot(t * 1e3, di / 1e3, label="drum inertia −md z̈d")
        ax.plot(t * 1e3, fi / 1e3, label="frame inertia −mf z̈f")
        ax.plot(t * 1e3, fc / 1e3, "k", lw=2, label="contact force Fc")
        ax.axhline(st[0] / 1e3, color="0.5", ls="--", label="static weight")
        ax.set_title(f"{f:g} Hz, m0e0 {me:g} kg*m ({'contact' if name == 'contact' else 'loss of contact'})",
                     fontsize=9)
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("force (kN)")
        ax.grid(alpha=0.3)
        lines.append(f"| {f:g} Hz, m0e0 {me:g} | {np.max(fe) / 1e3:.1f} (±{paper_fe:g}) | "
                     f"{st[0] / 1e3:.1f} (70) | {r.separated_fraction:.2f} "
                     f"({'0: contact kept' if name == 'contact' else '> 0 every cycle'}) | "
                     f"{r.fc_min_kn:.1f} / {r.fc_max_kn:.1f} | {np.max(np.abs(fc - fc3)):.2g} |")
        progress(f"fig 4: {name} case done")
    axes[0].legend(fontsize=7)
    fig.suptitle("Fig. 4: contact force components over two cycles", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "fig4.png", dpi=110)
    plt.close(fig)
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
def fig5(out: Path, quick: bool, progress) -> str:
    from ..model.soil import SoilParams

    soil = SoilParams(ks=58e6, cs=210e3, ms_ratio=0.2)
    freqs = np.arange(10.0, 45.01, 2.5 if quick else 0.25)
    res = {}
    for me in (LOW, HIGH):
        res[me] = _sweep(freqs, me, soil, progress, f"fig 5: m0e0 {me:g}")
        progress(f"fig 5: m0e0 {me:g} done")
    cols, header = [freqs], ["frequency_hz"]
    for me, tag in ((LOW, "low"), (HIGH, "high")):
        top, bot, ph, sep, ok = res[me]
        cols += [top, bot, ph, sep, ok]
        header += [f"top_mm_{tag}", f"bottom_mm_{tag}", f"phase_bot_deg_{tag}",
                   f"separated_fraction_{tag}", f"steady_{tag}"]
    _write_csv(out / "fig5.csv", header, cols)
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    lines = ["## Fig. 5 — frequency response, 3DOF (ks 58 MN/m, cs 210 kN*s/m, ms 0.2 md)", "",
             "Paper: low m0e0 (0.98) stays in contact; high m0e0 (2.32) loses contact near and "
             "above resonance; φ_bot rises from ~30° to ~180° across 10–45 Hz, ≈100° (low) / "
             "≈115° (high) at resonance.", "",
             "| m0e0 | resonance (Hz) | peak bottom (mm) | φ_bot at 10 Hz / resonance / 45 Hz (°) "
             "| loss of contact band (Hz) |", "|---|---|---|---|---|"]
    for col, (me, tag) in enumerate(((LOW, "low"), (HIGH, "high"))):
        top, bot, ph, sep, ok = res[me]
        axes[0, col].plot(freqs, top, label="top (max downward acc / Ω²)")
        axes[0, col].plot(freqs, bot, label="bottom (max upward acc / Ω²)")
        lost = sep > 0
        if np.any(lost):
            axes[0, col].plot(freqs[lost], bot[lost], "r.", ms=4, label="loss of contact")
        axes[1, col].plot(freqs, ph, "k")
        axes[0, col].set_title(f"m0e0 {me:g} kg*m", fontsize=9)
        axes[0, col].set_ylabel("amplitude (mm)")
        axes[1, col].set_ylabel("φ_bot (deg)")
        axes[1, col].set_xlabel("frequency (Hz)")
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
        fr, pk = _peak_freq(freqs, bot)
        ph_res = float(np.interp(fr, freqs, ph))
        band = f"{freqs[lost].min():g}–{freqs[lost].max():g}" if np.any(lost) else "none"
        lines.append(f"| {me:g} | {fr:.1f} | {pk:.2f} | {ph[0]:.0f} / {ph_res:.0f} / {ph[-1]:.0f} "
                     f"| {band} |")
    for ax in axes[0]:   # each top panel its own legend: only the high m0e0 loses contact
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 5: drum response vs frequency", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "fig5.png", dpi=110)
    plt.close(fig)
    n_bad = int(sum(np.sum(res[me][4] == 0) for me in (LOW, HIGH)))
    if n_bad:
        lines += ["", f"Note: {n_bad} points did not verify as steady (period map residual)."]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
def fig7(out: Path, quick: bool, progress) -> str:
    from ..model.rocking import RockingModel, frequency_response, natural_frequencies, rocking_resonance

    model = RockingModel(ks=58e6, cs=180e3)
    freqs = np.arange(10.0, 45.01, 0.5 if quick else 0.1)
    r = frequency_response(model, freqs, LOW)
    a = model.a
    cols = [freqs, 1e3 * np.abs(r.drum_right), 1e3 * np.abs(r.drum_left), 1e3 * np.abs(r.q[:, 0]),
            1e3 * np.abs(r.point(a, "frame")), 1e3 * np.abs(r.point(-a, "frame")),
            np.degrees(r.phase_lag(model.arm)), np.degrees(r.phase_lag(-model.arm))]
    _write_csv(out / "fig7.csv", ["frequency_hz", "drum_right_mm", "drum_left_mm", "drum_centre_mm",
                                  "frame_right_mm", "frame_left_mm", "phase_right_deg",
                                  "phase_left_deg"], cols)
    res = rocking_resonance(model)
    fn, _ = natural_frequencies(model)
    plt = _plt()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    ax.plot(freqs, cols[1], label=f"drum end y = +{model.arm:.2f} m")
    ax.plot(freqs, cols[2], label=f"drum end y = −{model.arm:.2f} m")
    ax.plot(freqs, cols[3], "k--", label="drum centre (vertical only)")
    ax.axvline(res["natural"], color="0.6", ls=":", label=f"rocking mode {res['natural']:.1f} Hz")
    ax.axvline(29.0, color="r", ls=":", label="paper: 29 Hz")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|drum acc| / Omega^2 (mm)")
    ax.set_title("drum ends (m0e0 0.98, ks 58 MN/m, cs 180 kN*s/m)", fontsize=9)
    bx.plot(freqs, cols[4], label="frame side +a")
    bx.plot(freqs, cols[5], label="frame side −a")
    bx.set_xlabel("frequency (Hz)")
    bx.set_ylabel("|frame acc| / Omega^2 (mm)")
    bx.set_title("frame sides", fontsize=9)
    for x in (ax, bx):
        x.grid(alpha=0.3)
        x.legend(fontsize=7)
    fig.suptitle("Fig. 7: 4DOF drum/frame rocking (contact)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "fig7.png", dpi=110)
    plt.close(fig)
    progress("fig 7: done")
    return "\n".join([
        "## Fig. 7 — 4DOF rocking (contact; ks 58 MN/m, cs 180 kN*s/m, Ixx_d 400, Ixx_f 600 kg·m²)",
        "", "Paper: the right and left end peak amplitudes indicate a rocking resonance around "
        "29 Hz, raising one end and lowering the other.", "",
        f"Choices (documented in roller_twin/model/rocking.py): soil pressure parabolic along the "
        f"drum length {model.lc:.2f} m, as under a rigid footing on sand (roll stiffness "
        f"ks·L²/20), apparent soil mass spread likewise (adds "
        f"{model.soil_mass * model._mass_spread():.0f} kg·m² of roll inertia), roll dashpot "
        f"{model.roll_damping_factor:g} × the spread cs (rocking radiates far less than vertical "
        f"motion), mounts at ±{model.a:.3f} m, eccentric force {model.eccentric_offset:g} m off "
        f"centre along the axle, end sensors at ±{model.arm:.3f} m.", "",
        "| quantity | model (Hz) |", "|---|---|",
        f"| undamped natural frequencies | {', '.join(f'{x:.1f}' for x in fn)} |",
        f"| rocking mode (drum roll) | {res['natural']:.1f} |",
        f"| phase resonance of the drum roll | {res['phase']:.1f} |",
        f"| peak of the drum roll amplitude | {res['roll_peak']:.1f} |",
        f"| rocking peak, drum end +{model.arm:.2f} m | {res['right_end_peak']:.1f} |",
        f"| rocking peak, drum end −{model.arm:.2f} m | {res['left_end_peak']:.1f} |", "",
        f"End peak amplitudes at {res['right_end_peak']:.1f} / {res['left_end_peak']:.1f} Hz "
        f"(mean {res['end_peaks_mean']:.1f} Hz) vs paper ~29 Hz; rocking resonance "
        f"{res['natural']:.1f} Hz ({100 * (res['natural'] / 29.0 - 1):+.0f} %). The end amplitudes "
        "split around the rocking resonance (one end up, the other down), as in the paper."])


# ---------------------------------------------------------------------------------------------
def _fig9_laws() -> dict:
    """The four soil laws of Fig. 9, each as a function of m0e0 (k2 depends on the regime)."""
    from ..model.soil import SoilParams

    def k2(me):
        return 1.03 if me == LOW else 1.06   # the paper: 1.03 for contact, 1.06 loss of contact

    return {
        "constant": lambda me: SoilParams(ks=62e6, cs=180e3, law="linear"),
        "hardening": lambda me: SoilParams(ks=62e6, cs=180e3, law="power", k2=k2(me)),
        "curved_drum": lambda me: SoilParams(ks=62e6, cs=180e3, law="lundberg", E=100e6, nu=0.25),
        "curved_drum_hardening": lambda me: SoilParams(ks=62e6, cs=180e3, law="lundberg+power",
                                                       E=100e6, nu=0.25, k2=k2(me)),
    }


_FIG9_INTRO = [
    "## Fig. 9 — nonlinear soil (3DOF steady state, cs 180 kN*s/m, ms 0.2 md)", "",
    "Paper: measured bottom amplitudes exceed the top by 15–25 %; constant ks = 62 MN/m "
    "underestimates the bottom by 10–20 % and overestimates the top in loss of contact by "
    "~25 %; the curved drum (Lundberg, E 100 MN/m², ν 0.25) helps slightly; curved drum + "
    "mild hardening (k2 1.03 contact / 1.06 loss of contact) matches the bottom.", "",
    "Soil laws: constant ks 62 MN/m; power-law hardening about the static point "
    "(k2 as in the paper); Lundberg curved drum (E 100 MN/m², ν 0.25, L 2.13 m, "
    "R 0.76 m: secant ks at the static load ≈ 60 MN/m); curved drum + hardening (law "
    "`lundberg+power`: Eq. 10 with E(z) = E (z/z0)^(k2−1)). \"in contact\" = the "
    "frequencies ≥ 15 Hz where Fc stays > 0 (far below resonance the response is "
    "quasi-static and a stiffening soil makes the top the larger peak).", "",
    "| m0e0 | soil | resonance (Hz) | peak bottom (mm) | peak top (mm) | bottom/top at "
    "resonance | bottom/top in contact (min–max) | bottom vs constant at its resonance |",
    "|---|---|---|---|---|---|---|---|"]


def _fig9_panel(ax, freqs: np.ndarray, me: float, out: Path, progress, lines: list[str],
                summary: dict) -> None:
    """One m0e0: sweep every soil law, add its table rows to ``lines`` and its
    (bottom/top in contact min, max, frequency of max, bottom vs constant %) to ``summary``,
    plot bottom and top, write fig9_<low|high>.csv."""
    tag = "low" if me == LOW else "high"
    cols, header, base = [freqs], ["frequency_hz"], None
    for name, make in _fig9_laws().items():
        top, bot, ph, sep, ok = _sweep(freqs, me, make(me))
        cols += [top, bot, sep]
        header += [f"top_mm_{name}", f"bottom_mm_{name}", f"separated_fraction_{name}"]
        fr, pk = _peak_freq(freqs, bot)
        at = float(np.interp(fr if base is None else base, freqs, bot))
        if base is None:
            base, base_at = fr, at
        vs_const = 100 * (at / base_at - 1)
        change = "(reference)" if name == "constant" else f"{vs_const:+.1f} %"
        ratio = bot / top
        contact = (sep == 0) & (freqs >= 15.0)
        r_lo, r_hi, f_hi = (float(np.min(ratio[contact])), float(np.max(ratio[contact])),
                            float(freqs[contact][np.argmax(ratio[contact])])) \
            if np.any(contact) else (math.nan, math.nan, math.nan)
        summary[(tag, name)] = (r_lo, r_hi, f_hi, vs_const)
        lines.append(f"| {me:g} | {name} | {fr:.1f} | {pk:.3f} | {np.max(top):.3f} | "
                     f"{float(np.interp(fr, freqs, ratio)):.3f} | {r_lo:.3f}–{r_hi:.3f} | "
                     f"{change} |")
        line, = ax.plot(freqs, bot, label=f"{name} bottom")
        ax.plot(freqs, top, "--", color=line.get_color(), label=f"{name} top")
        progress(f"fig 9: m0e0 {me:g} {name} done")
    _write_csv(out / f"fig9_{tag}.csv", header, cols)
    ax.set_title(f"m0e0 {me:g} kg*m ({'contact' if me == LOW else 'loss of contact'})",
                 fontsize=9)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|drum acc| / Omega^2 (mm)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)


def _fig9_conclusion(summary: dict) -> list[str]:
    """The closing paragraph: curved drum + hardening against the paper's measurements."""
    lo_l, hi_l, f_l, vs_l = summary[("low", "curved_drum_hardening")]
    lo_h, hi_h, f_h, vs_h = summary[("high", "curved_drum_hardening")]
    return ["", f"Model, curved drum + hardening: in contact the bottom peak exceeds the top by "
            f"{100 * (lo_l - 1):.0f}–{100 * (hi_l - 1):.0f} % (m0e0 {LOW:g}, k2 1.03; largest at "
            f"{f_l:g} Hz) and {100 * (lo_h - 1):.0f}–{100 * (hi_h - 1):.0f} % (m0e0 {HIGH:g}, "
            f"k2 1.06, outside the loss-of-contact band; largest at {f_h:g} Hz) — paper, "
            f"measured: 15–25 %. At the resonance it "
            f"raises the bottom peak over constant ks by {vs_l:+.1f} % (low) / {vs_h:+.1f} % "
            f"(high) — paper: constant ks underestimates the bottom by 10–20 %. The "
            f"asymmetry grows with the amplitude relative to the static deflection (≈1.3 mm): "
            f"with the paper's mild k2 the small-amplitude contact case stays well below the "
            f"measured 15–25 %, the large-amplitude contact response (high m0e0 below "
            f"resonance) reaches it."]


def fig9(out: Path, quick: bool, progress) -> str:
    """Fig. 9: steady-state sweeps of four soil laws at a low and a high m0e0."""
    freqs = np.arange(10.0, 45.01, 2.5 if quick else 0.5)
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    lines = list(_FIG9_INTRO)
    summary: dict = {}
    for ax, me in zip(axes, (LOW, HIGH)):
        _fig9_panel(ax, freqs, me, out, progress, lines, summary)
    fig.suptitle("Fig. 9: constant vs hardening vs curved drum vs curved drum + hardening "
                 "(solid bottom, dashed top)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "fig9.png", dpi=110)
    plt.close(fig)
    return "\n".join(lines + _fig9_conclusion(summary))


# ---------------------------------------------------------------------------------------------
def fig12(out: Path, quick: bool, progress) -> str:
    from ..model.transient import PAPER_FIG12, step_response, transient_study

    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(14, 7.5))
    lines = ["## Fig. 12 — transient after a step in ks (2DOF, ks 30 MN/m, cs 210 kN*s/m)", "",
             "Paper: steps of up to ±50 % at 8 phases of a cycle give transient amplitudes of "
             "20–150 % of the steady-state amplitude and settle (2 %) in 1–7 cycles. The paper "
             "does not state frequency or eccentric moment: 30 Hz (its travel example), both "
             "settings.", "",
             "Transient amplitude = max |z̈d − z̈d,ss,new| after the step / new steady-state "
             "amplitude; settling = cycles until that stays within 2 %. Gravity is in the "
             "equations, so the step also moves the static point (W/ks).", "",
             "| m0e0 | step | transient (%) | settling (cycles) | peak total (%) |",
             "|---|---|---|---|---|"]
    overall = []
    for row, me in enumerate((LOW, HIGH)):
        study = transient_study(frequency=30.0, eccentric_moment=me, ks=PAPER_FIG12["ks"],
                                cs=PAPER_FIG12["cs"], cycles_after=20 if quick else 30,
                                samples_per_cycle=100 if quick else 200)
        tag = "low" if me == LOW else "high"
        (out / f"fig12_{tag}.csv").write_text("\n".join([study.CSV_HEADER] + study.csv_rows()) + "\n")
        ex = step_response(frequency=30.0, eccentric_moment=me, ks=PAPER_FIG12["ks"],
                           cs=PAPER_FIG12["cs"], step=-0.5, theta_step=0.0, cycles_after=12)
        a = axes[row, 0]
        a.plot(ex.t * 30.0, ex.acc, lw=0.8, label="drum acceleration")
        a.plot(ex.t * 30.0, ex.acc_ss, lw=0.8, ls="--", label="new steady state")
        a.plot(ex.t * 30.0, np.where(ex.after, ex.deviation, np.nan), lw=1.2, label="transient part")
        a.set_xlabel("cycles after the step")
        a.set_ylabel("m/s² (down)")
        a.set_title(f"m0e0 {me:g}: step −50 % at θ = 0 (cf. Fig. 11)", fontsize=9)
        a.legend(fontsize=7)
        for step in study.steps:
            ph = [c.phase_deg for c in study.cases if c.step == step]
            axes[row, 1].plot(ph, study.column("transient_pct", step), "o-", label=f"{100 * step:+g} %")
            axes[row, 2].plot(ph, study.column("settling_cycles", step), "o-", label=f"{100 * step:+g} %")
            lo, hi = study.range("transient_pct", step)
            s_lo, s_hi = study.range("settling_cycles", step)
            p_lo, p_hi = study.range("peak_pct", step)
            lines.append(f"| {me:g} | {100 * step:+g} % | {lo:.0f}–{hi:.0f} | {s_lo:.1f}–{s_hi:.1f} "
                         f"| {p_lo:.0f}–{p_hi:.0f} |")
        axes[row, 1].axhspan(20, 150, color="0.9", zorder=0)
        axes[row, 2].axhspan(1, 7, color="0.9", zorder=0)
        axes[row, 1].set_ylabel("transient amplitude (%)")
        axes[row, 2].set_ylabel("settling time (cycles)")
        for ax in axes[row, 1:]:
            ax.set_xlabel("eccentric angle at the step (deg)")
            ax.set_xticks(range(0, 360, 45))
            ax.legend(fontsize=7)
        for ax in axes[row]:
            ax.grid(alpha=0.3)
        overall.append((study.range("transient_pct"), study.range("settling_cycles"),
                        study.contact_kept))
        progress(f"fig 12: m0e0 {me:g} done")
    fig.suptitle("Fig. 12: transient amplitude and settling time after a step in ks (grey: paper)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "fig12.png", dpi=110)
    plt.close(fig)
    lo = min(o[0][0] for o in overall)
    hi = max(o[0][1] for o in overall)
    s_lo = min(o[1][0] for o in overall)
    s_hi = max(o[1][1] for o in overall)
    lines += ["", f"Model over both settings: transient {lo:.0f}–{hi:.0f} % (paper 20–150 %), "
              f"settling {s_lo:.1f}–{s_hi:.1f} cycles (paper 1–7); contact kept in every run: "
              f"{'yes' if all(o[2] for o in overall) else 'no'}."]
    return "\n".join(lines)


BUILDERS = {"3": fig3, "4": fig4, "5": fig5, "7": fig7, "9": fig9, "12": fig12}


def parse_figures(text: str) -> list[str]:
    wanted = [p.strip().lower().removeprefix("fig") for p in text.split(",") if p.strip()]
    bad = [w for w in wanted if w not in BUILDERS]
    if bad or not wanted:
        raise ValueError(f"--figures: unknown {', '.join(bad) or '(none given)'}; choose from "
                         f"{', '.join(FIGURES)}")
    return [f for f in FIGURES if f in wanted]


def run(args) -> int:
    from ..output import atomic_output

    figures = parse_figures(args.figures)
    target: Path = args.out
    with atomic_output(target, kind="dir", overwrite=args.overwrite, label="--out",
                       replace_only=(".png", ".csv", ".md")) as out:
        out.mkdir()
        _build(out, figures, args)
    print(target / "summary.md")
    return 0


def _build(out: Path, figures, args) -> None:
    """Every figure's PNG + CSV and summary.md into ``out`` (the output's temporary)."""
    progress = _Progress()
    sections = ["# roller_twin vs van Susante & Mooney (2008)", "",
                "Generated by `roller-twin paper`" + (" --quick (coarse grids)" if args.quick else "")
                + ". Machine: Ingersoll Rand DD138 (md 2638 kg, mf 4565 kg, kdf 3.4 MN/m, η 0.16).",
                ""]
    for f in figures:
        progress(f"fig {f}: start")
        sections += [BUILDERS[f](out, args.quick, progress), ""]
    (out / "summary.md").write_text("\n".join(sections))
    progress(f"wrote {len(figures)} figures and summary.md to {args.out}")
