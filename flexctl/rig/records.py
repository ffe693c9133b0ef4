"""Rig records: a time vector and named channels in SI units, read from and written to CSV.

:class:`RigRecord` (units in the CSV header: ``time [s],tau [N m],theta [rad],w_tip [mm]``), the
channels it may hold (:data:`CHANNELS`) and the units it converts (:data:`UNITS`). Part of
:mod:`flexctl.rig.identify`.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .._validate import check_int, check_real
from .pluck import _check_time

__all__ = ["RigRecord", "CHANNELS", "UNITS"]


#: Channels a record may hold: name → (SI unit, meaning). ``strain`` and ``curvature`` need a
#: position along the beam, written ``strain@X`` (X in m from the hub).
CHANNELS = {
    "tau": ("N m", "hub torque (the input the model is driven with)"),
    "theta": ("rad", "hub angle (encoder)"),
    "theta_dot": ("rad/s", "hub angular velocity (tachometer)"),
    "w_tip": ("m", "tip deflection w(L) in the hub frame"),
    "y_tip": ("m", "tip position L theta + w(L)"),
    "tip_acc": ("m/s^2", "tangential tip acceleration d2(y_tip)/dt2 (accelerometer)"),
    "strain": ("1", "surface strain -c w''(x) at X (gauge at distance c from the neutral axis)"),
    "curvature": ("1/m", "curvature w''(x) at X"),
}
_POSITIONED = ("strain", "curvature")
#: Accepted units per channel (and for ``time``): unit → factor to SI.
UNITS = {
    "time": {"s": 1.0, "ms": 1e-3},
    "tau": {"N m": 1.0, "N·m": 1.0, "Nm": 1.0, "N*m": 1.0, "mN m": 1e-3},
    "theta": {"rad": 1.0, "mrad": 1e-3, "deg": math.pi / 180.0},
    "theta_dot": {"rad/s": 1.0, "deg/s": math.pi / 180.0},
    "w_tip": {"m": 1.0, "mm": 1e-3, "um": 1e-6},
    "y_tip": {"m": 1.0, "mm": 1e-3, "um": 1e-6},
    "tip_acc": {"m/s^2": 1.0, "m/s²": 1.0, "g": 9.80665},
    "strain": {"1": 1.0, "-": 1.0, "m/m": 1.0, "ustrain": 1e-6, "µstrain": 1e-6,
               "microstrain": 1e-6},
    "curvature": {"1/m": 1.0, "m^-1": 1.0},
}
_META_UNITS = {"gauge_distance": {"m": 1.0, "mm": 1e-3}}
_HEADER = re.compile(r"^\s*([A-Za-z_]+)(?:@([^\s\[\(]+))?\s*(?:[\[\(]\s*(.*?)\s*[\]\)])?\s*$")


def _accepted_channels():
    return ", ".join(f"{k}{'@X' if k in _POSITIONED else ''} [{v[0]}]" for k, v in CHANNELS.items())


def _parse_channel_name(name):
    """('strain', 0.05) for 'strain@0.05'; ('w_tip', None) for 'w_tip'; ValueError otherwise."""
    if not isinstance(name, str):
        raise TypeError(f"channel names must be strings, got {name!r}.")
    base, _, pos = name.partition("@")
    if base not in CHANNELS:
        raise ValueError(f"unknown channel {name!r}; accepted channels are {_accepted_channels()}.")
    if base in _POSITIONED:
        if not pos:
            raise ValueError(f"channel {name!r} needs a position along the beam: write "
                             f"'{base}@X' with X in m from the hub (e.g. '{base}@0.05').")
        try:
            x = float(pos)
        except ValueError:
            raise ValueError(f"channel {name!r}: position {pos!r} is not a number (m).") from None
        if not (math.isfinite(x) and x >= 0):
            raise ValueError(f"channel {name!r}: position must be a finite number >= 0 m, got {pos!r}.")
        return base, x
    if pos:
        raise ValueError(f"channel {name!r}: only {', '.join(_POSITIONED)} take a position '@X'.")
    return base, None


class RigRecord:
    """A measured (or synthetic) record of a flexible link: time and named channels, SI units.

    Parameters
    ----------
    time : array_like, shape (N,)
        Sample times, s, strictly increasing (N ≥ 3).
    channels : mapping of str to array_like
        Channel name → N values in SI units. Names (:data:`CHANNELS`): ``tau`` [N m],
        ``theta`` [rad], ``theta_dot`` [rad/s], ``w_tip`` [m], ``y_tip`` [m], ``tip_acc``
        [m/s²], ``strain@X`` [1] and ``curvature@X`` [1/m] at X m from the hub.
    gauge_distance : float, optional
        Signed distance c of the strain gauges from the beam's neutral axis, m (strain = −c·w'');
        required when a ``strain@X`` channel is present.
    name : str, optional
        A label (the file name for :meth:`from_csv`).

    Raises
    ------
    ValueError
        Naming the channel: unknown channel, wrong length, non-finite value (with its row and
        time), time not strictly increasing, a strain channel without ``gauge_distance``.

    Examples
    --------
    >>> import numpy as np
    >>> from flexctl import RigRecord
    >>> rec = RigRecord(np.arange(4) * 1e-3, {"tau": np.zeros(4), "theta": np.zeros(4)})
    >>> rec.names
    ('tau', 'theta')
    """

    def __init__(self, time, channels, *, gauge_distance=None, name=""):
        self._time = _check_time(time, "time")
        if not isinstance(channels, Mapping) or not channels:
            raise TypeError("channels must be a non-empty mapping of channel name to values, got "
                            f"{type(channels).__name__}.")
        data = {}
        for key, values in channels.items():
            base, _ = _parse_channel_name(key)
            try:
                arr = np.array(values, dtype=float)
            except (TypeError, ValueError):
                raise TypeError(f"channel {key!r} must be an array of numbers.") from None
            if arr.ndim != 1 or arr.size != self._time.size:
                raise ValueError(f"channel {key!r} has {arr.size if arr.ndim == 1 else arr.shape} "
                                 f"samples but time has {self._time.size}; every channel needs one "
                                 "value per time.")
            bad = ~np.isfinite(arr)
            if bad.any():
                k = int(np.argmax(bad))
                raise ValueError(f"channel {key!r} has a non-finite value ({float(arr[k])!r}) at row {k} "
                                 f"(t = {self._time[k]:.6g} s).")
            arr.setflags(write=False)
            data[key] = arr
        if gauge_distance is not None:
            gauge_distance = check_real("gauge_distance", gauge_distance)
            if gauge_distance == 0:
                raise ValueError("gauge_distance must be non-zero (m from the neutral axis).")
        if any(k.startswith("strain@") for k in data) and gauge_distance is None:
            raise ValueError("a strain channel needs gauge_distance (signed distance of the gauge "
                             "from the neutral axis, m; strain = -gauge_distance * w''(x)).")
        self._time.setflags(write=False)
        self._data = data
        self.gauge_distance = gauge_distance
        self.name = str(name)

    # ---------------------------------------------------------------- access
    @property
    def time(self) -> np.ndarray:
        """Sample times, s (read-only)."""
        return self._time

    @property
    def names(self) -> tuple[str, ...]:
        """Channel names, in order."""
        return tuple(self._data)

    @property
    def channels(self) -> dict[str, np.ndarray]:
        """Channel name → values (SI units, read-only arrays)."""
        return dict(self._data)

    def __getitem__(self, name) -> np.ndarray:
        if name == "time":
            return self._time
        if name not in self._data:
            raise KeyError(f"record has no channel {name!r}; its channels are {list(self._data)}.")
        return self._data[name]

    def __contains__(self, name) -> bool:
        return name in self._data

    def __len__(self) -> int:
        return int(self._time.size)

    def __repr__(self):
        return (f"RigRecord({len(self)} samples, {self._time[0]:g}..{self._time[-1]:g} s, "
                f"channels {list(self._data)})")

    def window(self, t_start=None, t_stop=None) -> RigRecord:
        """The samples with t_start ≤ t ≤ t_stop (s) as a new record."""
        m = np.ones(len(self), dtype=bool)
        if t_start is not None:
            m &= self._time >= check_real("t_start", t_start)
        if t_stop is not None:
            m &= self._time <= check_real("t_stop", t_stop)
        return RigRecord(self._time[m], {k: v[m] for k, v in self._data.items()},
                         gauge_distance=self.gauge_distance, name=self.name)

    # ------------------------------------------------------------- synthetic
    @classmethod
    def from_response(cls, response, channels=("tau", "theta", "w_tip"), *, name="") -> RigRecord:
        """A record from a simulated response (``control.TimeResponseData`` or ``BatchResult.response(i)``).

        ``channels`` are output names of the response with the meaning of :data:`CHANNELS`
        (``tau``, ``theta``, ``theta_dot``, ``w_tip``, ``y_tip``); values are copied exactly.
        Add sensor effects with :meth:`with_noise`.
        """
        labels = list(getattr(response, "output_labels", []) or [])
        y = np.asarray(response.outputs, dtype=float).reshape(len(labels), -1)
        data = {}
        for c in channels:
            _parse_channel_name(c)
            if c not in labels:
                raise ValueError(f"response has no output {c!r}; its outputs are {labels}.")
            data[c] = y[labels.index(c)]
        return cls(np.asarray(response.time, dtype=float), data, name=name)

    def with_noise(self, noise=None, *, quantization=None, seed=None) -> RigRecord:
        """A copy with sensor effects: Gaussian noise and quantization per channel.

        Parameters
        ----------
        noise : mapping, optional
            Channel → standard deviation of white Gaussian noise (SI units).
        quantization : mapping, optional
            Channel → quantization step q (SI units): values are rounded to multiples of q
            after the noise is added (an encoder of N lines read in quadrature: q = 2π/(4N)).
        seed : int or numpy.random.Generator, optional
            Random source.
        """
        rng = np.random.default_rng(seed)
        noise = dict(noise or {})
        quantization = dict(quantization or {})
        for what, table in (("noise", noise), ("quantization", quantization)):
            for k, v in table.items():
                if k not in self._data:
                    raise ValueError(f"{what} names channel {k!r}, which the record does not have; "
                                     f"its channels are {list(self._data)}.")
                if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                    raise ValueError(f"{what}[{k!r}] must be a finite number >= 0, got {v!r}.")
        data = {}
        for k, v in self._data.items():
            out = v + noise[k] * rng.standard_normal(v.size) if noise.get(k) else v.copy()
            if quantization.get(k):
                q = quantization[k]
                out = q * np.round(out / q)
            data[k] = out
        return RigRecord(self._time, data, gauge_distance=self.gauge_distance, name=self.name)

    # ------------------------------------------------------------------ CSV
    @classmethod
    def from_csv(cls, path, *, delimiter=",") -> RigRecord:
        """Load a record from CSV, converting every column to SI units.

        Format: optional comment lines starting with ``#`` (``# gauge_distance = 1.5 mm`` sets
        the gauge distance; other comments are ignored), one header line naming the columns
        with their units, then one line of numbers per sample::

            # flexctl rig record
            time [s],tau [N m],theta [rad],w_tip [mm],strain@0.05 [ustrain]
            0.000,0.0,0.0,0.0,0.0

        The first column is ``time``; units per channel are those of :data:`UNITS`.

        Raises
        ------
        ValueError
            Naming the column (and the line): a missing or unknown unit, an unknown or repeated
            column, a line with the wrong number of values, a value that is not a number or is
            NaN, time not strictly increasing.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ValueError(f"Cannot read record file {str(path)!r}: {exc.strerror}.") from exc
        where = f"Record file {str(path)!r}"
        meta = {}
        header, header_line, rows, lines = None, 0, [], []
        for lineno, line in enumerate(text.splitlines(), 1):
            s = line.strip()
            if not s:
                continue
            if s.startswith("#"):
                key, eq, val = s[1:].partition("=")
                key = key.strip()
                if eq and key in _META_UNITS:
                    meta[key] = _parse_meta(where, lineno, key, val)
                continue
            cells = next(csv.reader([s], delimiter=delimiter))
            if header is None:
                header, header_line = [c.strip() for c in cells], lineno
                continue
            rows.append(cells)
            lines.append(lineno)
        if header is None:
            raise ValueError(f"{where} has no header line (e.g. 'time [s],tau [N m],theta [rad]').")
        names, factors = [], []
        for col, cell in enumerate(header):
            m = _HEADER.match(cell)
            if not m:
                raise ValueError(f"{where}, line {header_line}: cannot read column {col + 1} header "
                                 f"{cell!r}; write it as 'name [unit]', e.g. 'w_tip [mm]'.")
            base, pos, unit = m.group(1), m.group(2), m.group(3)
            full = base + (f"@{pos}" if pos else "")
            if col == 0:
                if full != "time":
                    raise ValueError(f"{where}, line {header_line}: the first column must be "
                                     f"'time [s]', got {cell!r}.")
            else:
                if base not in CHANNELS:
                    raise ValueError(f"{where}, line {header_line}: unknown column {full!r}; "
                                     f"accepted channels are {_accepted_channels()}.")
                _parse_channel_name(full)
            if not unit:
                raise ValueError(f"{where}, line {header_line}: column {full!r} has no unit; write "
                                 f"it as '{full} [{next(iter(UNITS[base]))}]'.")
            unit_n = " ".join(unit.split())
            if unit_n not in UNITS[base]:
                raise ValueError(f"{where}, line {header_line}: column {full!r} has unit {unit!r}; "
                                 f"accepted units are {list(UNITS[base])}.")
            if full in names:
                raise ValueError(f"{where}, line {header_line}: column {full!r} appears twice.")
            names.append(full)
            factors.append(UNITS[base][unit_n])
        if not rows:
            raise ValueError(f"{where} has a header but no data lines.")
        values = np.empty((len(rows), len(names)))
        for i, (cells, lineno) in enumerate(zip(rows, lines, strict=True)):
            if len(cells) != len(names):
                raise ValueError(f"{where}, line {lineno}: {len(cells)} values, but the header has "
                                 f"{len(names)} columns ({', '.join(names)}).")
            for j, c in enumerate(cells):
                try:
                    v = float(c)
                except ValueError:
                    raise ValueError(f"{where}, line {lineno}, column {names[j]!r}: {c.strip()!r} "
                                     "is not a number.") from None
                if not math.isfinite(v):
                    raise ValueError(f"{where}, line {lineno}, column {names[j]!r}: the value is "
                                     f"{c.strip()!r}; every value must be finite (no NaN).")
                values[i, j] = v
        values *= np.array(factors)
        t = values[:, 0]
        d = np.diff(t)
        if not np.all(d > 0):
            k = int(np.argmax(~(d > 0)))
            raise ValueError(f"{where}, line {lines[k + 1]}, column 'time': time must be strictly "
                             f"increasing, but {float(t[k + 1])!r} s follows {float(t[k])!r} s.")
        try:
            return cls(t, {n: values[:, j + 1] for j, n in enumerate(names[1:])},
                       gauge_distance=meta.get("gauge_distance"), name=path.name)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None

    def to_csv(self, path, *, digits=12) -> Path:
        """Write the record as CSV in SI units (the format of :meth:`from_csv`); returns the path."""
        path = Path(path)
        digits = check_int("digits", digits, 3, 17)
        head = ["time [s]"] + [f"{k} [{CHANNELS[_parse_channel_name(k)[0]][0]}]" for k in self._data]
        cols = np.column_stack([self._time] + list(self._data.values()))
        with path.open("w", encoding="utf-8", newline="") as f:
            f.write("# flexctl rig record (SI units)\n")
            if self.gauge_distance is not None:
                f.write(f"# gauge_distance = {self.gauge_distance!r} m\n")
            f.write(",".join(head) + "\n")
            fmt = f"%.{digits}g"
            np.savetxt(f, cols, delimiter=",", fmt=fmt)
        return path


def _parse_meta(where, lineno, key, val):
    parts = val.split()
    try:
        v = float(parts[0])
    except (ValueError, IndexError):
        raise ValueError(f"{where}, line {lineno}: {key} must be 'number unit', got "
                         f"{val.strip()!r}.") from None
    unit = parts[1] if len(parts) > 1 else ""
    if unit not in _META_UNITS[key]:
        raise ValueError(f"{where}, line {lineno}: {key} unit {unit!r} is not one of "
                         f"{list(_META_UNITS[key])}.")
    return v * _META_UNITS[key][unit]
