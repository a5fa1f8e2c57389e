"""MCAP logs of a run, readable by Foxglove (or Lichtblick) and exactly back into numpy.

:func:`write_mcap` writes a :class:`~twmr_drake.sim.runner.SimulationResult` as an MCAP file: JSON
messages described by JSON schemas, zstd-compressed chunks.  Channels (all times in the message
are the simulation's own floats ``t`` [s]; ``log_time`` is ``round(t·10⁹)`` [ns])::

    /twmr/state       twmr.State          true state [x, ẋ, θ, θ̇]
    /twmr/estimate    twmr.State          the measured state the controller read
    /twmr/reference   twmr.Reference      [x_r, v_r, θ_r, θ̇_r] used at t_k
    /twmr/torque      twmr.Torque         command u_k applied on [t_k, t_{k+1}) [N·m]
    /twmr/push        twmr.Push           push force at the body's COM [N]
    /twmr/sensors     twmr.Sensors        raw counts / ADC codes (only when result.extras has them)
    /twmr/events      twmr.Event          run start/end, push start/end, fall, setpoint reached
    /twmr/log         foxglove.Log        the same events as text, for Foxglove's Log panel
    /tf               foxglove.FrameTransform  world → base_link (axle, pitch θ), base_link → wheel,
                                          world → reference (x_r on the surface)
    /scene            foxglove.SceneUpdate     body box, wheel cylinders, ground, reference pole

The effective scenario YAML is attached as ``scenario.yaml``; run metadata (package, Drake, mcap and
Python versions, seed, profile, status, …) is in the metadata record ``run`` and the result's scalar
metrics, when any, in ``metrics``.

:func:`read_mcap` is the exact inverse: every float comes back bit for bit (JSON of Python floats is
their shortest round-tripping repr; NaN is written as ``null`` and read back as NaN; ±inf is
refused).
:func:`simulation_arrays` rebuilds the arrays of :meth:`SimulationResult.arrays` from it.

A log is written under a temporary name in its directory and renamed when complete
(:func:`twmr_drake.files.atomic_output`), so a run that fails or is killed midway never leaves a
truncated file under the final name.

``twmr_drake/io/foxglove_layout.json`` (:data:`LAYOUT_PATH`) is a Foxglove layout for these logs: a
3D panel on /scene and /tf, plots of x, θ, u and the reference, and the estimate against the truth
(in Foxglove: Layouts → Import from file).

Frames (Foxglove, z up): x rightward, the axle along y, pitch θ > 0 (top of the body moving towards
+x) is a positive rotation about +y, and so is the wheel's rolling angle x/r.  On a slope φ the
surface rises along (cos φ, 0, sin φ) and the axle sits r above it along the surface normal.
"""

from __future__ import annotations

import contextlib
import json
import math
import platform
from collections.abc import Callable, Iterator
from importlib import metadata as _importlib_metadata
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from mcap.decoder import DecoderFactory
from mcap.reader import make_reader
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

from twmr_drake import __version__
from twmr_drake.control.references import REFERENCE_NAMES, TrajectoryParams
from twmr_drake.errors import LogReadError
from twmr_drake.files import atomic_output
from twmr_drake.model.plant import STATE_NAMES, STATE_UNITS
from twmr_drake.scenarios import dump_scenario

__all__ = [
    "CHANNELS",
    "LAYOUT_PATH",
    "EVENT_KINDS",
    "SETPOINT_TOLERANCE",
    "SCHEMAS",
    "write_mcap",
    "read_mcap",
    "read_metadata",
    "read_attachments",
    "simulation_arrays",
    "JsonDecoderFactory",
    "robot_geometry",
    "robot_kinematics",
    "surface_point",
    "detect_events",
]

#: |x − x_d| [m] below which a trajectory scenario counts as having reached its setpoint x_d.
SETPOINT_TOLERANCE = 0.01

#: Event kinds on /twmr/events.
EVENT_KINDS = ("run_start", "push_start", "push_end", "setpoint_reached", "fall", "run_end")

_STATE_DESCRIPTIONS = (
    "wheel position along the surface",
    "wheel velocity",
    "body pitch from upright, rightward positive",
    "body pitch rate",
)
_REFERENCE_FIELDS = REFERENCE_NAMES  # ("x_r", "v_r", "theta_r", "thetadot_r")
_REFERENCE_DESCRIPTIONS = (
    "reference position",
    "reference velocity",
    "reference pitch",
    "reference pitch rate (always 0)",
)

# Foxglove LogLevel values.
_LOG_INFO, _LOG_WARNING = 2, 3


# ============================================================================ JSON schemas
#: The primitive lists of a foxglove.SceneEntity, in the schema's order, and their names.
_PRIMITIVES = {
    "arrows": "Arrow",
    "cubes": "Cube",
    "spheres": "Sphere",
    "cylinders": "Cylinder",
    "lines": "Line",
    "triangles": "Triangle list",
    "texts": "Text",
    "models": "Model",
}


# The foxglove.* schemas are built to the structure of those Foxglove publishes (the foxglove-sdk
# repository's schemas/jsonschema/*.json, also the npm package @foxglove/schemas): the same titles,
# types, properties, bounds and `required` lists (every field of a Foxglove message object is
# required; time and duration objects have none).  tests/test_foxglove.py compares them with the
# published files, descriptions and comments aside, and validates the messages against those files.
def _typed(kind: str, description: str, **keywords) -> dict:
    return {"type": kind, **keywords, "description": description}


def _object(title: str, description: str, properties: dict, well_known: bool = False) -> dict:
    comment = {"$comment": f"Foxglove well-known schema {title}"} if well_known else {}
    return {
        "title": title,
        "description": description,
        **comment,
        "type": "object",
        "properties": properties,
        "required": list(properties),
    }


def _enum(title: str, description: str, names) -> dict:
    options = [{"title": name, "const": i} for i, name in enumerate(names)]
    return {"title": title, "description": description, "oneOf": options}


def _time_schema(description: str, title: str = "time") -> dict:
    sec = {"type": "integer", "minimum": 0} if title == "time" else {"type": "integer"}
    nsec = {"type": "integer", "minimum": 0, "maximum": 999999999}
    return {
        "type": "object",
        "title": title,
        "description": description,
        "properties": {"sec": sec, "nsec": nsec},
    }


