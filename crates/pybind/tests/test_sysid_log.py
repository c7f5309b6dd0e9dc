"""upright.sysid.identify on an upright MCAP log: by its path (as `upright sysid` reads it) or as
the dict `upright.log.read` returns, with `channel.field` column names; the same report as the
same columns passed as arrays."""

import json

import numpy as np
import pytest

import upright
import upright.log
import upright.sysid


@pytest.fixture
def log_path(tmp_path):
    path = tmp_path / "run.mcap"
    assert upright.log._write_test_log(str(path), 400) == 400
    return path


def _report(data, **kw):
    return json.loads(upright.sysid.identify(data, model="arx:na=1,nb=1,nk=0", **kw).to_json())


def test_a_log_path_a_read_dict_and_arrays_give_one_report(log_path):
    columns = dict(input="command.applied_u", output="sensors.pitch")
    by_path = _report(log_path, **columns)
    by_str = _report(str(log_path), **columns)
    log = upright.log.read(log_path)
    by_dict = _report(log, **columns)
    u, y = log["/command"]["applied_u"], log["/sensors"]["pitch"]
    dt = float(np.diff(log["/sensors"]["t"]).mean())
    by_arrays = _report(u, y=y, dt=dt)
    for report in (by_str, by_dict):
        assert report["before"] == by_path["before"]
        assert report["effects"] == by_path["effects"]
    assert by_arrays["before"]["rmse"] == pytest.approx(by_path["before"]["rmse"], rel=1e-9)
    assert by_path["samples"] == 400


def test_bad_log_columns_say_what_the_log_has(log_path, tmp_path):
    with pytest.raises(ValueError, match="no channel `nope`|nope"):
        upright.sysid.identify(log_path, input="nope.x", output="sensors.pitch")
    with pytest.raises(ValueError, match="channel.field"):
        upright.sysid.identify(upright.log.read(log_path), input="pitch", output="sensors.pitch")
    with pytest.raises(TypeError, match="input= and output="):
        upright.sysid.identify(log_path, np.zeros(3), input="command.applied_u", output="sensors.pitch")
    with pytest.raises(FileNotFoundError):
        upright.sysid.identify(tmp_path / "missing.mcap", input="a.b", output="c.d")
