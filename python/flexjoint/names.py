"""What a run produces, by name: the logged columns and their units, the metrics and their meaning.

The names come from the core (``_core.LOG_COLUMNS``, the trajectory log's columns, and
``_core.METRIC_NAMES``, the fields of its metrics summary), so that the Python package lists
them nowhere else. A module of its own, imported by :mod:`flexjoint.result`,
:mod:`flexjoint.plots` and the batch and backend code alike, none of which imports the others
for these.
"""

from __future__ import annotations

from . import _core

#: Columns of a trajectory log, in the core's order: t, the state q, dq, th, dth, then the
#: controller's signals.
LOG_COLUMNS: tuple[str, ...] = tuple(_core.LOG_COLUMNS)

#: The state (q, dq, th, dth), the log's columns after t.
STATE_NAMES: tuple[str, ...] = LOG_COLUMNS[1:5]

#: The metrics of a run, in the core's order (``MetricsSummary`` in ``metrics.rs``).
METRIC_NAMES: tuple[str, ...] = tuple(_core.METRIC_NAMES)

#: Units of the logged signals, for plot labels and the CSV header.
UNITS = {
    "t": "s", "q": "rad", "dq": "rad/s", "th": "rad", "dth": "rad/s", "q_d": "rad", "th_d": "rad",
    "tau": "N m", "u0": "N m", "u_d": "N m", "tau_m": "N m", "sigma": "rad/(s kg m^2)", "dhat": "rad",
    "e": "rad",
}

_METRIC_TEXT = {
    "rms_e": "RMS of e = q - q_d over the window [rad]",
    "max_e": "max |e| over the window [rad]",
    "iae": "integral of |e| over the whole run [rad s]",
    "peak_tau_m": "max |tau_m| over the whole run [N m]",
    "tv_tau_m": "total variation of tau_m per second over the window [N m/s]",
    "rms_track": "RMS of th - th_d over the window [rad]",
    "max_sigma": "max |sigma| over the window",
    "tv_th_d": "total variation of th_d per second over the window [rad/s]",
    "window": "duration of the metrics window [s]",
}

#: Human-readable names of the metrics (``docs/theory.md``, section Metrics), in the order of
#: ``METRIC_NAMES``; a metric the core adds without a text here fails at import, by name.
METRIC_DOCS = {name: _METRIC_TEXT[name] for name in METRIC_NAMES}