def _components(title: str, description: str, axes: str, what: str) -> dict:
    """foxglove.Vector3 / Point3 / Quaternion: a number per axis, "{axis} {what}"."""
    return _object(title, description, {a: _typed("number", f"{a} {what}") for a in axes})


def _vector3_schema(description: str) -> dict:
    return _components("foxglove.Vector3", description, "xyz", "coordinate length")


def _quaternion_schema(description: str) -> dict:
    return _components("foxglove.Quaternion", description, "xyzw", "value")


def _color_schema(description: str) -> dict:
    names = {"r": "Red", "g": "Green", "b": "Blue", "a": "Alpha"}
    values = {k: _typed("number", f"{v} value between 0 and 1") for k, v in names.items()}
    return _object("foxglove.Color", description, values)


def _pose_schema(description: str) -> dict:
    return _object(
        "foxglove.Pose",
        description,
        {
            "position": _vector3_schema("Point denoting position in 3D space"),
            "orientation": _quaternion_schema("Quaternion denoting orientation in 3D space"),
        },
    )


def _array(items: dict, description: str) -> dict:
    return {"type": "array", "items": items, "description": description}


def _frame_transform_schema() -> dict:
    return _object(
        "foxglove.FrameTransform",
        "A transform between two reference frames in 3D space",
        {
            "timestamp": _time_schema("Timestamp of transform"),
            "parent_frame_id": _typed("string", "Name of the parent frame"),
            "child_frame_id": _typed("string", "Name of the child frame"),
            "translation": _vector3_schema("Translation component of the transform"),
            "rotation": _quaternion_schema("Rotation component of the transform"),
        },
        well_known=True,
    )


def _log_schema() -> dict:
    levels = ["UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"]
    return _object(
        "foxglove.Log",
        "A log message",
        {
            "timestamp": _time_schema("Timestamp of log message"),
            "level": _enum("foxglove.LogLevel", "Log level", levels),
            "message": _typed("string", "Log message"),
            "name": _typed("string", "Process or node name"),
            "file": _typed("string", "Filename"),
            "line": _typed("integer", "Line number in the file", minimum=0),
        },
        well_known=True,
    )


def _solid(name: str, description: str, size: str, pose_note: str = "", **extra) -> dict:
    """foxglove.{Cube,Sphere,Cylinder}Primitive: pose, size, ``extra``, color."""
    pose = f"Position of the center of the {name} and orientation of the {name}{pose_note}"
    return _object(
        f"foxglove.{name.capitalize()}Primitive",
        description,
        {
            "pose": _pose_schema(pose),
            "size": _vector3_schema(size),
            **extra,
            "color": _color_schema(f"Color of the {name}"),
        },
    )


def _scene_update_schema() -> dict:
    pose, color, string, boolean = _pose_schema, _color_schema, "string", "boolean"
    arrow = _object(
        "foxglove.ArrowPrimitive",
        "A primitive representing an arrow",
        {
            "pose": pose("Position of the arrow's tail and orientation of the arrow"),
            **{
                f"{part}_{size}": _typed("number", f"{size.capitalize()} of the arrow {part}")
                for part in ("shaft", "head")
                for size in ("length", "diameter")
            },
            "color": color("Color of the arrow"),
        },
    )
    cube = _solid(
        "cube",
        "A primitive representing a cube or rectangular prism",
        "Size of the cube along each axis",
    )
    sphere = _solid(
        "sphere",
        "A primitive representing a sphere or ellipsoid",
        "Size (diameter) of the sphere along each axis",
    )
    cylinder = _solid(
        "cylinder",
        "A primitive representing a cylinder, elliptic cylinder, or truncated cone",
        "Size of the cylinder's bounding box",
        ". The flat face(s) are perpendicular to the z-axis.",
        **{
            f"{end}_scale": _typed(
                "number",
                f"0-1, ratio of the diameter of the cylinder's {end} face ({z} z) to the {end} of "
                "the bounding box",
            )
            for end, z in (("bottom", "min"), ("top", "max"))
        },
    )
    point = _components(
        "foxglove.Point3",
        "A point representing a position in 3D space",
        "xyz",
        "coordinate position",
    )
    indices = _array(
        {"type": "integer", "minimum": 0}, "Indices into the `points` and `colors` attribute arrays"
    )

    def tiled(points: str, whole: str, per: str) -> dict:
        """The points, colors and indices of a line or a triangle list."""
        return {
            "points": _array(point, points),
            "color": color(f"Solid color to use for the whole {whole}"),
            "colors": _array(color("A color in RGBA format"), f"Per-{per} colors"),
            "indices": indices,
        }

    line = _object(
        "foxglove.LinePrimitive",
        "A primitive representing a series of points connected by lines",
        {
            "type": _enum(
                "foxglove.LineType",
                "Drawing primitive to use for lines",
                ["LINE_STRIP", "LINE_LOOP", "LINE_LIST"],
            ),
            "pose": pose("Origin of lines relative to reference frame"),
            "thickness": _typed("number", "Line thickness"),
            "scale_invariant": _typed(boolean, "Whether `thickness` is in screen pixels"),
            **tiled("Points along the line", "line", "point"),
        },
    )
    triangles = _object(
        "foxglove.TriangleListPrimitive",
        "A primitive representing a set of triangles or a surface tiled by triangles",
        {
            "pose": pose("Origin of triangles relative to reference frame"),
            **tiled("Vertices to use for triangles", "shape", "vertex"),
        },
    )
    text = _object(
        "foxglove.TextPrimitive",
        "A primitive representing a text label",
        {
            "pose": pose("Position of the center of the text box and orientation of the text"),
            "billboard": _typed(boolean, "Always face the camera"),
            "font_size": _typed("number", "Font size (height of one line of text)"),
            "scale_invariant": _typed(boolean, "Whether `font_size` is in pixels"),
            "color": color("Color of the text"),
            "text": _typed(string, "Text"),
        },
    )
    model = _object(
        "foxglove.ModelPrimitive",
        "A primitive representing a 3D model file loaded from an external URL or embedded data",
        {
            "pose": pose("Origin of model relative to reference frame"),
            "scale": _vector3_schema("Scale factor to apply to the model along each axis"),
            "color": color("Solid color to use for the whole model if `override_color` is true."),
            "override_color": _typed(boolean, "Use `color` instead of materials"),
            "url": _typed(string, "URL pointing to model file"),
            "media_type": _typed(string, "Media type of embedded model"),
            "data": _typed(string, "Embedded model", contentEncoding="base64"),
        },
    )
    deletion = _object(
        "foxglove.SceneEntityDeletion",
        "Command to remove previously published entities",
        {
            "timestamp": _time_schema("Timestamp of the deletion"),
            "type": _enum(
                "foxglove.SceneEntityDeletionType",
                "Type of deletion action to perform",
                ["MATCHING_ID", "ALL"],
            ),
            "id": _typed(string, "Identifier which must match if `type` is `MATCHING_ID`."),
        },
    )
    key_value = _object(
        "foxglove.KeyValuePair",
        "A key with its associated value",
        {"key": _typed(string, "Key"), "value": _typed(string, "Value")},
    )
    primitives = dict(
        zip(_PRIMITIVES, (arrow, cube, sphere, cylinder, line, triangles, text, model))
    )
    entity = _object(
        "foxglove.SceneEntity",
        "A visual element in a 3D scene",
        {
            "timestamp": _time_schema("Timestamp of the entity"),
            "frame_id": _typed(string, "Frame of reference"),
            "id": _typed(string, "Identifier for the entity"),
            "lifetime": _time_schema(
                "Length of time (relative to `timestamp`) after which the entity "
                "should be automatically removed; zero: until replaced",
                title="duration",
            ),
            "frame_locked": _typed(boolean, "Follow the frame `frame_id` as it moves"),
            "metadata": _array(
                key_value, "Additional user-provided metadata associated with the entity"
            ),
            **{k: _array(s, f"{_PRIMITIVES[k]} primitives") for k, s in primitives.items()},
        },
    )
    return _object(
        "foxglove.SceneUpdate",
        "An update to the entities displayed in a 3D scene",
        {
            "deletions": _array(deletion, "Scene entities to delete"),
            "entities": _array(entity, "Scene entities to add or replace"),
        },
        well_known=True,
    )


