"""A Meshcat animation of a run, saved as one self-contained HTML file.

:func:`write_animation_html` draws the robot with Meshcat primitives — a body box, two wheel
cylinders with a spoke each so that their rotation shows, the ground along the slope and a green
pole at the reference position x_r — records their poses in a
:class:`~pydrake.geometry.MeshcatAnimation` (one keyframe per frame at ``fps``, the result linearly
interpolated at the frame times) and writes ``meshcat.StaticHtml()``: the viewer, the scene and the
animation in a single file (about 2.3 MB, most of it the viewer's JavaScript) that any browser plays
without a server.

The scene tree (z up, x rightward, the axle along y; the kinematics of :mod:`twmr_drake.io.mcap`)::

    /twmr/ground                   static box along the surface
    /twmr/base                     axle: translation on the surface, rotation θ about +y  (animated)
    /twmr/base/body                box, centre l above the axle
    /twmr/base/wheel               rotation x/r − θ about +y relative to the body         (animated)
    /twmr/base/wheel/{left,right}  cylinders;  /twmr/base/wheel/spoke_{left,right}: boxes
    /twmr/reference                pole at x_r                                            (animated)

Meshcat is bound to ``localhost`` only (``MeshcatParams()`` would listen on all interfaces).

``twmr-drake animate NAME [--out DIR]`` (:mod:`twmr_drake.cli.animate`) simulates the built-in
scenario NAME and writes ``DIR/NAME.html``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pydrake.geometry import Box, Cylinder, Meshcat, MeshcatAnimation, MeshcatParams, Rgba
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from twmr_drake.files import atomic_output
from twmr_drake.io.mcap import robot_geometry, robot_kinematics, surface_point

__all__ = [
    "DEFAULT_FPS",
    "ANIMATED_PATHS",
    "make_meshcat",
    "animation_frames",
    "write_animation_html",
]

#: Frames per second of the recording.
DEFAULT_FPS = 30.0

#: The Meshcat paths whose transforms are animated.
ANIMATED_PATHS = ("/twmr/base", "/twmr/base/wheel", "/twmr/reference")


def make_meshcat():
    """A ``pydrake.geometry.Meshcat`` server listening on localhost only (first free port from
    7000)."""
    return Meshcat(MeshcatParams(host="localhost"))


def animation_frames(result, fps: float = DEFAULT_FPS) -> dict:
    """The frame times and robot poses of the animation of a SimulationResult at ``fps`` > 0
    frames per second: ``time`` (K,) [s] (frame k at ``t[0] + k/fps``, up to the last sample),
    ``axle`` (K, 3) [m], ``pitch`` (K,) [rad], ``wheel_angle`` (K,) [rad] relative to the body,
    ``reference`` (K, 3) [m] (the foot of the reference pole), with the state linearly interpolated
    at the frame times.  Samples with a non-finite x or θ are dropped before interpolating.
    """
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    t = np.asarray(result.t, dtype=float)
    state = np.asarray(result.state, dtype=float)
    if t.ndim != 1 or t.size == 0 or state.shape != (t.size, 4):
        raise ValueError(
            f"result.t {t.shape} and result.state {state.shape} must be (N,) and (N, 4), N > 0"
        )
    ok = np.isfinite(t) & np.isfinite(state[:, 0]) & np.isfinite(state[:, 2])
    if not ok.any():
        raise ValueError("result.state has no finite sample to animate")
    t, state = t[ok], state[ok]
    x_r = np.asarray(result.reference, dtype=float)[ok, 0]
    x_r = np.where(np.isfinite(x_r), x_r, state[:, 0])
    count = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    times = t[0] + np.arange(count) / fps
    x = np.interp(times, t, state[:, 0])
    theta = np.interp(times, t, state[:, 2])
    params = result.scenario.plant.params
    slope = result.scenario.slope
    axle, pitch, wheel = robot_kinematics(x, theta, wheel_radius=params.wheel_radius, slope=slope)
    ref = surface_point(np.interp(times, t, x_r), slope)
    return {"time": times, "axle": axle, "pitch": pitch, "wheel_angle": wheel, "reference": ref}


def _scene(meshcat, result):
    """Draw the static geometry; returns the ground's centre for the camera."""
    geom = robot_geometry(result.scenario.plant.params)
    r, w, off = geom["wheel_radius"], geom["wheel_width"], geom["wheel_offset"]
    meshcat.Delete("/twmr")
    meshcat.SetObject("/twmr/base/body", Box(*geom["body_size"]), Rgba(0.2, 0.4, 0.8, 0.9))
    meshcat.SetTransform("/twmr/base/body", RigidTransform([0.0, 0.0, geom["body_center_height"]]))
    to_y = RotationMatrix.MakeXRotation(math.pi / 2)  # the cylinder's z axis along the axle
    for side, sign in (("left", 1.0), ("right", -1.0)):
        meshcat.SetObject(f"/twmr/base/wheel/{side}", Cylinder(r, w), Rgba(0.15, 0.15, 0.15, 1.0))
        meshcat.SetTransform(
            f"/twmr/base/wheel/{side}", RigidTransform(to_y, [0.0, sign * off, 0.0])
        )
        meshcat.SetObject(
            f"/twmr/base/wheel/spoke_{side}", Box(0.012, 0.002, 1.8 * r), Rgba(1.0, 0.55, 0.0, 1.0)
        )
        meshcat.SetTransform(
            f"/twmr/base/wheel/spoke_{side}",
            RigidTransform([0.0, sign * (off + w / 2 + 0.001), 0.0]),
        )
    meshcat.SetObject("/twmr/reference/pole", Box(0.006, 0.006, 0.4), Rgba(0.1, 0.7, 0.2, 0.6))
    meshcat.SetTransform("/twmr/reference/pole", RigidTransform([0.0, 0.0, 0.2]))

    x = np.asarray(result.state, dtype=float)[:, 0]
    x = x[np.isfinite(x)]
    lo, hi = (float(x.min()), float(x.max())) if x.size else (0.0, 0.0)
    mid, length, thick = 0.5 * (lo + hi), hi - lo + 1.0, 0.01
    phi = result.scenario.slope
    c, s = math.cos(phi), math.sin(phi)
    meshcat.SetObject("/twmr/ground", Box(length, 0.6, thick), Rgba(0.75, 0.75, 0.72, 1.0))
    meshcat.SetTransform(
        "/twmr/ground",
        RigidTransform(
            RollPitchYaw(0.0, -phi, 0.0),
            [mid * c + 0.5 * thick * s, 0.0, mid * s - 0.5 * thick * c],
        ),
    )
    return np.array([mid * c, 0.0, mid * s]), length


