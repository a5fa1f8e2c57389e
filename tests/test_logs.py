"""MCAP logs: exact round trip, schemas, Foxglove messages, atomic writing, metadata and its seed,
attachment, and read_mcap's one error for damaged files and malformed messages."""

import dataclasses
import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from mcap.writer import Writer

from twmr_drake.errors import LogReadError
from twmr_drake.files import TEMP_SUFFIX
from twmr_drake.io.mcap import (
    CHANNELS,
    SCHEMAS,
    JsonDecoderFactory,
    read_attachments,
    read_mcap,
    read_metadata,
    simulation_arrays,
    write_mcap,
)
from twmr_drake.scenarios import (
    Fuzzy,
    Linear,
    ModifiedTrajectory,
    Push,
    Regulation,
    Scenario,
    dump_scenario,
    load_scenario_text,
)
from twmr_drake.sim.runner import SimulationResult

REPO = Path(__file__).resolve().parents[1]
FIXED_TOPICS = {
    "/twmr/state",
    "/twmr/estimate",
    "/twmr/reference",
    "/twmr/torque",
    "/twmr/push",
    "/twmr/events",
    "/twmr/log",
    "/tf",
    "/scene",
}


def make_result(
    n=400, *, seed=0, sensors=True, fell=False, reference=None, push=True, scenario_seed=0
) -> SimulationResult:
    """A SimulationResult with synthetic arrays, including awkward floats."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.01  # 0.01·k is not 0.01 added k times: its ns rounding must still be exact
    state = rng.normal(size=(n, 4)) * [0.5, 0.3, 0.2, 1.0]
    state[:, 0] = np.linspace(0.0, 1.5, n)  # crosses the setpoint 1.5 at the end
    state[1, 1] = -0.0
    state[2, 1] = 5e-324  # subnormal
    state[3, 1] = 1.7976931348623157e308
    state[4, 1] = 0.1 + 0.2
    measured = state + rng.normal(scale=1e-3, size=state.shape)
    measured[5, 2] = np.nan  # an estimator that produced NaN: logged as null
    reference = reference if reference is not None else ModifiedTrajectory()
    ref = np.column_stack([np.minimum(t * 0.1, 1.5), np.full(n, 0.1), np.zeros(n), np.zeros(n)])
    torque = rng.normal(size=n)
    push_force = np.where((t >= 1.0) & (t < 1.1), 10.0, 0.0)
    scenario = Scenario(
        name="synthetic",
        duration=n * 0.01,
        controller=Fuzzy(),
        reference=reference,
        push=Push(start=1.0, force=10.0, duration=0.1) if push else None,
        seed=scenario_seed,
    )
    extras = {}
    if sensors:
        extras["sensors"] = {
            "encoder_counts": np.arange(n, dtype=np.int32) * 3 - 7,
            "accel_codes": rng.integers(0, 4096, size=(n, 2)),
            "gyro_code": rng.integers(0, 4096, size=n),
        }
    fell_at = float(t[-1]) + 0.004 if fell else None
    return SimulationResult(
        scenario=scenario,
        t=t,
        state=state,
        reference=ref,
        torque=torque,
        measured=measured,
        push=push_force,
        status="fell" if fell else "completed",
        fell_at=fell_at,
        wall_time=0.25,
        metrics={"rms_theta": 0.125, "settled": True},
        extras=extras,
    )


def assert_bits_equal(actual, expected):
    """Equal bit for bit (NaN where NaN; -0.0 is not 0.0)."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.dtype == expected.dtype and actual.shape == expected.shape
    np.testing.assert_array_equal(actual, expected)
    if actual.dtype.kind == "f":
        nan = np.isnan(expected)
        np.testing.assert_array_equal(np.isnan(actual), nan)
        np.testing.assert_array_equal(actual[~nan].view(np.uint64), expected[~nan].view(np.uint64))