def _nullable_number(description: str) -> dict:
    return {"type": ["number", "null"], "description": description + " (null: NaN)"}


def _twmr_schema(title: str, description: str, fields: dict) -> dict:
    props = {
        "timestamp": _time_schema("Sample time t_k as {sec, nsec} (rounded to the nanosecond)"),
        "t": _typed("number", "Sample time t_k [s], the simulation's exact float", minimum=0),
        **fields,
    }
    return {
        "title": title,
        "description": description,
        "type": "object",
        "properties": props,
        "required": list(props),
        "additionalProperties": False,
    }


def _vector(title: str, description: str, names, descriptions) -> dict:
    """twmr.State / twmr.Reference: a nullable number per component of the state vector."""
    fields = {
        n: _nullable_number(f"{d} [{u}]") for n, d, u in zip(names, descriptions, STATE_UNITS)
    }
    return _twmr_schema(title, description, fields)


def _scalar(title: str, description: str, field: str, field_description: str) -> dict:
    return _twmr_schema(title, description, {field: _nullable_number(field_description)})


def _event_schema() -> dict:
    return _twmr_schema(
        "twmr.Event",
        "A discrete event of the run",
        {
            "kind": _typed("string", "event kind", enum=list(EVENT_KINDS)),
            "value": _nullable_number("the event's value, in `unit`"),
            "unit": _typed("string", "unit of `value` ('' if none)"),
            "message": _typed("string", "human-readable description"),
        },
    )


def _sensor_field_schema(array: np.ndarray, name: str) -> dict:
    if array.dtype == np.bool_:
        item = {"type": "boolean"}
    elif np.issubdtype(array.dtype, np.integer):
        item = {"type": "integer"}
    else:
        item = {"type": ["number", "null"]}
    if array.ndim == 1:
        return dict(item, description=f"raw sensor value {name}")
    return {
        "type": "array",
        "items": item,
        "minItems": array.shape[1],
        "maxItems": array.shape[1],
        "description": f"raw sensor values {name} ({array.shape[1]} per sample)",
    }


#: The fixed schemas by name (the sensors schema is built from the arrays present).
SCHEMAS: dict[str, dict] = {
    "twmr.State": _vector(
        "twmr.State",
        "State [x, xdot, theta, thetadot] of the two-wheeled robot",
        STATE_NAMES,
        _STATE_DESCRIPTIONS,
    ),
    "twmr.Reference": _vector(
        "twmr.Reference",
        "Reference [x_r, v_r, theta_r, thetadot_r] the controller used at t_k",
        _REFERENCE_FIELDS,
        _REFERENCE_DESCRIPTIONS,
    ),
    "twmr.Torque": _scalar(
        "twmr.Torque",
        "Motor torque command u_k, held on [t_k, t_{k+1})",
        "torque",
        "motor torque, + on the wheels, - on the body [N*m]",
    ),
    "twmr.Push": _scalar(
        "twmr.Push",
        "Horizontal push force at the body's COM",
        "force",
        "push force, rightward positive [N]",
    ),
    "twmr.Event": _event_schema(),
    "foxglove.Log": _log_schema(),
    "foxglove.FrameTransform": _frame_transform_schema(),
    "foxglove.SceneUpdate": _scene_update_schema(),
}

#: topic → schema name, in the order the channels are registered.
CHANNELS: dict[str, str] = {
    "/twmr/state": "twmr.State",
    "/twmr/estimate": "twmr.State",
    "/twmr/reference": "twmr.Reference",
    "/twmr/torque": "twmr.Torque",
    "/twmr/push": "twmr.Push",
    "/twmr/sensors": "twmr.Sensors",
    "/twmr/events": "twmr.Event",
    "/twmr/log": "foxglove.Log",
    "/tf": "foxglove.FrameTransform",
    "/scene": "foxglove.SceneUpdate",
}

#: The Foxglove layout shipped with the package (package data): a 3D panel on /scene and /tf, plots
#: of x, θ, u and the reference, the estimate against the truth, the event log.
LAYOUT_PATH = Path(__file__).with_name("foxglove_layout.json")


# ========================================================================= robot geometry and poses
def robot_geometry(params) -> dict:
    """Sizes [m] of the simple robot model drawn in Foxglove and Meshcat, set by the wheel radius r
    and the COM distance l of ``params``: ``wheel_radius``, ``wheel_width``, ``wheel_offset`` (|y|
    of each wheel's centre), ``body_size`` (x, y, z) and ``body_center_height`` (above the axle,
    = l)."""
    r, l = float(params.wheel_radius), float(params.com_distance)
    body = (0.3 * r + 0.03, 0.16, 2.0 * l)
    wheel_width = 0.03
    return {
        "wheel_radius": r,
        "wheel_width": wheel_width,
        "wheel_offset": body[1] / 2 + wheel_width / 2 + 0.005,
        "body_size": body,
        "body_center_height": l,
    }


