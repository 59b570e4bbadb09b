"""The times of a CARMEN log's scans: the log's own clock when it orders them, else message order.

Some logs print times with 6 significant digits (`1.01893e+09` for every line) or write 0 for
every time; such a clock cannot order the scans. Message order can: CARMEN loggers write ODOM
lines at a steady rate, so the number of messages between two scans measures the time between
them (on the suite's logs with working clocks the two correlate at 0.986 to 1.000). See
docs/episodes.md "Clocks".
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError, TopoevalError

CLOCKS = ("auto", "log", "messages", "scan-rate")
HANDFUL = 5  # scans the log's clock may drop without a warning
MAX_DROP = 0.01  # fraction of scans the log's clock may drop before it is refused (or re-timed, in auto)
MESSAGE_PERIOD = 0.15  # seconds per FLASER or ODOM message, measured on logs with working clocks
MAX_SPEED = 1.0  # m/s: re-timed scans are never closer in time than this speed allows
MAX_TURN_RATE = 1.0  # rad/s: likewise for turning


class ClockWarning(UserWarning):
    """A log's times were replaced or some of its scans dropped."""


@dataclass(frozen=True)
class Clock:
    """Which scans and ODOM lines are kept and their times; `info` goes into the episode's meta."""

    scan_keep: np.ndarray
    scan_times: np.ndarray
    odom_keep: np.ndarray
    odom_times: np.ndarray
    info: dict[str, Any]


def _increasing(times: np.ndarray, usable: np.ndarray | None = None) -> np.ndarray:
    """Keep-mask of the values above every earlier kept one (the first usable one is kept)."""
    keep = np.zeros(len(times), dtype=bool)
    last = -math.inf
    for i, t in enumerate(times):
        if (usable is None or usable[i]) and t > last:
            keep[i] = True
            last = t
    return keep


def _problem(times: np.ndarray, keep: np.ndarray) -> str:
    n = len(times)
    if n > 1 and np.all(times == times[0]):
        return f"all {n} scan times are {times[0]:g}"
    return f"{n - int(keep.sum())} of {n} scan times do not increase ({len(np.unique(times))} distinct values)"


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def _spread(base: np.ndarray, scan_base: np.ndarray, scan_times: np.ndarray) -> np.ndarray:
    """Move message times `base` piecewise linearly so scan times `scan_base` become `scan_times`;
    before the first and after the last scan messages keep their spacing."""
    out = np.interp(base, scan_base, scan_times)
    lo, hi = base < scan_base[0], base > scan_base[-1]
    out[lo] = base[lo] - scan_base[0] + scan_times[0]
    out[hi] = base[hi] - scan_base[-1] + scan_times[-1]
    return out