def raw_messages(path):
    """(topic, schema dict, decoded message, mcap Message) for every message, in file order."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[JsonDecoderFactory()])
        return [
            (c.topic, json.loads(s.data), d, m)
            for s, c, m, d in reader.iter_decoded_messages(log_time_order=False)
        ]


@pytest.fixture
def result():
    return make_result()


@pytest.fixture
def log_path(tmp_path, result):
    result.scenario.seed = 42
    return write_mcap(tmp_path / "run.mcap", result, profile="nominal")


# ----------------------------------------------------------------------------- round trip
def test_round_trip_is_bit_exact(log_path, result):
    arrays = simulation_arrays(read_mcap(log_path))
    for name, expected in result.arrays().items():
        assert_bits_equal(arrays[name], expected)
    sensors = arrays["sensors"]
    for name, expected in result.extras["sensors"].items():
        np.testing.assert_array_equal(sensors[name], expected)
        assert sensors[name].dtype == np.int64  # integer codes come back as int64
    assert_bits_equal(sensors["t"], result.t)


def test_timestamps_round_trip(log_path, result):
    log = read_mcap(log_path)
    expected_ns = np.array([round(v * 1e9) for v in result.t.tolist()], dtype=np.int64)
    for topic in (
        "/twmr/state",
        "/twmr/estimate",
        "/twmr/reference",
        "/twmr/torque",
        "/twmr/push",
        "/twmr/sensors",
    ):
        ch = log[topic]
        assert_bits_equal(ch["t"], result.t)
        np.testing.assert_array_equal(ch["log_time"], expected_ns)
        np.testing.assert_array_equal(
            ch["timestamp.sec"] * 1_000_000_000 + ch["timestamp.nsec"], expected_ns
        )
        assert np.all(ch["timestamp.nsec"] < 1_000_000_000)


def test_nan_is_null_in_json_and_inf_is_refused(tmp_path, log_path, result):
    (estimate,) = [
        d
        for topic, _, d, _ in raw_messages(log_path)
        if topic == "/twmr/estimate" and d["t"] == result.t[5]
    ]
    assert estimate["theta"] is None
    bad = make_result()
    bad.torque[7] = math.inf
    with pytest.raises(ValueError, match="infinity"):
        write_mcap(tmp_path / "inf.mcap", bad)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]


def test_simulated_run_round_trips(tmp_path):
    from twmr_drake.sim.runner import simulate

    scenario = Scenario(
        name="short",
        duration=1.0,
        controller=Linear(),
        initial_state=[0.0, 0.0, 0.05, 0.0],
        push=Push(start=0.5, force=2.0, duration=0.1),
    )
    run = simulate(scenario, compute_metrics=False)
    arrays = simulation_arrays(read_mcap(write_mcap(tmp_path / "short.mcap", run)))
    for name, expected in run.arrays().items():
        assert_bits_equal(arrays[name], expected)
    assert "sensors" not in arrays


@pytest.mark.parametrize(
    "bad, match",
    [
        (dict(t=np.zeros(0)), "non-empty"),
        (dict(torque=np.zeros(3)), "torque"),
        (dict(state=np.zeros((400, 3))), "state"),
        (dict(t=np.arange(400) * 0.01 - 1.0), "non-negative"),
    ],
)
def test_bad_arrays_are_refused(tmp_path, bad, match):
    r = make_result()
    for k, v in bad.items():
        setattr(r, k, v)
    with pytest.raises(ValueError, match=match):
        write_mcap(tmp_path / "bad.mcap", r)
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- schemas
def test_every_message_satisfies_its_schema(log_path):
    """Every message against the schema record of its channel (jsonschema; the Foxglove channels
    against Foxglove's published files: tests/test_foxglove.py)."""
    messages = raw_messages(log_path)
    assert len(messages) > 9 * 400
    validators = {}
    for topic, schema, decoded, _ in messages:
        if topic not in validators:
            jsonschema.Draft7Validator.check_schema(schema)
            validators[topic] = jsonschema.Draft7Validator(schema)
        errors = list(validators[topic].iter_errors(decoded))
        assert errors == [], (topic, errors[:1])
    assert set(validators) == FIXED_TOPICS | {"/twmr/sensors"}


def test_schema_records_and_encodings(log_path):
    from mcap.reader import make_reader

    with open(log_path, "rb") as f:
        summary = make_reader(f).get_summary()
    schemas = {s.id: s for s in summary.schemas.values()}
    by_topic = {c.topic: (c, schemas[c.schema_id]) for c in summary.channels.values()}
    assert set(by_topic) == FIXED_TOPICS | {"/twmr/sensors"}
    for topic, (channel, schema) in by_topic.items():
        assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
        assert schema.name == CHANNELS[topic]
        if schema.name in SCHEMAS:
            assert json.loads(schema.data) == SCHEMAS[schema.name]
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    assert summary.statistics.message_count > 0


# ----------------------------------------------------------------------------- Foxglove messages
def test_frame_transforms(log_path, result):
    tf = read_mcap(log_path)["/tf"]
    r = result.scenario.plant.params.wheel_radius
    x, theta = result.state[:, 0], result.state[:, 2]
    base = tf["child_frame_id"] == "base_link"
    wheel = tf["child_frame_id"] == "wheel"
    ref = tf["child_frame_id"] == "reference"
    assert base.sum() == wheel.sum() == ref.sum() == len(result.t)
    assert set(tf["parent_frame_id"][base]) == {"world"} and set(tf["parent_frame_id"][wheel]) == {
        "base_link"
    }
    np.testing.assert_array_equal(tf["translation.x"][base], x)
    np.testing.assert_array_equal(tf["translation.z"][base], np.full(len(x), r))
    np.testing.assert_allclose(tf["rotation.y"][base], np.sin(theta / 2), rtol=0, atol=1e-15)
    np.testing.assert_allclose(tf["rotation.w"][base], np.cos(theta / 2), rtol=0, atol=1e-15)
    assert np.all(tf["rotation.x"] == 0) and np.all(tf["rotation.z"] == 0)
    angle = 2 * np.arctan2(tf["rotation.y"][wheel], tf["rotation.w"][wheel])
    relative = x / r - theta
    np.testing.assert_allclose(np.angle(np.exp(1j * (angle - relative))), 0.0, atol=1e-12)
    np.testing.assert_array_equal(tf["translation.x"][ref], result.reference[:, 0])


def test_frame_transform_on_a_slope(tmp_path):
    r = make_result(50, sensors=False)
    r.scenario.slope_deg = 4.3
    tf = read_mcap(write_mcap(tmp_path / "slope.mcap", r))["/tf"]
    base = tf["child_frame_id"] == "base_link"
    phi, rad = math.radians(4.3), r.scenario.plant.params.wheel_radius
    x = r.state[:, 0]
    np.testing.assert_allclose(
        tf["translation.x"][base], x * math.cos(phi) - rad * math.sin(phi), atol=1e-15
    )
    np.testing.assert_allclose(
        tf["translation.z"][base], x * math.sin(phi) + rad * math.cos(phi), atol=1e-15
    )


def test_scene_update(log_path):
    scene = read_mcap(log_path)["/scene"]
    assert len(scene["log_time"]) == 1 and scene["log_time"][0] == 0
    entities = {e["id"]: e for e in scene["entities"][0]}
    assert set(entities) == {"ground", "body", "wheels", "reference"}
    assert entities["body"]["frame_id"] == "base_link" and len(entities["body"]["cubes"]) == 1
    assert entities["wheels"]["frame_id"] == "wheel" and len(entities["wheels"]["cylinders"]) == 2
    assert all(e["frame_locked"] for e in entities.values())
    body = entities["body"]["cubes"][0]
    assert body["pose"]["position"]["z"] == pytest.approx(0.13) and body["size"][
        "z"
    ] == pytest.approx(0.26)
    assert entities["wheels"]["cylinders"][0]["size"]["x"] == pytest.approx(0.16)


def test_events(log_path, result):
    log = read_mcap(log_path)
    ev = log["/twmr/events"]
    assert list(ev["kind"]) == [
        "run_start",
        "push_start",
        "push_end",
        "setpoint_reached",
        "run_end",
    ]
    first = int(np.flatnonzero(np.abs(result.state[:, 0] - 1.5) < 0.01)[0])
    np.testing.assert_array_equal(ev["t"], [0.0, 1.0, 1.1, result.t[first], result.t[-1]])
    assert ev["value"][1] == 10.0 and ev["unit"][1] == "N" and np.isnan(ev["value"][0])
    text = log["/twmr/log"]
    assert len(text["message"]) == 5 and "push start" in text["message"][1]
    np.testing.assert_array_equal(text["level"], [2, 2, 2, 2, 2])


def test_fall_and_regulation_events(tmp_path):
    r = make_result(300, fell=True, reference=Regulation(), push=False, sensors=False)
    ev = read_mcap(write_mcap(tmp_path / "fell.mcap", r))["/twmr/events"]
    assert list(ev["kind"]) == ["run_start", "fall", "run_end"]  # no setpoint event for regulation
    assert ev["t"][1] == r.fell_at and ev["value"][1] == pytest.approx(math.radians(80.0))
    levels = read_mcap(tmp_path / "fell.mcap")["/twmr/log"]["level"]
    np.testing.assert_array_equal(levels, [2, 3, 3])


# ----------------------------------------------------------------------------- sensors
def test_sensors_missing_or_partial(tmp_path):
    none = write_mcap(tmp_path / "none.mcap", make_result(sensors=False))
    assert "/twmr/sensors" not in read_mcap(none)
    r = make_result()
    r.extras["sensors"] = {"gyro_code": r.extras["sensors"]["gyro_code"], "encoder_counts": None}
    log = read_mcap(write_mcap(tmp_path / "partial.mcap", r))
    assert set(log["/twmr/sensors"]) == {
        "log_time",
        "timestamp.sec",
        "timestamp.nsec",
        "t",
        "gyro_code",
    }
    np.testing.assert_array_equal(
        log["/twmr/sensors"]["gyro_code"], r.extras["sensors"]["gyro_code"]
    )
    r.extras["sensors"] = {"gyro_code": np.zeros(3, dtype=int)}
    with pytest.raises(ValueError, match="gyro_code"):
        write_mcap(tmp_path / "short.mcap", r)


def test_sensors_with_their_own_clock_and_float_values(tmp_path):
    r = make_result(100)
    ts = np.arange(250) * 0.004
    volts = np.linspace(0.0, 5.0, 250)
    volts[3] = np.nan
    r.extras["sensors"] = {"t": ts, "imu_volts": volts}
    sensors = simulation_arrays(read_mcap(write_mcap(tmp_path / "fast.mcap", r)))["sensors"]
    assert_bits_equal(sensors["t"], ts)
    assert_bits_equal(sensors["imu_volts"], volts)


# ----------------------------------------------------------------------------- file-level
def test_metadata_and_attachment(log_path, result):
    import importlib.metadata

    import twmr_drake

    meta = read_metadata(log_path)
    run = meta["run"]
    assert run["twmr_drake_version"] == twmr_drake.__version__
    assert run["drake_version"] == importlib.metadata.version("drake")
    assert run["seed"] == "42" and run["profile"] == "nominal" and run["status"] == "completed"
    assert run["scenario"] == "synthetic" and run["samples"] == "400" and run["fell_at"] == ""
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in run.items())
    assert meta["metrics"] == {"rms_theta": "0.125", "settled": "true"}
    media_type, data = read_attachments(log_path)["scenario.yaml"]
    assert media_type == "application/yaml"
    assert data.decode() == dump_scenario(result.scenario)
    assert load_scenario_text(data.decode()) == result.scenario