def robot_kinematics(x, theta, *, wheel_radius: float, slope: float = 0.0):
    """Poses of the robot's frames from the wheel position x [m] along the surface and the pitch θ
    [rad] (rightward positive), for the wheel radius r [m] on the slope φ [rad] (rising to the right
    for φ > 0).

    Returns ``(axle, pitch, wheel_angle)``: the position (N, 3) [m] of the axle (frame
    ``base_link``) in ``world`` (x along the surface, r above it along its normal); the rotation of
    ``base_link`` about +y [rad] (= θ, from the vertical); the rotation of ``wheel`` relative to
    ``base_link`` about +y [rad], x/r − θ (the wheel turns x/r in the world when rolling without
    slip; relative to the body this is the motor's angle).
    """
    x = np.asarray(x, dtype=float)
    theta = np.asarray(theta, dtype=float)
    r = float(wheel_radius)
    c, s = math.cos(slope), math.sin(slope)
    axle = np.stack([x * c - r * s, np.zeros_like(x), x * s + r * c], axis=-1)
    return axle, theta.copy(), x / r - theta


def surface_point(x, slope: float = 0.0) -> np.ndarray:
    """The point of the surface at arc length x [m] (slope φ [rad]) in ``world``: (N, 3) [m]."""
    x = np.asarray(x, dtype=float)
    return np.stack([x * math.cos(slope), np.zeros_like(x), x * math.sin(slope)], axis=-1)


def _quaternion_y(angle: float) -> dict:
    """A rotation about +y as a Foxglove quaternion."""
    half = 0.5 * angle
    return {"x": 0.0, "y": math.sin(half), "z": 0.0, "w": math.cos(half)}


# ============================================================================ events
def detect_events(result) -> list[dict]:
    """The discrete events of a run (a SimulationResult), sorted by time.

    Each is a dict with ``t`` [s], ``kind`` (one of :data:`EVENT_KINDS`), ``value`` (float or NaN),
    ``unit``, ``level`` (Foxglove LogLevel) and ``message``.  ``setpoint_reached`` is the first
    sample with |x − x_d| < :data:`SETPOINT_TOLERANCE` in a trajectory scenario; push events are
    kept only if they fall within the logged time span (a run that fell earlier has none after its
    fall).
    """
    t = np.asarray(result.t, dtype=float)
    t0, t1 = float(t[0]), float(t[-1])
    scenario = result.scenario
    events = []

    def add(at, kind, message, value=math.nan, unit="", level=_LOG_INFO):
        events.append(dict(t=at, kind=kind, value=value, unit=unit, level=level, message=message))

    add(t0, "run_start", f"run start: scenario '{scenario.name}'")
    push = scenario.push
    if push is not None:
        start, end = float(push.start), float(push.start + push.duration)
        force = float(push.force)
        if t0 <= start <= t1:
            add(start, "push_start", f"push start: {force:g} N for {push.duration:g} s", force, "N")
        if t0 <= end <= t1:
            add(end, "push_end", f"push end: {force:g} N", force, "N")
    if isinstance(scenario.reference, TrajectoryParams):
        setpoint = float(scenario.reference.setpoint)
        x = np.asarray(result.state, dtype=float)[:, 0]
        near = np.flatnonzero(np.abs(x - setpoint) < SETPOINT_TOLERANCE)
        if near.size:
            k = int(near[0])
            message = (
                f"setpoint reached: |x - x_d| < {SETPOINT_TOLERANCE:g} m (x_d = {setpoint:g} m)"
            )
            add(float(t[k]), "setpoint_reached", message, float(result.state[k, 0]), "m")
    if result.fell_at is not None:
        message = f"fell: |theta| passed {scenario.fall_angle_deg:g} deg"
        limit = math.radians(scenario.fall_angle_deg)
        add(float(result.fell_at), "fall", message, limit, "rad", _LOG_WARNING)
    level = _LOG_WARNING if result.status != "completed" else _LOG_INFO
    add(max(t1, float(result.fell_at or t1)), "run_end", f"run end: {result.status}", level=level)
    order = {k: i for i, k in enumerate(EVENT_KINDS)}
    return sorted(events, key=lambda e: (e["t"], order[e["kind"]]))


# ============================================================================ writing
def _version(package: str) -> str:
    try:
        return _importlib_metadata.version(package)
    except _importlib_metadata.PackageNotFoundError:
        return "unknown"


def _num(value, where: str):
    """A JSON number from a float: NaN → null; ±inf refused."""
    v = float(value)
    if math.isnan(v):
        return None
    if math.isinf(v):
        raise ValueError(f"{where}: {v} cannot be logged (JSON has no infinity)")
    return v


def _stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _dumps(message: dict) -> bytes:
    return json.dumps(message, allow_nan=False, separators=(",", ":")).encode()


def _as_series(result) -> dict:
    """Checked float arrays of a result."""
    t = np.asarray(result.t, dtype=float)
    n = t.shape[0] if t.ndim == 1 else -1
    if t.ndim != 1 or n < 1:
        raise ValueError(f"result.t must be a non-empty 1-D array, got shape {np.shape(result.t)}")
    if not np.all(np.isfinite(t)) or t.min() < 0:
        raise ValueError("result.t must be finite and non-negative (MCAP timestamps are unsigned)")
    out = {"t": t}
    for name, shape in (
        ("state", (n, 4)),
        ("reference", (n, 4)),
        ("measured", (n, 4)),
        ("torque", (n,)),
        ("push", (n,)),
    ):
        a = np.asarray(getattr(result, name), dtype=float)
        if a.shape != shape:
            raise ValueError(f"result.{name} has shape {a.shape}, expected {shape}")
        out[name] = a
    return out


