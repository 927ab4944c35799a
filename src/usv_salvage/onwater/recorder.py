"""Flight recorder: every control period's inputs and outputs in an MCAP file.

Why MCAP (docs/decisions.md, "On the water"): one self-describing file that Foxglove and the
`mcap` CLI open as it is, with standard schemas for what robotics tools draw (the boat's and the
target's position on a map, the local pose, log lines), written incrementally in small chunks so
a run cut short keeps all but its last chunk. Messages are JSON (`jsonschema` schemas): Python's
float repr round-trips exactly, which `replay` relies on.

Topics:
- `/usv_salvage/meta` (once): boat, vessel, gains, autopilot calibration, companion settings,
  datum, versions, and the controller: `controller` (predictive | paper), its settings in
  `salvage` (`MissionSettings` / `SalvageParams`), `controller_class`, `controller_dt_s` and,
  for the predictive one, `derived_settings` -- everything replay needs to rebuild the core.
  Format 1 logs (no `controller`) flew the published STT with `SalvageParams`.
- `/usv_salvage/cycle`: per period, `inputs` (`core.CycleInputs`), `outputs`
  (`core.CycleOutputs`), and `io` (what was received and sent: observation, ages, counters,
  deadline figures). Only `inputs` feed the replay; `outputs` are what it must reproduce.
- `/boat/fix`, `/target/fix` (`foxglove.LocationFix`), `/boat/pose` (`foxglove.PoseInFrame`,
  frame "enu" about the datum), `/log` (`foxglove.Log`: state changes, failsafes, autopilot text).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from usv_salvage.errors import ScenarioError

FORMAT = "usv-salvage flight log 2"  # 1: before the controller was named (always the published STT)
CYCLE_TOPIC = "/usv_salvage/cycle"
META_TOPIC = "/usv_salvage/meta"
_TIME = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
SCHEMAS: dict[str, dict[str, Any]] = {
    "foxglove.LocationFix": {
        "type": "object",
        "title": "foxglove.LocationFix",
        "properties": {
            "timestamp": _TIME,
            "frame_id": {"type": "string"},
            "latitude": {"type": "number"},
            "longitude": {"type": "number"},
            "altitude": {"type": "number"},
            "position_covariance": {"type": "array", "items": {"type": "number"}},
            "position_covariance_type": {"type": "integer"},
        },
    },
    "foxglove.PoseInFrame": {
        "type": "object",
        "title": "foxglove.PoseInFrame",
        "properties": {
            "timestamp": _TIME,
            "frame_id": {"type": "string"},
            "pose": {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}},
        },
    },
    "foxglove.Log": {
        "type": "object",
        "title": "foxglove.Log",
        "properties": {
            "timestamp": _TIME,
            "level": {"type": "integer"},
            "message": {"type": "string"},
            "name": {"type": "string"},
            "file": {"type": "string"},
            "line": {"type": "integer"},
        },
    },
    "usv_salvage.Cycle": {
        "type": "object",
        "title": "usv_salvage.Cycle",
        "description": "One control period: inputs of CompanionCore.step, its outputs, and I/O figures.",
        "properties": {"inputs": {"type": "object"}, "outputs": {"type": "object"}, "io": {"type": "object"}},
    },
    "usv_salvage.Meta": {"type": "object", "title": "usv_salvage.Meta"},
}
TOPICS = {
    META_TOPIC: "usv_salvage.Meta",
    CYCLE_TOPIC: "usv_salvage.Cycle",
    "/boat/fix": "foxglove.LocationFix",
    "/target/fix": "foxglove.LocationFix",
    "/boat/pose": "foxglove.PoseInFrame",
    "/log": "foxglove.Log",
}
LOG_LEVELS = {"debug": 1, "info": 2, "warning": 3, "error": 4, "fatal": 5}


def _clean(obj: Any) -> Any:
    """JSON-safe copy: non-finite floats become None (never expected from the core)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    return obj


def dumps(obj: Any) -> bytes:
    try:
        return json.dumps(obj, allow_nan=False, separators=(",", ":")).encode()
    except ValueError:
        return json.dumps(_clean(obj), allow_nan=False, separators=(",", ":")).encode()