def resolve_clock(
    path: str,
    scan_times: np.ndarray,
    scan_order: np.ndarray,
    scan_odom: np.ndarray,
    odom_times: np.ndarray,
    odom_order: np.ndarray,
    odom_marker: np.ndarray,
    *,
    clock: str = "auto",
    message_period: float = MESSAGE_PERIOD,
    scan_rate: float | None = None,
    allow_drop: bool = False,
    max_speed: float = MAX_SPEED,
    max_turn_rate: float = MAX_TURN_RATE,
) -> Clock:
    """Times for the scans and ODOM lines of a log.

    scan_times, odom_times: the times as logged; scan_order, odom_order: each message's place among
    the FLASER and ODOM lines; scan_odom: (N, 3) odometry fields of the scans; odom_marker: ODOM
    lines that are not odometry (markers of corrected logs), never kept.
    clock: "log" (the logged times; scans whose time does not increase are dropped, refused above
    `MAX_DROP` unless `allow_drop`), "messages" (from message order), "scan-rate" (scans evenly at
    `scan_rate` Hz) or "auto" (the log's clock when it drops at most `MAX_DROP` of the scans, else
    "scan-rate" when `scan_rate` is given, else "messages").
    """
    if clock not in CLOCKS:
        raise TopoevalError(f"clock must be one of {', '.join(CLOCKS)}, got {clock!r}")
    if not message_period > 0 or (scan_rate is not None and not scan_rate > 0) or not (max_speed > 0 and max_turn_rate > 0):
        raise InputError("message_period, scan_rate, max_speed and max_turn_rate must be positive")
    if clock == "scan-rate" and scan_rate is None:
        raise InputError("clock 'scan-rate' needs a scan rate (scan_rate / --scan-rate, in Hz)")
    n = len(scan_times)
    keep = _increasing(scan_times)
    dropped = n - int(keep.sum())
    usable = bool(np.any(scan_times > 0)) and dropped <= MAX_DROP * n
    if clock == "auto":
        clock = "log" if usable else ("scan-rate" if scan_rate is not None else "messages")
        if clock != "log":
            warnings.warn(f"{path}: the log's clock cannot order the scans ({_problem(scan_times, keep)}); "
                          f"re-timed from message order ({_describe(clock, message_period, scan_rate, max_speed, max_turn_rate)}; "
                          f"see docs/episodes.md)", ClockWarning, stacklevel=3)
    if clock == "log":
        info: dict[str, Any] = {"method": "log", "dropped_scans": dropped}
        if dropped:
            reason = _problem(scan_times, keep)
            info["reason"] = reason
            if dropped > MAX_DROP * n and not allow_drop:
                raise InputError(f"{path}: the log's clock would drop {dropped} of {n} scans ({reason}); re-time "
                                 f"them (clock 'messages' or 'scan-rate'; 'auto' does so) or allow the drop "
                                 f"(allow_drop, --allow-drop)")
            if dropped > HANDFUL:
                warnings.warn(f"{path}: dropped {dropped} of {n} scans whose time does not increase ({reason})",
                              ClockWarning, stacklevel=3)
        okeep = _increasing(odom_times, (odom_times > 0) & ~odom_marker)
        return Clock(keep, scan_times[keep], okeep, odom_times[okeep], info)

    base_scan = scan_order * message_period
    if clock == "messages":
        step = np.diff(base_scan)
        d = np.linalg.norm(np.diff(scan_odom[:, :2], axis=0), axis=1)
        a = np.abs(_wrap(np.diff(scan_odom[:, 2])))
        limit = np.maximum(d / max_speed, a / max_turn_rate)
        t = base_scan[0] + np.concatenate([[0.0], np.cumsum(np.maximum(step, limit))])
        info = {"method": "messages", "message_period": message_period, "max_speed": max_speed,
                "max_turn_rate": max_turn_rate, "slowed_steps": int(np.sum(limit > step))}
    else:
        t = base_scan[0] + np.arange(n) / scan_rate
        info = {"method": "scan-rate", "scan_rate": scan_rate}
    info["reason"] = _problem(scan_times, keep) if not usable else "asked for"
    okeep = ~odom_marker
    if n > 1:
        otimes = _spread(odom_order[okeep] * message_period, base_scan, t)
    else:
        otimes = (odom_order[okeep] - scan_order[0]) * message_period + t[0]
    return Clock(np.ones(n, dtype=bool), t, okeep, otimes, info)


def _describe(clock: str, message_period: float, scan_rate: float | None, speed: float, turn: float) -> str:
    if clock == "scan-rate":
        return f"scans at {scan_rate:g} Hz"
    return f"{message_period:g} s per message, at most {speed:g} m/s and {turn:g} rad/s"


def describe_clock(info: dict[str, Any]) -> str:
    """One line for `episode info`: how the times were made."""
    method = info.get("method", "log")
    if method == "log":
        k = info.get("dropped_scans", 0)
        return "the log's own clock" + (f" ({k} scans dropped: {info.get('reason')})" if k else "")
    how = (f"scans at {info.get('scan_rate'):g} Hz" if method == "scan-rate"
           else f"message order, {info.get('message_period'):g} s per message")
    return f"re-timed from {how} ({info.get('reason')})"