def _sensor_arrays(result, n: int) -> tuple[np.ndarray | None, dict]:
    """(time base or None for result.t, {name: array}) of result.extras['sensors'], if any."""
    sensors = (result.extras or {}).get("sensors")
    if not sensors:
        return None, {}
    arrays = {k: np.asarray(v) for k, v in sensors.items() if v is not None}
    t = arrays.pop("t", None)
    if t is not None:
        t = np.asarray(t, dtype=float)
        if t.ndim != 1 or (t.size and (not np.all(np.isfinite(t)) or t.min() < 0)):
            raise ValueError(
                "extras['sensors']['t'] must be a 1-D array of finite, non-negative times"
            )
    m = n if t is None else t.shape[0]
    for k, a in arrays.items():
        if a.ndim not in (1, 2) or a.shape[0] != m:
            raise ValueError(
                f"extras['sensors'][{k!r}] has shape {a.shape}; expected ({m},) or ({m}, k)"
            )
        if a.dtype.kind not in "biuf":
            raise ValueError(
                f"extras['sensors'][{k!r}] has dtype {a.dtype}; expected numbers or booleans"
            )
    return t, arrays


def _sensor_value(a: np.ndarray, k: int, where: str):
    v = a[k]
    if a.dtype == np.bool_:
        return bool(v) if a.ndim == 1 else [bool(e) for e in v]
    if np.issubdtype(a.dtype, np.integer):
        return int(v) if a.ndim == 1 else [int(e) for e in v]
    return _num(v, where) if a.ndim == 1 else [_num(e, where) for e in v]


def _scene_update(result, stamp: dict) -> dict:
    geom = robot_geometry(result.scenario.plant.params)
    r, w, off = geom["wheel_radius"], geom["wheel_width"], geom["wheel_offset"]
    bx, by, bz = geom["body_size"]
    identity = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
    axis_y = {"x": math.sqrt(0.5), "y": 0.0, "z": 0.0, "w": math.sqrt(0.5)}  # cylinder z axis → y

    def pose(x=0.0, y=0.0, z=0.0, q=identity):
        return {"position": {"x": x, "y": y, "z": z}, "orientation": dict(q)}

    def entity(eid, frame, **primitives):
        out = {"timestamp": stamp, "frame_id": frame, "id": eid, "lifetime": {"sec": 0, "nsec": 0}}
        out.update(frame_locked=True, metadata=[])
        return out | {k: list(primitives.get(k, ())) for k in _PRIMITIVES}

    blue, dark, orange = (
        {"r": 0.2, "g": 0.4, "b": 0.8, "a": 0.9},
        {"r": 0.15, "g": 0.15, "b": 0.15, "a": 1.0},
        {"r": 1.0, "g": 0.55, "b": 0.0, "a": 1.0},
    )
    body = entity(
        "body",
        "base_link",
        cubes=[
            {
                "pose": pose(z=geom["body_center_height"]),
                "size": {"x": bx, "y": by, "z": bz},
                "color": blue,
            }
        ],
    )
    wheels = entity(
        "wheels",
        "wheel",
        cylinders=[
            {
                "pose": pose(y=s * off, q=axis_y),
                "size": {"x": 2 * r, "y": 2 * r, "z": w},
                "bottom_scale": 1.0,
                "top_scale": 1.0,
                "color": dark,
            }
            for s in (1, -1)
        ],
        cubes=[
            {
                "pose": pose(y=s * (off + w / 2 + 0.001)),
                "size": {"x": 0.012, "y": 0.002, "z": 1.8 * r},
                "color": orange,
            }
            for s in (1, -1)
        ],
    )  # a spoke on each wheel shows its rotation
    x = np.asarray(result.state, dtype=float)[:, 0]
    finite = x[np.isfinite(x)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 0.0)
    length, mid, thick = hi - lo + 1.0, 0.5 * (lo + hi), 0.01
    phi = result.scenario.slope
    c, s = math.cos(phi), math.sin(phi)
    ground = entity(
        "ground",
        "world",
        cubes=[
            {
                "pose": pose(
                    mid * c + 0.5 * thick * s, 0.0, mid * s - 0.5 * thick * c, _quaternion_y(-phi)
                ),
                "size": {"x": length, "y": 0.6, "z": thick},
                "color": {"r": 0.75, "g": 0.75, "b": 0.72, "a": 1.0},
            }
        ],
    )
    pole = entity(
        "reference",
        "reference",
        cubes=[
            {
                "pose": pose(z=0.2),
                "size": {"x": 0.006, "y": 0.006, "z": 0.4},
                "color": {"r": 0.1, "g": 0.7, "b": 0.2, "a": 0.6},
            }
        ],
    )
    return {"deletions": [], "entities": [ground, body, wheels, pole]}