def _stamp(t_ns: int) -> dict[str, int]:
    return {"sec": t_ns // 1_000_000_000, "nsec": t_ns % 1_000_000_000}


class FlightRecorder:
    """Writes the log; `close()` (also on SIGINT/SIGTERM) finishes the file."""

    def __init__(self, path: str | Path, meta: dict[str, Any], chunk_size: int = 64 * 1024) -> None:
        from mcap.writer import CompressionType, Writer

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")  # noqa: SIM115 -- closed in close()
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="usv-salvage")
        schema_ids = {
            name: self._writer.register_schema(name, "jsonschema", dumps(schema))
            for name, schema in SCHEMAS.items()
        }
        self._channels = {
            topic: self._writer.register_channel(topic, "json", schema_ids[schema])
            for topic, schema in TOPICS.items()
        }
        self._seq = 0
        self.closed = False
        self._write(META_TOPIC, meta, 0)

    def _write(self, topic: str, obj: dict[str, Any], t_ns: int) -> None:
        if self.closed:
            return
        self._seq += 1
        self._writer.add_message(
            self._channels[topic], log_time=t_ns, data=dumps(obj), publish_time=t_ns, sequence=self._seq
        )

    def cycle(self, t_ns: int, inputs: dict[str, Any], outputs: dict[str, Any], io: dict[str, Any]) -> None:
        self._write(CYCLE_TOPIC, {"inputs": inputs, "outputs": outputs, "io": io}, t_ns)

    def location(self, topic: str, t_ns: int, lat_deg: float, lon_deg: float, frame: str) -> None:
        self._write(
            topic,
            {
                "timestamp": _stamp(t_ns),
                "frame_id": frame,
                "latitude": lat_deg,
                "longitude": lon_deg,
                "altitude": 0.0,
                "position_covariance": [0.0] * 9,
                "position_covariance_type": 0,
            },
            t_ns,
        )

    def pose(self, t_ns: int, x_m: float, y_m: float, psi_rad: float) -> None:
        half = 0.5 * psi_rad
        self._write(
            "/boat/pose",
            {
                "timestamp": _stamp(t_ns),
                "frame_id": "enu",
                "pose": {
                    "position": {"x": x_m, "y": y_m, "z": 0.0},
                    "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(half), "w": math.cos(half)},
                },
            },
            t_ns,
        )

    def log(self, t_ns: int, level: str, message: str) -> None:
        self._write(
            "/log",
            {
                "timestamp": _stamp(t_ns),
                "level": LOG_LEVELS.get(level, 2),
                "message": message,
                "name": "usv-salvage mavlink",
                "file": "",
                "line": 0,
            },
            t_ns,
        )

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self._writer.finish()
        finally:
            self._file.close()


def read_log(
    path: str | Path, topics: tuple[str, ...] = (META_TOPIC, CYCLE_TOPIC)
) -> tuple[dict[str, Any], list[dict[str, Any]], dict[str, list[dict[str, Any]]]]:
    """(meta, cycles, other topics) of a flight log; a file cut short is read up to its last
    complete chunk. A missing or foreign file is a ScenarioError naming it."""
    from mcap.reader import NonSeekingReader, make_reader

    path = Path(path)
    if not path.is_file():
        raise ScenarioError(str(path), "<file>", "file not found")
    meta: dict[str, Any] | None = None
    cycles: list[dict[str, Any]] = []
    other: dict[str, list[dict[str, Any]]] = {}

    def consume(reader: Any) -> None:
        nonlocal meta
        for _schema, channel, message in _iterate(reader):
            obj = json.loads(message.data)
            if channel.topic == META_TOPIC:
                meta = obj
            elif channel.topic == CYCLE_TOPIC:
                cycles.append(obj)
            elif channel.topic in topics or not topics:
                other.setdefault(channel.topic, []).append(obj)

    try:
        with open(path, "rb") as f:
            consume(make_reader(f))
    except Exception:  # noqa: BLE001 -- a truncated file has no summary: read it linearly
        meta, cycles, other = None, [], {}
        with open(path, "rb") as f:
            try:
                consume(NonSeekingReader(f))
            except Exception:  # noqa: BLE001 -- stop at the damaged tail
                pass
    if meta is None:
        raise ScenarioError(str(path), "<file>", f"not a usv-salvage flight log (no {META_TOPIC} message)")
    return meta, cycles, other


def _iterate(reader: Any):
    try:
        return reader.iter_messages(log_time_order=False)
    except TypeError:
        return reader.iter_messages()
