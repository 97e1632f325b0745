"""python/dfav/report.py against report.json of real runs, both ways: every key of the file is a
field of the Python definition (no unknown key), every field it requires is in the file (no
missing key), and the typed report writes back to the same JSON. The runs cover the optional
parts: a viewer-bridge's summary, an injected fault, a replay's verdict; the zenoh seat's
test (test_seat_run.py) checks `reliability.remote_seat`."""

import json
import math
import os
import subprocess

import pytest
from conftest import REPO, binary

import dfav
from dfav.report import ABSENT, BridgeSummary, Injection, ReplayVerdict


def dfav_cmd(*args, timeout=120):
    return subprocess.run(
        [str(binary("dfav")), *map(str, args)],
        capture_output=True, text=True, timeout=timeout,
        env=dict(os.environ, IOX2_LOG_LEVEL="Error"),
    )


def assert_round_trip(path):
    """The file reads as a Report and writes back to the same JSON, key for key."""
    raw = json.loads(path.read_text())
    report = dfav.load_report(path)
    assert dfav.report.report_to_json(report) == raw
    return report


@pytest.fixture(scope="module")
def bridged_run(tmp_path_factory):
    """A short run with the viewer-bridge saving its recording and one injected fault."""
    out = tmp_path_factory.mktemp("report") / "run"
    o = dfav_cmd("run", REPO / "scenarios" / "hover-step.toml", "--duration", "0.5",
                 "--inject", "stall:controller@0.2:20", "--out", out)
    assert o.returncode == 0, o.stderr
    return out


def test_a_real_report_has_exactly_the_keys_of_the_python_definition(bridged_run):
    r = assert_round_trip(bridged_run / "report.json")
    assert r.completed and r.steps == 501 and r.timing_mode == "lockstep"
    assert r.modes[0].t == 0.0 and r.final_state.seq == 500
    assert isinstance(r.bridge, BridgeSummary) and r.bridge.steps_logged == 501
    assert r.bridge.died is ABSENT, "a bridge that did not die has no `died` key"
    assert r.bridge_drops == r.bridge.bridge_drops == 0
    [inj] = r.reliability.injections
    assert isinstance(inj, Injection) and inj.spec == "stall:controller@0.2:20"
    assert inj.applied is True and inj.sim_time_s >= 0.2
    assert r.record.trace.file == "trace.csv" and r.record.protocol_version == dfav.PROTOCOL_VERSION
    assert r.reliability.remote_seat is ABSENT and r.replay is ABSENT
    assert set(r.timing.latency_us) >= {"closed_loop", "period_jitter"}
    assert r.timing.latency_us["closed_loop"].count == 500


def test_a_replays_report_has_the_verdict(bridged_run, tmp_path):
    out = tmp_path / "replay"
    o = dfav_cmd("replay", bridged_run, "--no-bridge", "--out", out)
    assert o.returncode == 0, o.stderr
    r = assert_round_trip(out / "report.json")
    assert isinstance(r.replay, ReplayVerdict)
    assert r.replay.exact and r.replay.from_ is None and r.replay.compared.rows == 501
    assert r.bridge is None and r.bridge_drops is None, "--no-bridge: no summary"


def test_an_unknown_or_a_missing_key_is_named_by_its_path(bridged_run):
    raw = json.loads((bridged_run / "report.json").read_text())
    raw["reliability"]["failsafe"]["spanz"] = []
    with pytest.raises(dfav.ReportFormatError, match=r"reliability\.failsafe: key\(s\) \['spanz'\] not in FailsafeReport"):
        dfav.parse_report(raw)
    raw = json.loads((bridged_run / "report.json").read_text())
    del raw["final_state"]["N_g"]
    with pytest.raises(dfav.ReportFormatError, match=r"final_state\.N_g: missing"):
        dfav.parse_report(raw)
    raw = json.loads((bridged_run / "report.json").read_text())
    raw["processes"][1]["pid"] = "12"
    with pytest.raises(dfav.ReportFormatError, match=r"processes\[1\]\.pid: expected an unsigned integer"):
        dfav.parse_report(raw)
    with pytest.raises(dfav.ReportFormatError, match="not JSON"):
        dfav.parse_report("{")


def test_a_non_finite_number_written_null_reads_back_as_nan(bridged_run):
    raw = json.loads((bridged_run / "report.json").read_text())
    raw["final_state"]["x"] = None
    r = dfav.parse_report(raw)
    assert math.isnan(r.final_state.x)
    assert dfav.report.report_to_json(r)["final_state"]["x"] is None


def test_a_run_with_the_link_and_the_sensors_has_their_sections(tmp_path):
    out = tmp_path / "imperfect"
    o = dfav_cmd("run", REPO / "scenarios" / "hover-step.toml", "--duration", "0.5", "--no-bridge",
                 "--set", "link.delay=0.002", "--set", "link.loss=0.1",
                 "--set", "sensors.x.std=0.001", "--out", out)
    assert o.returncode == 0, o.stderr
    r = assert_round_trip(out / "report.json")
    assert r.link.delay_s == 0.002 and r.link.sent == 500 and r.link.lost > 0
    assert r.link.realised_loss == r.link.lost / r.link.sent
    assert r.link.jitter == {"dist": "none"}
    assert list(r.sensors.fields) == ["x"] and r.sensors.fields["x"].std == 0.001
    assert r.sensors.fields["x"].samples == 501


def test_every_rust_field_of_report_is_named_in_python():
    """The field names of report/src/lib.rs's Report structs are the Python dataclasses' (the
    runs above check the keys of what is written; this checks the structs a run may not fill,
    such as a failure or a failsafe span)."""
    import dataclasses
    import re

    src = (REPO / "report" / "src" / "lib.rs").read_text()
    rust = {}
    for name, body in re.findall(r"pub struct (\w+) \{(.*?)\n\}", src, re.S):
        rust[name] = re.findall(r"^\s*pub (\w+):", body, re.M)
    del rust["ReadError"]  # the error of Report::read, not a part of the file
    assert len(rust) >= 30, sorted(rust)
    for name, fields in rust.items():
        cls = getattr(dfav.report, name, None)
        assert cls is not None, f"{name} of report/src/lib.rs has no Python dataclass"
        py = [f.name.rstrip("_") for f in dataclasses.fields(cls)]
        assert py == fields, f"{name}: Rust {fields} vs Python {py}"