def write_mcap(path, result, *, profile: str = "nominal") -> Path:
    """Write a run (a SimulationResult) as an MCAP log (JSON messages, jsonschema schemas, zstd
    chunks) at ``path`` (its directory must exist), atomically: an existing file is replaced only
    once the new log is complete.  Returns ``path``.

    ``result.extras["sensors"]``, a dict of arrays sampled at ``result.t`` (or at its own ``"t"``
    entry) such as ``encoder_counts`` (N,), ``accel_codes`` (N, 2), ``gyro_code`` (N,), goes to
    the channel "/twmr/sensors" when present; a missing dict or entry is skipped.  ``profile``
    (the model profile the run used) and the scenario's sensor-noise seed (``result.scenario.seed``,
    the one home of the run's seed) go to the metadata.  A ValueError: arrays of the wrong shape, a
    negative or non-finite time, or an infinite value (NaN is logged as ``null``).  Stale temporary
    files of crashed writers in the directory are removed (:mod:`twmr_drake.files`).
    """
    path = Path(path)
    series = _as_series(result)
    t = series["t"]
    n = t.shape[0]
    t_ns = [int(round(v * 1e9)) for v in t.tolist()]
    sensor_t, sensors = _sensor_arrays(result, n)
    scenario = result.scenario
    params = scenario.plant.params

    # ---------------------------------------------------- messages, as (log_time, topic, payload)
    records: list[tuple[int, str, dict]] = []

    def sampled(topic, fields, rows):
        for k, row in enumerate(rows):
            msg = {"timestamp": _stamp(t_ns[k]), "t": float(t[k])}
            msg.update({f: _num(v, f"{topic}.{f}") for f, v in zip(fields, row)})
            records.append((t_ns[k], topic, msg))

    for topic, fields, name in (
        ("/twmr/state", STATE_NAMES, "state"),
        ("/twmr/estimate", STATE_NAMES, "measured"),
        ("/twmr/reference", _REFERENCE_FIELDS, "reference"),
        ("/twmr/torque", ("torque",), "torque"),
        ("/twmr/push", ("force",), "push"),
    ):
        sampled(topic, fields, series[name].reshape(n, -1).tolist())

    sensor_schema = None
    if sensors:
        st = t if sensor_t is None else sensor_t
        st_ns = t_ns if sensor_t is None else [int(round(v * 1e9)) for v in st.tolist()]
        for k in range(st.shape[0]):
            msg = {"timestamp": _stamp(st_ns[k]), "t": float(st[k])}
            msg.update(
                {name: _sensor_value(a, k, f"/twmr/sensors.{name}") for name, a in sensors.items()}
            )
            records.append((st_ns[k], "/twmr/sensors", msg))
        sensor_schema = _twmr_schema(
            "twmr.Sensors",
            "Raw sensor readings (encoder counts, ADC codes)",
            {name: _sensor_field_schema(a, name) for name, a in sensors.items()},
        )

    for ev in detect_events(result):
        ns = int(round(ev["t"] * 1e9))
        event = {k: ev[k] for k in ("t", "kind", "value", "unit", "message")}
        event["value"] = _num(ev["value"], "/twmr/events.value")
        records.append((ns, "/twmr/events", {"timestamp": _stamp(ns), **event}))
        log = {"level": ev["level"], "message": f"t = {ev['t']:.3f} s: {ev['message']}"}
        log.update(name="twmr_drake", file="", line=0)
        records.append((ns, "/twmr/log", {"timestamp": _stamp(ns), **log}))

    axle, pitch, wheel = robot_kinematics(
        series["state"][:, 0],
        series["state"][:, 2],
        wheel_radius=params.wheel_radius,
        slope=scenario.slope,
    )
    ref_pos = surface_point(series["reference"][:, 0], scenario.slope)
    zero = np.zeros(3)
    for k in range(n):
        for parent, child, translation, angle in (
            ("world", "base_link", axle[k], float(pitch[k])),
            ("base_link", "wheel", zero, float(wheel[k])),
            ("world", "reference", ref_pos[k], 0.0),
        ):
            if np.all(np.isfinite(translation)) and math.isfinite(angle):
                transform = {
                    "timestamp": _stamp(t_ns[k]),
                    "parent_frame_id": parent,
                    "child_frame_id": child,
                    "translation": dict(zip("xyz", translation.tolist())),
                    "rotation": _quaternion_y(angle),
                }
                records.append((t_ns[k], "/tf", transform))
    records.append((t_ns[0], "/scene", _scene_update(result, _stamp(t_ns[0]))))
    records.sort(key=lambda rec: rec[0])  # stable: each channel keeps its sample order

    # --------------------------------------------------------------- metadata
    run = {
        "twmr_drake_version": str(__version__),
        "drake_version": _version("drake"),
        "mcap_version": _version("mcap"),
        "numpy_version": np.__version__,
        "python_version": platform.python_version(),
        "seed": str(int(scenario.seed)),
        "profile": str(profile),
        "status": str(result.status),
        "fell_at": "" if result.fell_at is None else repr(float(result.fell_at)),
        "scenario": str(scenario.name),
        "duration": repr(float(scenario.duration)),
        "controller_period": repr(float(scenario.controller_period)),
        "samples": str(n),
        "wall_time": repr(float(getattr(result, "wall_time", math.nan))),
    }
    metrics = {
        str(k): (
            repr(float(v))
            if isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)
            else json.dumps(v, default=str)
        )
        for k, v in (getattr(result, "metrics", None) or {}).items()
    }

    # --------------------------------------------------------------- write
    with atomic_output(path) as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="", library=f"twmr_drake {__version__} (mcap {_version('mcap')})")
        schema_ids: dict[str, int] = {}
        channel_ids: dict[str, int] = {}
        for topic, name in CHANNELS.items():
            schema = sensor_schema if name == "twmr.Sensors" else SCHEMAS[name]
            if schema is None:
                continue
            if name not in schema_ids:
                schema_ids[name] = writer.register_schema(
                    name=name, encoding=SchemaEncoding.JSONSchema, data=json.dumps(schema).encode()
                )
            channel_ids[topic] = writer.register_channel(
                topic=topic, message_encoding=MessageEncoding.JSON, schema_id=schema_ids[name]
            )
        sequence = dict.fromkeys(channel_ids, 0)
        for ns, topic, msg in records:
            writer.add_message(
                channel_id=channel_ids[topic],
                log_time=ns,
                publish_time=ns,
                sequence=sequence[topic],
                data=_dumps(msg),
            )
            sequence[topic] += 1
        writer.add_attachment(
            create_time=0,
            log_time=t_ns[0],
            name="scenario.yaml",
            media_type="application/yaml",
            data=dump_scenario(scenario).encode(),
        )
        writer.add_metadata(name="run", data=run)
        if metrics:
            writer.add_metadata(name="metrics", data=metrics)
        writer.finish()
    return path


# ============================================================================ reading
class JsonDecoderFactory(DecoderFactory):
    """An mcap ``DecoderFactory`` for JSON messages (mcap ships none): bytes → ``json.loads``."""

    def decoder_for(self, message_encoding: str, schema) -> Callable[[bytes], Any] | None:
        """``json.loads`` for the ``json`` message encoding, else None."""
        return json.loads if message_encoding == "json" else None


_MAGIC = b"\x89MCAP0\r\n"  # the 8 bytes at the start and at the end of every MCAP file
_MISSING = object()


class _Leaf(NamedTuple):
    """What read_mcap accepts for one flattened field: a JSON kind ("number", "integer", "boolean",
    "string", "array", "object" or "any"), whether null is allowed, the kind of an array's items
    (or None), whether they may be null, and the allowed values of an enumeration (or None)."""

    kind: str
    nullable: bool = False
    item: str | None = None
    item_nullable: bool = False
    choices: frozenset | None = None


_KINDS = ("integer", "number", "boolean", "string", "array", "object")


def _leaf(schema: dict) -> _Leaf:
    if "oneOf" in schema and all(isinstance(o.get("const"), int) for o in schema["oneOf"]):
        return _Leaf("integer", choices=frozenset(o["const"] for o in schema["oneOf"]))
    types = schema.get("type")
    types = types if isinstance(types, list) else [types]
    kind = next((k for k in _KINDS if k in types), "any")
    if kind != "array":
        return _Leaf(kind, "null" in types)
    item = _leaf(schema.get("items", {}))
    scalar = item.kind in ("integer", "number", "boolean")
    return _Leaf("array", "null" in types, item.kind if scalar else None, item.nullable)