def test_file_opens_with_mcap_reader_and_lists_channels(log_path):
    from mcap.reader import make_reader

    with open(log_path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        assert reader.get_header().profile == ""
        topics = {c.topic for c in reader.get_summary().channels.values()}
        counts = reader.get_summary().statistics.channel_message_counts
    assert topics == FIXED_TOPICS | {"/twmr/sensors"}
    assert sorted(counts.values()) == sorted([400] * 6 + [5, 5, 1200, 1])


def test_failure_midway_leaves_no_file(tmp_path, monkeypatch):
    import mcap.writer

    path = tmp_path / "run.mcap"
    path.write_bytes(b"previous log")
    original = mcap.writer.Writer.add_message
    calls = {"n": 0}

    def failing(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 1000:
            raise RuntimeError("disk on fire")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(mcap.writer.Writer, "add_message", failing)
    with pytest.raises(RuntimeError, match="disk on fire"):
        write_mcap(path, make_result())
    assert calls["n"] == 1001
    assert path.read_bytes() == b"previous log"  # untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]  # temporary file removed
    with pytest.raises(RuntimeError):
        write_mcap(tmp_path / "new.mcap", make_result())
    assert not (tmp_path / "new.mcap").exists()


def test_killed_process_leaves_no_file_under_the_final_name(tmp_path):
    code = textwrap.dedent(f"""
        import os, sys
        sys.path.insert(0, {str(REPO)!r}); sys.path.insert(0, {str(Path(__file__).parent)!r})
        import mcap.writer
        from test_logs import make_result
        from twmr_drake.io.mcap import write_mcap
        original, calls = mcap.writer.Writer.add_message, [0]
        def dying(self, *a, **k):
            calls[0] += 1
            if calls[0] == 2000:
                os._exit(7)  # no cleanup at all: as if killed
            return original(self, *a, **k)
        mcap.writer.Writer.add_message = dying
        write_mcap({str(tmp_path / "run.mcap")!r}, make_result())
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 7, proc.stderr
    names = [p.name for p in tmp_path.iterdir()]
    assert "run.mcap" not in names
    assert names and all(n.startswith(".run.mcap.") and n.endswith(TEMP_SUFFIX) for n in names)


def test_file_permissions_follow_umask(log_path):
    umask = os.umask(0)
    os.umask(umask)
    assert (log_path.stat().st_mode & 0o777) == (0o666 & ~umask)


def test_write_is_deterministic(tmp_path, result):
    a = write_mcap(tmp_path / "a.mcap", result).read_bytes()
    b = write_mcap(tmp_path / "b.mcap", result).read_bytes()
    assert a == b


# ----------------------------------------------------------------------------- the run's seed
@pytest.mark.parametrize("scenario_seed", [0, 7, 2**31 - 1])
def test_metadata_seed_is_the_scenarios(tmp_path, scenario_seed):
    r = make_result(20, sensors=False, push=False, scenario_seed=scenario_seed)
    path = write_mcap(tmp_path / "seeded.mcap", r)
    assert read_metadata(path)["run"]["seed"] == str(scenario_seed)
    attached = load_scenario_text(read_attachments(path)["scenario.yaml"][1].decode())
    assert attached.seed == scenario_seed


def test_simulated_hardware_run_logs_its_seed(tmp_path):
    """A noisy run: the metadata seed is the one that drew its noise (the scenario's)."""
    from twmr_drake.sim.runner import simulate

    base = Scenario(name="seeded", duration=0.2, controller=Linear(), seed=11)
    runs = {
        s: simulate(
            dataclasses.replace(base, seed=s),
            hardware="hardware",
            compute_metrics=False,
        )
        for s in (11, 12)
    }
    for s, run in runs.items():
        path = write_mcap(tmp_path / f"hw{s}.mcap", run, profile="hardware")
        run_meta = read_metadata(path)["run"]
        assert run_meta["seed"] == str(s) == str(run.scenario.seed)
        assert run_meta["profile"] == "hardware"
    # the seed is the noise's: the two seeds measured different states
    assert not np.array_equal(runs[11].measured, runs[12].measured)


# ------------------------------------------------------------------ read_mcap's error contract
GOOD_STATE = {
    "timestamp": {"sec": 0, "nsec": 5},
    "t": 5e-9,
    "x": 0.1,
    "xdot": None,
    "theta": 0.0,
    "thetadot": -1,
}
GOOD_LOG = {
    "timestamp": {"sec": 0, "nsec": 0},
    "level": 2,
    "message": "m",
    "name": "n",
    "file": "",
    "line": 0,
}


def tiny_mcap(
    path,
    messages=(GOOD_STATE,),
    *,
    schema_name="twmr.State",
    schema_data=None,
    schema_encoding="jsonschema",
    message_encoding="json",
):
    """A small MCAP file of one channel written with mcap's own Writer, byte by byte as asked."""
    data = schema_data if schema_data is not None else json.dumps(SCHEMAS[schema_name]).encode()
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        sid = writer.register_schema(name=schema_name, encoding=schema_encoding, data=data)
        cid = writer.register_channel(
            topic="/twmr/state", message_encoding=message_encoding, schema_id=sid
        )
        for i, m in enumerate(messages):
            payload = m if isinstance(m, bytes) else json.dumps(m).encode()
            writer.add_message(channel_id=cid, log_time=i, publish_time=i, data=payload)
        writer.finish()
    return path


def test_a_tiny_log_reads_back(tmp_path):
    """The control for the table below: the undamaged tiny file reads, null as NaN."""
    log = read_mcap(tiny_mcap(tmp_path / "ok.mcap", [GOOD_STATE, dict(GOOD_STATE, x=-2)]))
    np.testing.assert_array_equal(log["/twmr/state"]["x"], [0.1, -2.0])
    assert np.isnan(log["/twmr/state"]["xdot"]).all()
    assert log["/twmr/state"]["timestamp.nsec"].dtype == np.int64


def _without(d, key):
    return {k: v for k, v in d.items() if k != key}


MALFORMED = [
    pytest.param(
        dict(messages=[GOOD_STATE, _without(GOOD_STATE, "theta")]),
        r"message 1 on /twmr/state: field 'theta' is missing",
        id="missing field",
    ),
    pytest.param(
        dict(messages=[dict(GOOD_STATE, timestamp={"sec": 0})]),
        r"message 0 on /twmr/state: field 'timestamp.nsec' is missing",
        id="missing nested field",
    ),
    pytest.param(
        dict(messages=[dict(GOOD_STATE, x="0.1")]),
        r"field 'x' is string \"0.1\", expected number",
        id="string for a number",
    ),
    pytest.param(
        dict(messages=[dict(GOOD_STATE, t=True)]),
        r"field 't' is boolean true, expected number",
        id="boolean for a number",
    ),
    pytest.param(
        dict(messages=[dict(GOOD_STATE, timestamp={"sec": None, "nsec": 0})]),
        r"field 'timestamp.sec' is null, expected integer",
        id="null where not allowed",
    ),
    pytest.param(
        dict(messages=[dict(GOOD_STATE, timestamp={"sec": 0, "nsec": 0.5})]),
        r"field 'timestamp.nsec' is number 0.5, expected integer",
        id="fraction for an integer",
    ),
    pytest.param(
        dict(messages=[dict(GOOD_STATE, x={"v": 1})]),
        r"field 'x' is object",
        id="object for a number",
    ),
    pytest.param(
        dict(messages=[dict(GOOD_LOG, level=7)], schema_name="foxglove.Log"),
        r"field 'level' is 7, not one of \[0, 1, 2, 3, 4, 5\]",
        id="enumeration out of range",
    ),
    pytest.param(
        dict(messages=[b"{not json"]), r"message 0 on /twmr/state is not valid JSON", id="not JSON"
    ),
    pytest.param(
        dict(messages=[json.dumps(dict(GOOD_STATE, x=math.nan)).encode()]),
        r"message 0 on /twmr/state is not valid JSON \(NaN is not JSON\)",
        id="a NaN literal",
    ),
    pytest.param(
        dict(messages=[[1, 2]]),
        r"message 0 on /twmr/state is array, not a JSON object",
        id="not an object",
    ),
    pytest.param(
        dict(schema_encoding="protobuf"),
        r"unknown schema encoding 'protobuf' of schema 'twmr.State'",
        id="unknown schema encoding",
    ),
    pytest.param(
        dict(message_encoding="cdr"),
        r"channel /twmr/state has message encoding 'cdr'; only 'json' is read",
        id="unknown message encoding",
    ),
    pytest.param(
        dict(schema_data=b"\x00{"), r"schema 'twmr.State' is not valid JSON", id="schema not JSON"
    ),
]


@pytest.mark.parametrize("how, match", MALFORMED)
def test_malformed_messages_raise_one_error(tmp_path, how, match):
    path = tiny_mcap(tmp_path / "bad.mcap", **how)
    with pytest.raises(LogReadError, match=match) as info:
        read_mcap(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"cannot read MCAP log {path}: ")


def _flip_middle(data: bytes) -> bytes:
    """A flipped byte inside the compressed chunks, both magics intact: the CRC or zstd fails."""
    m = len(data) // 2
    return data[:m] + bytes([data[m] ^ 0xFF]) + data[m + 1 :]


# (id, the damaged file's bytes from a good log's, or None for no file / a directory, the message)
DAMAGED = [
    ("missing", None, r"No such file or directory"),
    ("directory", None, r"not a regular file"),
    ("empty", lambda d: b"", r"the file is empty, not an MCAP file"),
    (
        "random bytes",
        lambda d: np.random.default_rng(3).integers(0, 256, 4096, dtype=np.uint8).tobytes(),
        r"not an MCAP file \(it does not start with the MCAP magic\)",
    ),
    ("text file", lambda d: b"x, theta\n0.0, 0.1\n", r"not an MCAP file"),
    ("wrong magic", lambda d: d[:1] + b"X" + d[2:], r"not an MCAP file"),
    ("truncated at 8", lambda d: d[:8], r"truncated \(8 bytes, no MCAP end magic"),
    ("truncated at 100", lambda d: d[:100], r"truncated \(100 bytes"),
    ("truncated at a third", lambda d: d[: len(d) // 3], r"truncated"),
    ("truncated at half", lambda d: d[: len(d) // 2], r"truncated"),
    ("truncated by 1 byte", lambda d: d[:-1], r"truncated"),
    ("truncated by 9 bytes", lambda d: d[:-9], r"truncated"),
    ("truncated by 200 bytes", lambda d: d[:-200], r"truncated"),
    ("corrupt chunk", _flip_middle, r"damaged MCAP data \("),
]


@pytest.mark.parametrize("reader", [read_mcap, read_metadata, read_attachments])
@pytest.mark.parametrize("kind, damage, match", DAMAGED, ids=[d[0] for d in DAMAGED])
def test_damaged_files_raise_one_error_naming_the_file(
    tmp_path, log_path, reader, kind, damage, match
):
    path = tmp_path / "damaged.mcap"
    if kind == "directory":
        path.mkdir()
    elif damage is not None:
        path.write_bytes(damage(log_path.read_bytes()))
    if kind == "corrupt chunk" and reader is not read_mcap:
        assert reader(path)  # metadata and attachments sit outside the chunks: they still read
        return
    with pytest.raises(LogReadError, match=match) as info:
        reader(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"cannot read MCAP log {path}: ")
