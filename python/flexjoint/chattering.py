"""Chattering of the switching input: how sign, boundary-layer sat and super-twisting trade
torque smoothness against tracking (T-eqs. 45-46).

Three numbers per run, over the metrics window: the total variation of tau_m per second (the
core's ``tv_tau_m``), the RMS of the part of tau_m above a cut-off frequency (T-eq. 46, by
Parseval on its spectrum), and the RMS link error.
"""

from __future__ import annotations


import numpy as np

from .api import simulate
from .claims import chattering_band, window
from .scenario import Scenario, load_scenario
from .shipped import shipped_scenarios

#: Cut-off of the high-frequency torque energy [Hz]: far above the 0.8 Hz disturbances and the
#: closed loop's bandwidth, far below the switching at 1/(2 Ts).
CUTOFF_HZ = 50.0


def high_frequency_rms(x: np.ndarray, ts: float, cutoff_hz: float = CUTOFF_HZ) -> float:
    """RMS of the content of ``x`` above ``cutoff_hz`` (T-eq. 46).

    By Parseval, mean(x^2) = sum_k |X_k|^2 / N^2 over the full spectrum; the one-sided sum over
    the bins above the cut-off (doubled, except the Nyquist bin) is the mean power there. A Hann
    window, with its power normalised out, keeps the large low-frequency torque of a window that
    holds no whole number of its periods from leaking into the high bins.
    """
    x = np.asarray(x, dtype=float)
    n = len(x)
    if n < 2:
        return 0.0
    taper = np.hanning(n)
    spectrum = np.abs(np.fft.rfft((x - x.mean()) * taper)) ** 2 / np.mean(taper**2)
    freqs = np.fft.rfftfreq(n, ts)
    weight = np.full(len(freqs), 2.0)
    weight[0] = 1.0
    if n % 2 == 0:
        weight[-1] = 1.0
    above = freqs > cutoff_hz
    return float(np.sqrt(np.sum(weight[above] * spectrum[above]) / n**2))


def variants(band: float) -> dict[str, dict]:
    """The switching laws compared: sign, sat at 1, 5 and 20 chattering bands, super-twisting."""
    out = {"sign": {"controller.ismc.switching": "sign"}}
    for factor in (1, 5, 20):
        out[f"sat, phi = {factor} band"] = {"controller.ismc.switching": "sat", "controller.ismc.phi": factor * band}
    out["super-twisting"] = {"controller.ismc.switching": "super_twisting"}
    return out


def tradeoff(base: Scenario, ts_values=(1e-3, 1e-4)) -> list[dict]:
    """One row per (Ts, switching law) on ``base``; see the module doc for the columns."""
    rows = []
    name_of_base = base.name
    for ts in ts_values:
        at_ts = base.with_values({"sim.Ts": ts})
        band = chattering_band(at_ts)
        for name, values in variants(band).items():
            result = simulate(at_ts.with_values(values))
            mask = window(result)
            m = result.metrics()
            rows.append({
                "scenario": name_of_base, "Ts": ts, "switching": name, "diverged": result.diverged,
                "tv_tau_m": m["tv_tau_m"], "hf_rms_tau_m": high_frequency_rms(result["tau_m"][mask], ts),
                "rms_e": m["rms_e"], "max_sigma": m["max_sigma"], "band": band,
            })
    return rows


def markdown(rows: list[dict]) -> str:
    lines = [f"| scenario | Ts [s] | switching | TV(tau_m) [N m/s] | RMS tau_m above {CUTOFF_HZ:g} Hz [N m] | RMS e [rad] | max abs sigma |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["diverged"]:
            lines.append(f"| {r['scenario']} | {r['Ts']:g} | {r['switching']} | diverged | | | |")
            continue
        lines.append(f"| {r['scenario']} | {r['Ts']:g} | {r['switching']} | {r['tv_tau_m']:.4g} | {r['hf_rms_tau_m']:.4g} | "
                     f"{r['rms_e']:.4g} | {r['max_sigma']:.3g} |")
    return "\n".join(lines)


def paper_bases() -> list[Scenario]:
    """The proposed controller with the matched disturbance alone, and with both."""
    paper = shipped_scenarios("paper")
    return [load_scenario(paper / f"{name}.toml") for name in ("proposed_matched", "proposed_both")]