def _leaves(schema: dict, prefix: str = "") -> dict[str, _Leaf]:
    """Flattened field name → :class:`_Leaf` of a schema's object properties (nested names joined
    by '.')."""
    out = {}
    for key, sub in schema.get("properties", {}).items():
        name = f"{prefix}{key}"
        if sub.get("type") == "object" and "properties" in sub:
            out.update(_leaves(sub, name + "."))
        else:
            out[name] = _leaf(sub)
    return out


def _get(message: dict, dotted: str):
    value: Any = message
    for part in dotted.split("."):
        if not isinstance(value, dict) or part not in value:
            return _MISSING
        value = value[part]
    return value


def _is(value, kind: str) -> bool:
    """Whether a decoded JSON value is of a JSON Schema kind (an integer-valued float counts as an
    integer, as JSON Schema has it; a boolean is not a number)."""
    if kind == "number":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if kind == "integer":
        return (isinstance(value, int) and not isinstance(value, bool)) or (
            isinstance(value, float) and value.is_integer()
        )
    kinds = {"boolean": bool, "string": str, "array": list, "object": dict}
    return kind == "any" or isinstance(value, kinds[kind])


def _json_kind(value) -> str:
    if value is None:
        return "null"
    for kind in ("boolean", "integer", "number", "string", "array", "object"):
        if _is(value, kind):
            return kind
    return type(value).__name__


def _check(value, leaf: _Leaf) -> str | None:
    """Why a field's value does not fit its leaf (None if it does)."""
    if value is _MISSING:
        return "is missing"
    if value is None:
        return None if leaf.nullable else f"is null, expected {leaf.kind}"
    if not _is(value, leaf.kind):
        return f"is {_json_kind(value)} {json.dumps(value)[:40]}, expected {leaf.kind}"
    if leaf.choices is not None and value not in leaf.choices:
        return f"is {value!r}, not one of {sorted(leaf.choices)}"
    if leaf.item is not None:
        for i, e in enumerate(value):
            if e is None and leaf.item_nullable:
                continue
            if e is None or not _is(e, leaf.item):
                return f"item {i} is {_json_kind(e)}, expected {leaf.item}"
    return None


_DTYPES = {"integer": np.int64, "boolean": bool, "string": str}


def _column(values: list, leaf: _Leaf) -> np.ndarray:
    """One field's values (checked by :func:`_check`) as an array."""
    if leaf.kind == "number":
        return np.array([math.nan if v is None else v for v in values], dtype=float)
    if leaf.kind in _DTYPES and None not in values:
        return np.array(values, dtype=_DTYPES[leaf.kind])
    if leaf.item is not None and None not in values and len({len(v) for v in values}) == 1:
        if leaf.item == "number":
            return np.array(
                [[math.nan if e is None else e for e in v] for v in values], dtype=float
            ).reshape(len(values), -1)
        if not leaf.item_nullable:
            dtype = _DTYPES[leaf.item]
            return np.array(values, dtype=dtype).reshape(len(values), -1)
    out = np.empty(len(values), dtype=object)
    out[:] = values
    return out


def _reject_constant(name: str):
    raise ValueError(f"{name} is not JSON")  # json.loads would otherwise accept NaN and Infinity


def _check_file(path: Path) -> None:
    """A LogReadError unless ``path`` is a regular file that starts and ends with the MCAP magic."""
    try:
        size = path.stat().st_size
        if not path.is_file():
            raise LogReadError(f"cannot read MCAP log {path}: not a regular file")
        with open(path, "rb") as f:
            head = f.read(len(_MAGIC))
            f.seek(max(size - len(_MAGIC), 0))
            tail = f.read(len(_MAGIC))
    except OSError as err:
        raise LogReadError(f"cannot read MCAP log {path}: {err.strerror or err}") from None
    if size == 0:
        raise LogReadError(f"cannot read MCAP log {path}: the file is empty, not an MCAP file")
    if head != _MAGIC:
        raise LogReadError(
            f"cannot read MCAP log {path}: not an MCAP file (it does not start with the MCAP magic)"
        )
    if size < 2 * len(_MAGIC) or tail != _MAGIC:
        raise LogReadError(
            f"cannot read MCAP log {path}: truncated ({size} bytes, no MCAP end magic; "
            "was the writer interrupted?)"
        )


def _damaged(path: Path, err: Exception) -> LogReadError:
    detail = str(err).splitlines()[0] if str(err) else ""
    what = type(err).__name__ + (f": {detail}" if detail else "")
    return LogReadError(f"cannot read MCAP log {path}: damaged MCAP data ({what})")


def _guarded(path: Path, records: Iterator) -> Iterator:
    """The records of an mcap reader iterator; whatever the reader raises on damaged data (mcap's
    errors, zstd or lz4 errors, OSError, struct errors — no one base class) becomes a LogReadError
    naming the file.  Only the reader's own calls are guarded, so bugs elsewhere stay visible."""
    while True:
        try:
            record = next(records)
        except StopIteration:
            return
        except Exception as err:  # noqa: BLE001 - see the docstring
            raise _damaged(path, err) from err
        yield record


@contextlib.contextmanager
def _reader(path) -> Iterator[Any]:
    """A checked (:func:`_check_file`) MCAP reader over ``path`` with CRC validation."""
    path = Path(path)
    _check_file(path)
    with open(path, "rb") as f:
        try:
            reader = make_reader(f, validate_crcs=True)
        except Exception as err:  # noqa: BLE001 - as in _guarded
            raise _damaged(path, err) from err
        yield reader


def _channel_leaves(path: Path, channel, schema) -> dict[str, _Leaf]:
    """The leaves of a channel's schema; a LogReadError for an encoding read_mcap does not know."""
    where = f"cannot read MCAP log {path}: channel {channel.topic}"
    if channel.message_encoding != MessageEncoding.JSON:
        raise LogReadError(
            f"{where} has message encoding {channel.message_encoding!r}; only 'json' is read"
        )
    if schema is None:
        raise LogReadError(f"{where} has no schema; a JSON schema is needed to read it")
    if schema.encoding != SchemaEncoding.JSONSchema:
        raise LogReadError(
            f"{where}: unknown schema encoding {schema.encoding!r} of schema {schema.name!r}; "
            "only 'jsonschema' is read"
        )
    try:
        data = json.loads(schema.data, parse_constant=_reject_constant)
    except ValueError as err:
        raise LogReadError(f"{where}: schema {schema.name!r} is not valid JSON ({err})") from None
    if not isinstance(data, dict):
        raise LogReadError(f"{where}: schema {schema.name!r} is not a JSON object")
    return _leaves(data)


