"""Error of a probe history against a reference: raw and low-passed.

``errors(t, x, t_ref, x_ref, window, cutoff_hz)`` interpolates the
reference onto the run's output times and returns the max and RMS error,
absolute and relative to the reference's amplitude, raw and after the
zero-phase low-pass ``lowpass`` (which skips ``lowpass_edge`` at both ends).
The work-precision study, the slider-crank study and the benchmarks compare
runs with these.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ERROR_KEYS", "errors", "lowpass", "lowpass_edge"]

ERROR_KEYS = ("max_abs", "rms_abs", "max_rel", "rms_rel")


def lowpass(t, x, cutoff_hz: float) -> np.ndarray:
    """Zero-phase 4th-order Butterworth low-pass of ``x(t)`` (scipy.signal.filtfilt).

    The filter of the slider-crank study (``cases/slider_crank_study.py``). Non-uniform
    samples are resampled onto a uniform grid of the same size and back.

    Parameters
    ----------
    t : ndarray, shape (T,) [s]
    x : ndarray, shape (T,)
    cutoff_hz : float [Hz]; capped at 0.99 x the Nyquist frequency.

    Returns
    -------
    ndarray, shape (T,), or all NaN when T is too short for filtfilt (T <= 15).
    """
    from scipy.signal import butter, filtfilt

    t = np.asarray(t, float)
    x = np.asarray(x, float)
    if t.size <= 15:
        return np.full_like(x, np.nan)
    dt = np.diff(t)
    uniform = np.ptp(dt) <= 1e-6 * dt.mean()
    tu = t if uniform else np.linspace(t[0], t[-1], t.size)
    xu = x if uniform else np.interp(tu, t, x)
    fs = 1.0 / (tu[1] - tu[0])
    b, a = butter(4, min(cutoff_hz / (fs / 2), 0.99))
    y = filtfilt(b, a, xu)
    return y if uniform else np.interp(t, tu, y)


def lowpass_edge(cutoff_hz: float) -> float:
    """Width [s] skipped at both ends of a record for the low-passed errors.

    ``filtfilt`` pads the record by odd reflection, so the filtered signal
    keeps its end values: a large error at the first or last sample (e.g. a
    reaction still ringing there) stays unfiltered over a few periods of the
    cut-off. Two periods are skipped.
    """
    return 2.0 / cutoff_hz


def errors(t, x, t_ref, x_ref, window, cutoff_hz) -> dict:
    """Errors of ``x(t)`` against ``x_ref(t_ref)`` interpolated onto ``t``.

    Raw and low-passed (the filter acts on the error, x - x_ref, over the
    samples the reference covers; it is linear, so this is the difference of
    the filtered signals). Relative errors divide by max |ref| over the
    window (low-passed: max |lowpass(ref)|). The low-passed measures skip
    ``lowpass_edge(cutoff_hz)`` at both ends of the record as well.
    """
    t = np.asarray(t, float)
    eps = 1e-9 * max(abs(t_ref[-1] - t_ref[0]), 1e-300)
    cov = (t >= t_ref[0] - eps) & (t <= t_ref[-1] + eps)
    tc = t[cov]
    xr = np.interp(tc, t_ref, x_ref)
    e = np.asarray(x, float)[cov] - xr
    lo, hi = window
    w = (tc >= lo - eps) & (tc <= (np.inf if hi is None else hi + eps))
    out = {}
    if tc.size:
        edge = lowpass_edge(cutoff_hz)
        w_lp = w & (tc >= tc[0] + edge - eps) & (tc <= tc[-1] - edge + eps)
    else:
        w_lp = w
    for prefix, mask, err, ref in (
        ("", w, e, xr),
        ("lp_", w_lp, lowpass(tc, e, cutoff_hz), lowpass(tc, xr, cutoff_hz)),
    ):
        if not mask.any():
            out.update({f"{prefix}{k}": math.nan for k in ("ref_amplitude", *ERROR_KEYS)})
            continue
        ew = err[mask]
        amp = float(np.max(np.abs(ref[mask])))
        mx = float(np.max(np.abs(ew)))
        rms = float(np.sqrt(np.mean(ew**2)))
        out[f"{prefix}ref_amplitude"] = amp
        out[f"{prefix}max_abs"] = mx
        out[f"{prefix}rms_abs"] = rms
        out[f"{prefix}max_rel"] = mx / amp if amp > 0 else math.nan
        out[f"{prefix}rms_rel"] = rms / amp if amp > 0 else math.nan
    return out