def write_animation_html(result, path, *, fps: float = DEFAULT_FPS, meshcat=None) -> Path:
    """Record a Meshcat animation of a run (its ``t``, ``state``, ``reference`` and ``scenario``)
    at ``fps`` frames per second, played in real time, and write it as a self-contained HTML file
    at ``path`` (its directory must exist), atomically (temporary name, then rename); returns
    ``path``.  ``meshcat``: the Meshcat to draw into (its "/twmr" subtree is replaced); by
    default a new one bound to localhost (:func:`make_meshcat`), shut down when this returns.
    """
    frames = animation_frames(result, fps)
    path = Path(path)
    meshcat = meshcat if meshcat is not None else make_meshcat()
    center, length = _scene(meshcat, result)

    animation = MeshcatAnimation(frames_per_second=float(fps))
    for k in range(frames["time"].size):
        X_WB = RigidTransform(
            RotationMatrix.MakeYRotation(float(frames["pitch"][k])), frames["axle"][k]
        )
        X_BW = RigidTransform(
            RotationMatrix.MakeYRotation(float(frames["wheel_angle"][k])), np.zeros(3)
        )
        X_WR = RigidTransform(frames["reference"][k])
        for name, X in zip(ANIMATED_PATHS, (X_WB, X_BW, X_WR)):
            animation.SetTransform(k, name, X)
            if k == 0:
                meshcat.SetTransform(name, X)  # the initial pose, also seen before playing
    animation.set_autoplay(True)
    meshcat.SetAnimation(animation)
    distance = max(1.2, 0.9 * length)
    meshcat.SetCameraPose(
        center + np.array([0.0, -distance, 0.35]), center + np.array([0.0, 0.0, 0.15])
    )
    html = meshcat.StaticHtml()
    with atomic_output(path) as stream:
        stream.write(html.encode("utf-8"))
    return path