def read_mcap(path) -> dict[str, dict[str, np.ndarray]]:
    """Read an MCAP log written by :func:`write_mcap` back into numpy arrays, channel by channel.

    Returns ``{topic: {field: array}}`` for every channel of the file (also those without messages,
    with empty arrays).  Each channel has ``log_time`` (int64 [ns]) and its message fields, nested
    objects flattened with dots (``timestamp.sec``, ``translation.x``, ``rotation.w``); the schema's
    types decide the dtype: ``number`` → float64 (``null``, where the schema allows it, → NaN),
    ``integer`` → int64, ``string`` → str, arrays of numbers → 2-D arrays, anything else
    (SceneUpdate entities) → object arrays of the decoded JSON.  Messages are in file order, which
    is time order.

    Every message is checked against its channel's schema: each property (also those the schema
    does not list as required) must be present and of the schema's type.  Anything else raises a
    :class:`~twmr_drake.errors.LogReadError` (the only error raised) whose one line names the file
    and what is wrong: not a readable file, not an MCAP file, truncated, damaged data, an encoding
    other than JSON messages with JSON schemas, a message that is not a JSON object, a missing field
    or a field of the wrong type (so a malformed message never comes back as NaN).
    """
    path = Path(path)
    leaves: dict[str, dict[str, _Leaf]] = {}  # topic → field → leaf
    columns: dict[str, dict[str, list]] = {}  # topic → "log_time" and field → values

    def add_channel(channel, schema) -> None:
        leaves[channel.topic] = _channel_leaves(path, channel, schema)
        columns[channel.topic] = {name: [] for name in ("log_time", *leaves[channel.topic])}

    with _reader(path) as reader:
        summary = next(_guarded(path, _summary(reader)))
        if summary is not None:
            for channel in summary.channels.values():
                add_channel(channel, summary.schemas.get(channel.schema_id))
        counts: dict[str, int] = {}
        for schema, channel, message in _guarded(path, reader.iter_messages(log_time_order=False)):
            topic = channel.topic
            if topic not in leaves:
                add_channel(channel, schema)
            k = counts[topic] = counts.get(topic, -1) + 1
            where = f"cannot read MCAP log {path}: message {k} on {topic}"
            try:
                decoded = json.loads(message.data, parse_constant=_reject_constant)
            except (ValueError, UnicodeDecodeError) as err:
                raise LogReadError(f"{where} is not valid JSON ({err})") from None
            if not isinstance(decoded, dict):
                raise LogReadError(f"{where} is {_json_kind(decoded)}, not a JSON object")
            cols = columns[topic]
            cols["log_time"].append(message.log_time)
            for name, leaf in leaves[topic].items():
                value = _get(decoded, name)
                problem = _check(value, leaf)
                if problem is not None:
                    raise LogReadError(f"{where}: field {name!r} {problem}")
                cols[name].append(value)
    return {
        topic: {
            name: np.array(values, dtype=np.int64)
            if name == "log_time"
            else _column(values, leaves[topic][name])
            for name, values in cols.items()
        }
        for topic, cols in columns.items()
    }


def _summary(reader) -> Iterator:
    """The reader's summary (None when the file has none), as an iterator for :func:`_guarded`."""
    yield reader.get_summary()


def read_metadata(path) -> dict[str, dict[str, str]]:
    """The metadata records of an MCAP file, ``{name: {key: value}}`` (e.g. ``["run"]["seed"]``);
    a damaged file raises :class:`~twmr_drake.errors.LogReadError` as in :func:`read_mcap`."""
    path = Path(path)
    with _reader(path) as reader:
        return {m.name: dict(m.metadata) for m in _guarded(path, reader.iter_metadata())}


def read_attachments(path) -> dict[str, tuple[str, bytes]]:
    """The attachments of an MCAP file, ``{name: (media_type, data)}``, e.g.
    ``["scenario.yaml"]``; a damaged file raises :class:`~twmr_drake.errors.LogReadError`."""
    path = Path(path)
    with _reader(path) as reader:
        return {
            a.name: (a.media_type, bytes(a.data)) for a in _guarded(path, reader.iter_attachments())
        }


def simulation_arrays(log: dict) -> dict[str, np.ndarray]:
    """The arrays of :meth:`SimulationResult.arrays` from a :func:`read_mcap` dict, bit for bit:
    ``t`` (N,), ``state`` (N, 4), ``reference`` (N, 4), ``torque`` (N,), ``measured`` (N, 4),
    ``push`` (N,), and ``sensors`` (a dict of arrays, with its own ``t``; integer codes as int64)
    when the log has them."""
    needed = ("/twmr/state", "/twmr/estimate", "/twmr/reference", "/twmr/torque", "/twmr/push")
    missing = [topic for topic in needed if topic not in log]
    if missing:
        raise LogReadError(f"not a twmr_drake log: channel(s) {', '.join(missing)} missing")
    state, estimate, ref = log["/twmr/state"], log["/twmr/estimate"], log["/twmr/reference"]
    t = state["t"]
    for topic in needed[1:]:
        if not np.array_equal(log[topic]["t"], t):
            raise LogReadError(f"{topic} is not sampled at the times of /twmr/state")
    out = {
        "t": t,
        "state": np.stack([state[f] for f in STATE_NAMES], axis=1).reshape(-1, 4),
        "reference": np.stack([ref[f] for f in _REFERENCE_FIELDS], axis=1).reshape(-1, 4),
        "torque": log["/twmr/torque"]["torque"],
        "measured": np.stack([estimate[f] for f in STATE_NAMES], axis=1).reshape(-1, 4),
        "push": log["/twmr/push"]["force"],
    }
    if "/twmr/sensors" in log:
        sensors = log["/twmr/sensors"]
        out["sensors"] = {
            k: v
            for k, v in sensors.items()
            if k not in ("log_time", "timestamp.sec", "timestamp.nsec")
        }
    return out
