"""Trial logs: reading and checking the CSV a boat records while it runs the trial plan.

Columns (a header row, in any order; other columns are ignored):
    time_s, x_m, y_m, heading_rad, u_mps, v_mps, r_radps, n_left_rps, n_right_rps
in the package's frame (x east, y north, heading counter-clockwise from east, u forward, v to
port, r > 0 turning to port); n_left_rps / n_right_rps are the propeller speeds as applied
(tachometer or ESC report, left = port), row k held over [t_k, t_{k+1}). Optional:
n_left_cmd_rps, n_right_cmd_rps (what was commanded; then the propeller lag and rate limit are
identified from command and response).
Checks (each failure names file, column and row): every value a finite number; time strictly
increasing; a sample rate of 5 Hz or more (median interval <= 0.2 s) and no gap longer than
1 s; at least 60 s of data. The heading is unwrapped.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from usv_salvage.errors import DataError

LOG_COLUMNS = ("time_s", "x_m", "y_m", "heading_rad", "u_mps", "v_mps", "r_radps", "n_left_rps",
               "n_right_rps")
COMMAND_COLUMNS = ("n_left_cmd_rps", "n_right_cmd_rps")
MAX_MEDIAN_DT_S = 0.2
MAX_GAP_S = 1.0
MIN_DURATION_S = 60.0


@dataclass(frozen=True)
class TrialLog:
    """A checked trial log (arrays of one length; commands None when not logged)."""

    time_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    heading_rad: np.ndarray
    u_mps: np.ndarray
    v_mps: np.ndarray
    r_radps: np.ndarray
    n_left_rps: np.ndarray
    n_right_rps: np.ndarray
    n_left_cmd_rps: np.ndarray | None = None
    n_right_cmd_rps: np.ndarray | None = None
    source: str = "<log>"

    def __len__(self) -> int:
        return len(self.time_s)

    @property
    def has_commands(self) -> bool:
        return self.n_left_cmd_rps is not None

    @property
    def states(self) -> np.ndarray:
        """(K, 6): x, y, psi, u, v, r."""
        return np.column_stack([self.x_m, self.y_m, self.heading_rad, self.u_mps, self.v_mps,
                                self.r_radps])

    @property
    def propellers(self) -> np.ndarray:
        return np.column_stack([self.n_left_rps, self.n_right_rps])

    @property
    def commands(self) -> np.ndarray | None:
        if self.n_left_cmd_rps is None:
            return None
        return np.column_stack([self.n_left_cmd_rps, self.n_right_cmd_rps])

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])

    def slice(self, start: int, stop: int) -> TrialLog:
        cut = {name: getattr(self, name)[start:stop] for name in LOG_COLUMNS}
        for name in COMMAND_COLUMNS:
            value = getattr(self, name)
            cut[name] = None if value is None else value[start:stop]
        return TrialLog(**cut, source=self.source)

    def columns(self) -> dict[str, np.ndarray]:
        out = {name: getattr(self, name) for name in LOG_COLUMNS}
        if self.has_commands:
            out.update({name: getattr(self, name) for name in COMMAND_COLUMNS})
        return out

    def write_csv(self, path: str | Path) -> Path:
        path = Path(path)
        cols = self.columns()
        names = list(cols)
        data = np.column_stack([cols[n] for n in names])
        with path.open("w", newline="") as fh:
            fh.write(",".join(names) + "\n")
            for row in data:
                fh.write(",".join(f"{v:.6g}" for v in row) + "\n")
        return path


def trial_log_from_columns(columns: dict[str, Any], source: str = "<log>") -> TrialLog:
    """A TrialLog from arrays (column name -> values), with the checks of the module docstring."""
    missing = [c for c in LOG_COLUMNS if c not in columns]
    if missing:
        raise DataError(source, missing[0], None,
                        f"missing column(s) {missing}; a trial log needs {list(LOG_COLUMNS)}")
    cmd_given = [c for c in COMMAND_COLUMNS if c in columns]
    if len(cmd_given) == 1:
        other = [c for c in COMMAND_COLUMNS if c not in columns][0]
        raise DataError(source, other, None, f"missing: {cmd_given[0]} is given, so both command "
                        "columns are needed (or neither)")
    names = list(LOG_COLUMNS) + cmd_given
    arrays: dict[str, np.ndarray] = {}
    n = None
    for name in names:
        a = np.asarray(columns[name], dtype=float).reshape(-1)
        if n is None:
            n = a.size
        elif a.size != n:
            raise DataError(source, name, None, f"{a.size} values, expected {n} like {names[0]}")
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise DataError(source, name, int(bad[0]) + 1, f"value {a[bad[0]]!r}: expected a finite number")
        arrays[name] = a
    assert n is not None
    if n < 2:
        raise DataError(source, "time_s", None,
                        f"{n} data rows: expected a log of {MIN_DURATION_S:g} s or more")
    t = arrays["time_s"]
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0.0)
    if bad.size:
        k = int(bad[0]) + 1
        raise DataError(source, "time_s", k + 1, f"time {t[k]!r} after {t[k - 1]!r}: expected strictly "
                        "increasing times")
    med = float(np.median(dt))
    if med > MAX_MEDIAN_DT_S:
        raise DataError(source, "time_s", None, f"median sample interval {med:.3g} s: expected 5 Hz or "
                        f"more (<= {MAX_MEDIAN_DT_S} s)")
    gaps = np.flatnonzero(dt > MAX_GAP_S)
    if gaps.size:
        k = int(gaps[0]) + 1
        raise DataError(source, "time_s", k + 1, f"a gap of {dt[k - 1]:.3g} s after time {t[k - 1]!r}: "
                        f"expected no gap longer than {MAX_GAP_S:g} s (split the log, or run the "
                        "trial again)")
    if t[-1] - t[0] < MIN_DURATION_S:
        raise DataError(source, "time_s", None, f"the log lasts {t[-1] - t[0]:.3g} s: expected "
                        f"{MIN_DURATION_S:g} s or more (the trial plan lasts about 7 minutes)")
    arrays["heading_rad"] = np.unwrap(arrays["heading_rad"])
    return TrialLog(**{k: arrays[k] for k in LOG_COLUMNS},
                    n_left_cmd_rps=arrays.get("n_left_cmd_rps"),
                    n_right_cmd_rps=arrays.get("n_right_cmd_rps"), source=source)


def read_trial_log(path: str | Path) -> TrialLog:
    """Read and check a trial log CSV (module docstring); errors name file, column and row."""
    path = Path(path)
    source = str(path)
    try:
        fh = path.open(newline="")
    except FileNotFoundError:
        raise DataError(source, "", None, "file not found") from None
    except OSError as exc:
        raise DataError(source, "", None, f"cannot read: {exc}") from None
    with fh:
        reader = csv.reader(fh)
        try:
            header = next(reader)
        except StopIteration:
            raise DataError(source, "", None, "empty file: expected a header row and data") from None
        except csv.Error as exc:
            raise DataError(source, "", None, f"not a CSV file: {exc}") from None
        header = [h.strip() for h in header]
        dup = sorted({h for h in header if header.count(h) > 1})
        if dup:
            raise DataError(source, dup[0], None, "the column appears more than once in the header")
        missing = [c for c in LOG_COLUMNS if c not in header]
        if missing:
            raise DataError(source, missing[0], None, f"missing column(s) {missing} in the header "
                            f"{header}; a trial log needs {list(LOG_COLUMNS)}")
        wanted = [c for c in (*LOG_COLUMNS, *COMMAND_COLUMNS) if c in header]
        index = {c: header.index(c) for c in wanted}
        values: dict[str, list[float]] = {c: [] for c in wanted}
        row_no = 0
        try:
            for row_no, row in enumerate(reader, start=1):
                if not row or all(not cell.strip() for cell in row):
                    continue
                if len(row) != len(header):
                    raise DataError(source, "", row_no, f"{len(row)} fields, expected {len(header)} as in "
                                    "the header")
                for c in wanted:
                    cell = row[index[c]].strip()
                    try:
                        value = float(cell)
                    except ValueError:
                        raise DataError(source, c, row_no, f"{cell!r} is not a number") from None
                    if not math.isfinite(value):
                        raise DataError(source, c, row_no, f"value {cell!r}: expected a finite number")
                    values[c].append(value)
        except csv.Error as exc:
            raise DataError(source, "", row_no + 1, f"not valid CSV: {exc}") from None
    return trial_log_from_columns({c: np.array(v) for c, v in values.items()}, source)
